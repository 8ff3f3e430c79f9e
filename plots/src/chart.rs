//! A chart with x and y axes: lines (solid or dashed, with markers), translucent bands
//! around them, bars, horizontal rules and vertical spans, and a legend above the plot.
//! The types are here; [`Chart::to_svg`] draws them (`chart/draw.rs`).

mod draw;
#[cfg(test)]
mod tests;

/// A chart's size in CSS pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Size {
    /// Width (CSS pixels, also SVG user units).
    pub width: f64,
    /// Height (CSS pixels, also SVG user units).
    pub height: f64,
}

impl Size {
    /// A size of `width` by `height` CSS pixels.
    pub const fn new(width: f64, height: f64) -> Self {
        Size { width, height }
    }
}

/// How a series is drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum Style {
    /// A polyline; `markers` puts a dot on every point.
    Line {
        /// Whether the line is dashed.
        dashed: bool,
        /// Whether every point gets a dot.
        markers: bool,
    },
    /// Bars from zero to each point's y, `width` wide in x units (a histogram).
    Bars {
        /// Each bar's width (x units).
        width: f64,
    },
}

/// One named set of points.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// The legend's text, also the series group's `data-name`.
    pub name: String,
    /// The colour, a CSS colour (`#2f8fd8`, see `palette`).
    pub color: String,
    /// The points `(x, y)` in data units, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: Style,
    /// A band drawn beneath the series in its colour: `(x, low, high)`.
    pub band: Vec<(f64, f64, f64)>,
    /// Whether the legend lists it.
    pub in_legend: bool,
}

impl Series {
    /// A solid line with a dot on every point.
    pub fn line(name: &str, color: &str, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            color: color.into(),
            points,
            style: Style::Line {
                dashed: false,
                markers: true,
            },
            band: Vec::new(),
            in_legend: true,
        }
    }

    /// A dashed line without markers.
    pub fn dashed(name: &str, color: &str, points: Vec<(f64, f64)>) -> Self {
        Series {
            style: Style::Line {
                dashed: true,
                markers: false,
            },
            ..Series::line(name, color, points)
        }
    }

    /// A histogram's bars, each `width` wide.
    pub fn bars(name: &str, color: &str, points: Vec<(f64, f64)>, width: f64) -> Self {
        Series {
            style: Style::Bars { width },
            ..Series::line(name, color, points)
        }
    }

    /// The same series without dots.
    pub fn without_markers(mut self) -> Self {
        if let Style::Line { markers, .. } = &mut self.style {
            *markers = false;
        }
        self
    }

    /// The same series with a band beneath it.
    pub fn with_band(mut self, band: Vec<(f64, f64, f64)>) -> Self {
        self.band = band;
        self
    }

    /// The same series, left out of the legend (another entry explains it).
    pub fn unlisted(mut self) -> Self {
        self.in_legend = false;
        self
    }
}

/// A horizontal line at a value (a floor, a target).
#[derive(Clone, Debug, PartialEq)]
pub struct Rule {
    /// Where (y, data units).
    pub value: f64,
    /// Its text in the legend.
    pub label: String,
    /// Its colour (CSS).
    pub color: String,
}

/// A shaded vertical span from `lo` to `hi` in x (a bound's ±1σ).
#[derive(Clone, Debug, PartialEq)]
pub struct Span {
    /// Where it starts (x, data units).
    pub lo: f64,
    /// Where it ends (x, data units).
    pub hi: f64,
    /// Its text in the legend.
    pub label: String,
    /// Its colour (CSS).
    pub color: String,
}

/// A legend entry that stands for no single series (it explains a style).
#[derive(Clone, Debug, PartialEq)]
pub struct Key {
    /// The entry's text.
    pub label: String,
    /// The swatch's colour (CSS).
    pub color: String,
    /// A line in the swatch (dashed or solid).
    pub line: bool,
    /// Whether the swatch's line is dashed.
    pub dashed: bool,
    /// A translucent box behind it.
    pub band: bool,
}

/// A chart. [`Chart::to_svg`] draws it at a size.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Chart {
    /// Drawn above the legend, inside the chart; `None` in the console, where a heading
    /// names the panel.
    pub title: Option<String>,
    /// The x axis's label.
    pub x_label: String,
    /// The y axis's label.
    pub y_label: String,
    /// A logarithmic y axis (values under 1e-12 are drawn at 1e-12).
    pub log_y: bool,
    /// Fixed ranges; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// The y range (see `x_range`).
    pub y_range: Option<(f64, f64)>,
    /// Ticks only at whole numbers on x (iterations).
    pub integer_x: bool,
    /// The series, drawn in order (later ones on top).
    pub series: Vec<Series>,
    /// Horizontal rules, drawn beneath the lines.
    pub rules: Vec<Rule>,
    /// Vertical spans, drawn beneath the series.
    pub spans: Vec<Span>,
    /// Legend entries after the series'.
    pub keys: Vec<Key>,
    /// Shown instead of the plot when no series has a point.
    pub empty: String,
}
