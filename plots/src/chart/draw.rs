//! Drawing a [`Chart`]: ranges and ticks, the frame and axis labels (x centred under the
//! tick labels, never on the last tick), spans, bands, bars, lines, rules, and the legend
//! laid out in rows above the plot.

use super::{Chart, Key, Series, Size, Style};
use crate::axis::{extent, nice_step, padded, tick_label, ticks};
use crate::svg::{self, Anchor, CHAR_W, FONT, FRAME, GRID, INK, INK_DIM, esc, n1};
use std::fmt::Write;

const PAD: f64 = 8.0;
const ROW: f64 = 18.0;
const SWATCH: f64 = 20.0;

struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    left: f64,
    right: f64,
    top: f64,
    bottom: f64,
    log_y: bool,
}

impl Frame {
    fn sx(&self, x: f64) -> f64 {
        self.left + (x - self.x0) / (self.x1 - self.x0) * (self.right - self.left)
    }

    fn sy(&self, y: f64) -> f64 {
        let y = if self.log_y { y.max(1e-12).log10() } else { y };
        let k = ((y - self.y0) / (self.y1 - self.y0)).clamp(-0.02, 1.02);
        self.bottom - k * (self.bottom - self.top)
    }
}

/// A legend entry as laid out: the entry and its position.
struct Placed {
    key: Key,
    x: f64,
    y: f64,
}

impl Chart {
    fn legend_keys(&self) -> Vec<Key> {
        let mut keys: Vec<Key> = self
            .series
            .iter()
            .filter(|s| s.in_legend && !s.name.is_empty())
            .map(|s| Key {
                label: s.name.clone(),
                color: s.color.clone(),
                line: matches!(s.style, Style::Line { .. }),
                dashed: matches!(s.style, Style::Line { dashed: true, .. }),
                band: !s.band.is_empty() || matches!(s.style, Style::Bars { .. }),
            })
            .collect();
        keys.extend(self.spans.iter().map(|s| Key {
            label: s.label.clone(),
            color: s.color.clone(),
            line: false,
            dashed: false,
            band: true,
        }));
        keys.extend(self.rules.iter().map(|r| Key {
            label: r.label.clone(),
            color: r.color.clone(),
            line: true,
            dashed: true,
            band: false,
        }));
        keys.extend(self.keys.iter().cloned());
        keys
    }

    /// Lays the legend out in rows from `x` to `max_x`, starting at `y`.
    fn place_legend(keys: &[Key], x: f64, max_x: f64, y: f64) -> (Vec<Placed>, f64) {
        let mut out = Vec::new();
        let (mut cx, mut cy) = (x, y);
        for k in keys {
            let w = SWATCH + 5.0 + svg::text_width(&k.label);
            if cx > x && cx + w > max_x {
                cx = x;
                cy += ROW;
            }
            out.push(Placed {
                key: k.clone(),
                x: cx,
                y: cy,
            });
            cx += w + 14.0;
        }
        let rows = if keys.is_empty() { 0.0 } else { cy - y + ROW };
        (out, rows)
    }

    fn y_extent(&self) -> Option<(f64, f64)> {
        let from_series = self.series.iter().flat_map(|s| {
            let bars = matches!(s.style, Style::Bars { .. });
            s.points
                .iter()
                .map(|p| p.1)
                .chain(s.band.iter().flat_map(|b| [b.1, b.2]))
                .chain(bars.then_some(0.0))
                .collect::<Vec<_>>()
        });
        let values = from_series.chain(self.rules.iter().map(|r| r.value));
        if self.log_y {
            extent(values.filter(|v| *v > 0.0).map(f64::log10))
        } else {
            extent(values)
        }
    }

    fn x_extent(&self) -> Option<(f64, f64)> {
        extent(self.series.iter().flat_map(|s| {
            let half = match s.style {
                Style::Bars { width } => width / 2.0,
                Style::Line { .. } => 0.0,
            };
            s.points
                .iter()
                .flat_map(move |p| [p.0 - half, p.0 + half])
                .chain(s.band.iter().map(|b| b.0))
                .collect::<Vec<_>>()
        }))
    }

