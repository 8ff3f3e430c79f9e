//! A chart with x and y axes: lines (solid or dashed, with markers), translucent bands
//! around them, bars, horizontal rules and vertical spans, and a legend above the plot.
//! The types are here; [`Chart::to_svg`] draws them (`chart/draw.rs`).

mod draw;
#[cfg(test)]
mod tests;

/// A chart's size in CSS pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Size {
    pub width: f64,
    pub height: f64,
}

impl Size {
    pub const fn new(width: f64, height: f64) -> Self {
        Size { width, height }
    }
}

/// How a series is drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum Style {
    /// A polyline; `markers` puts a dot on every point.
    Line { dashed: bool, markers: bool },
    /// Bars from zero to each point's y, `width` wide in x units (a histogram).
    Bars { width: f64 },
}

/// One named set of points.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub color: String,
    pub points: Vec<(f64, f64)>,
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
    pub value: f64,
    pub label: String,
    pub color: String,
}

/// A shaded vertical span from `lo` to `hi` in x (a bound's ±1σ).
#[derive(Clone, Debug, PartialEq)]
pub struct Span {
    pub lo: f64,
    pub hi: f64,
    pub label: String,
    pub color: String,
}

/// A legend entry that stands for no single series (it explains a style).
#[derive(Clone, Debug, PartialEq)]
pub struct Key {
    pub label: String,
    pub color: String,
    /// A line in the swatch (dashed or solid).
    pub line: bool,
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
    pub x_label: String,
    pub y_label: String,
    pub log_y: bool,
    /// Fixed ranges; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    /// Ticks only at whole numbers on x (iterations).
    pub integer_x: bool,
    pub series: Vec<Series>,
    pub rules: Vec<Rule>,
    pub spans: Vec<Span>,
    pub keys: Vec<Key>,
    /// Shown instead of the plot when no series has a point.
    pub empty: String,
}