    /// The chart as one `<svg>` element `size` CSS pixels large.
    pub fn to_svg(&self, size: Size) -> String {
        let (w, h) = (size.width.max(120.0), size.height.max(90.0));
        let label = self.title.as_deref().unwrap_or(&self.y_label);
        let mut out = String::new();
        svg::open(&mut out, (w, h), label);
        let mut top = PAD;
        if let Some(t) = &self.title {
            svg::text(&mut out, PAD, top + FONT, Anchor::Start, "title", INK, t);
            top += ROW + 2.0;
        }
        let has_points = self.series.iter().any(|s| !s.points.is_empty());
        if !has_points {
            svg::text(
                &mut out,
                w / 2.0,
                h / 2.0,
                Anchor::Middle,
                "empty",
                INK_DIM,
                &self.empty,
            );
            out.push_str("</svg>");
            return out;
        }

        // Ranges and ticks.
        let (x0, x1) = self
            .x_range
            .or_else(|| self.x_extent())
            .unwrap_or((0.0, 1.0));
        let (x0, x1) = if x1 - x0 > 1e-12 {
            (x0, x1)
        } else {
            (x0, x0 + 1.0)
        };
        let (y0, y1) = match (self.y_range, self.y_extent()) {
            (Some((a, b)), _) if self.log_y => (a.max(1e-12).log10(), b.max(1e-12).log10()),
            (Some(r), _) => r,
            (None, Some((a, b))) if self.log_y => (a.floor(), b.ceil().max(a.floor() + 1.0)),
            (None, Some(e)) => padded(e),
            (None, None) => (0.0, 1.0),
        };
        let y_ticks: Vec<f64> = if self.log_y {
            let step = ((y1 - y0) / 5.0).ceil().max(1.0);
            let mut t = ticks(y0, y1, step);
            if y1 - y0 <= 2.0 + 1e-9 {
                // Two decades or fewer: 2 and 5 times each power of ten too.
                let minor = t.iter().flat_map(|d| [d + 2f64.log10(), d + 5f64.log10()]);
                let minor: Vec<f64> = minor.filter(|m| *m <= y1 + 1e-9).collect();
                t.extend(minor);
                t.sort_by(f64::total_cmp);
            }
            t
        } else {
            ticks(y0, y1, nice_step(y1 - y0, 5.0))
        };
        let y_tick_text = |t: f64| {
            if self.log_y {
                let decade = t.floor();
                let mantissa = 10f64.powf(t - decade).round();
                if mantissa <= 1.0 {
                    format!("1e{decade:.0}")
                } else {
                    format!("{mantissa:.0}e{decade:.0}")
                }
            } else {
                tick_label(t)
            }
        };
        let widest = y_ticks
            .iter()
            .map(|t| y_tick_text(*t).chars().count())
            .max()
            .unwrap_or(1);
        let left = PAD + FONT + 8.0 + widest as f64 * CHAR_W + 6.0;

        // Legend: rows above the plot.
        let keys = self.legend_keys();
        let (placed, legend_h) = Self::place_legend(&keys, left, w - PAD, top);
        let top = top + legend_h + 6.0;
        let frame = Frame {
            x0,
            x1,
            y0,
            y1,
            left,
            right: w - PAD - 10.0,
            top,
            bottom: h - PAD - 2.0 * ROW,
            log_y: self.log_y,
        };

        // Grid, frame, ticks.
        let lin = |t: f64| if self.log_y { 10f64.powf(t) } else { t };
        for t in &y_ticks {
            let y = frame.sy(lin(*t));
            svg::line(
                &mut out,
                (frame.left, y),
                (frame.right, y),
                "grid",
                &format!(" stroke=\"{GRID}\""),
            );
            svg::text(
                &mut out,
                frame.left - 6.0,
                y + 4.0,
                Anchor::End,
                "tick",
                INK_DIM,
                &y_tick_text(*t),
            );
        }
        let xstep = {
            let s = nice_step(
                x1 - x0,
                ((frame.right - frame.left) / 60.0).clamp(2.0, 10.0),
            );
            if self.integer_x {
                s.max(1.0).round()
            } else {
                s
            }
        };
        for t in ticks(x0, x1, xstep) {
            let x = frame.sx(t);
            svg::line(
                &mut out,
                (x, frame.bottom),
                (x, frame.bottom + 4.0),
                "frame",
                &format!(" stroke=\"{FRAME}\""),
            );
            svg::text(
                &mut out,
                x,
                frame.bottom + 4.0 + FONT,
                Anchor::Middle,
                "tick",
                INK_DIM,
                &tick_label(t),
            );
        }
        svg::rect(
            &mut out,
            (frame.left, frame.top),
            (frame.right - frame.left, frame.bottom - frame.top),
            &format!(" class=\"frame\" fill=\"none\" stroke=\"{FRAME}\""),
        );
        // Axis labels: x centred under the tick labels (never on the last tick), y rotated.
        svg::text(
            &mut out,
            (frame.left + frame.right) / 2.0,
            h - PAD - 2.0,
            Anchor::Middle,
            "label",
            INK,
            &self.x_label,
        );
        let cy = (frame.top + frame.bottom) / 2.0;
        let _ = write!(
            out,
            "<text x=\"{x}\" y=\"{y}\" text-anchor=\"middle\" class=\"label\" fill=\"{INK}\" transform=\"rotate(-90 {x} {y})\">{}</text>",
            esc(&self.y_label),
            x = n1(PAD + FONT - 2.0),
            y = n1(cy),
        );

        // Spans, bands, bars, rules, lines.
        for s in &self.spans {
            let (a, b) = (frame.sx(s.lo.max(x0)), frame.sx(s.hi.min(x1)));
            svg::rect(
                &mut out,
                (a.min(b), frame.top),
                ((b - a).abs(), frame.bottom - frame.top),
                &format!(" class=\"span\" fill=\"{}\" fill-opacity=\"0.18\"", s.color),
            );
        }
        for s in &self.series {
            draw_series(&mut out, s, &frame);
        }
        for r in &self.rules {
            let y = frame.sy(r.value);
            svg::line(
                &mut out,
                (frame.left, y),
                (frame.right, y),
                "rule",
                &format!(
                    " stroke=\"{}\" stroke-width=\"1.5\" stroke-dasharray=\"3 3\"",
                    r.color
                ),
            );
        }

        draw_legend(&mut out, &placed);
        out.push_str("</svg>");
        out
    }
}

/// One series: its band, then its bars or line and dots, in a `<g class="series">`.
fn draw_series(out: &mut String, s: &Series, frame: &Frame) {
    let _ = write!(
        out,
        "<g class=\"series\" data-name=\"{}\" data-points=\"{}\">",
        esc(&s.name),
        s.points.len()
    );
    if !s.band.is_empty() {
        let upper = s.band.iter().map(|b| (b.0, b.2));
        let lower = s.band.iter().rev().map(|b| (b.0, b.1));
        let pts: Vec<String> = upper
            .chain(lower)
            .map(|(x, y)| format!("{},{}", n1(frame.sx(x)), n1(frame.sy(y))))
            .collect();
        let _ = write!(
            out,
            "<polygon class=\"band\" points=\"{}\" fill=\"{}\" fill-opacity=\"0.22\" stroke=\"none\"/>",
            pts.join(" "),
            s.color
        );
    }
    match s.style {
        Style::Bars { width } => {
            // One path for all bars: a bar per point, from zero to its value.
            let base = frame.sy(if frame.log_y { 1e-12 } else { 0.0 });
            let d: String = s
                .points
                .iter()
                .map(|&(x, y)| {
                    let (a, b) = (frame.sx(x - width / 2.0), frame.sx(x + width / 2.0));
                    format!(
                        "M{},{}V{}H{}V{}Z",
                        n1(a),
                        n1(base),
                        n1(frame.sy(y)),
                        n1(b),
                        n1(base)
                    )
                })
                .collect();
            let _ = write!(
                out,
                "<path class=\"bars\" d=\"{d}\" fill=\"{c}\" fill-opacity=\"0.55\" stroke=\"{c}\" stroke-width=\"0.5\"/>",
                c = s.color
            );
        }
        Style::Line { dashed, markers } => {
            let pts: Vec<String> = s
                .points
                .iter()
                .map(|&(x, y)| format!("{},{}", n1(frame.sx(x)), n1(frame.sy(y))))
                .collect();
            let dash = if dashed {
                " stroke-dasharray=\"6 4\""
            } else {
                ""
            };
            let _ = write!(
                out,
                "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\"{dash}/>",
                pts.join(" "),
                s.color
            );
            if markers {
                for &(x, y) in &s.points {
                    let _ = write!(
                        out,
                        "<circle cx=\"{}\" cy=\"{}\" r=\"2.8\" fill=\"{}\"/>",
                        n1(frame.sx(x)),
                        n1(frame.sy(y)),
                        s.color
                    );
                }
            }
        }
    }
    out.push_str("</g>");
}

/// The legend's entries: a swatch (box, line or both) and the label.
fn draw_legend(out: &mut String, placed: &[Placed]) {
    out.push_str("<g class=\"legend\">");
    for p in placed {
        let y = p.y + FONT / 2.0 + 1.0;
        if p.key.band {
            svg::rect(
                out,
                (p.x, y - 6.0),
                (SWATCH, 12.0),
                &format!(" fill=\"{}\" fill-opacity=\"0.3\"", p.key.color),
            );
        }
        if p.key.line {
            let dash = if p.key.dashed {
                " stroke-dasharray=\"5 3\""
            } else {
                ""
            };
            svg::line(
                out,
                (p.x, y),
                (p.x + SWATCH, y),
                "key",
                &format!(" stroke=\"{}\" stroke-width=\"2\"{dash}", p.key.color),
            );
        }
        svg::text(
            out,
            p.x + SWATCH + 5.0,
            y + 4.0,
            Anchor::Start,
            "legend",
            INK,
            &p.key.label,
        );
    }
    out.push_str("</g>");
}
