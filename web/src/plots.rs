//! The plots, as SVG text: crisp at any device-pixel ratio, cheap to redraw once per
//! iteration, and testable without a browser. Axes get round ticks; a log axis gets decades.

use crate::export::JOINTS;
use headcal_core::IterationEvent;
use std::fmt::Write;

const W: f64 = 460.0;
const H: f64 = 215.0;
const L: f64 = 52.0;
const R: f64 = 12.0;
const T: f64 = 30.0;
const B: f64 = 30.0;

pub struct Series<'a> {
    pub name: &'a str,
    pub color: &'a str,
    pub points: Vec<(f64, f64)>,
    pub dashed: bool,
}

pub struct Chart<'a> {
    pub y_label: &'a str,
    pub log_y: bool,
    pub series: Vec<Series<'a>>,
    /// Horizontal reference lines (value, label).
    pub rules: Vec<(f64, &'a str)>,
}

/// A linear axis label: up to three decimals, no trailing zeros, never "-0".
fn tick_label(t: f64) -> String {
    let text = format!("{t:.3}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" { "0" } else { text }.to_string()
}

fn nice_step(span: f64) -> f64 {
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let n = raw / mag;
    mag * if n < 1.5 {
        1.0
    } else if n < 3.5 {
        2.0
    } else if n < 7.5 {
        5.0
    } else {
        10.0
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

impl Chart<'_> {
    pub fn to_svg(&self) -> String {
        let f = |v: f64| if self.log_y { v.max(1e-12).log10() } else { v };
        let pts: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .collect();
        let mut svg = format!(
            "<svg viewBox=\"0 0 {W} {H}\" class=\"chart\" role=\"img\" aria-label=\"{}\" xmlns=\"http://www.w3.org/2000/svg\">",
            esc(self.y_label)
        );
        if pts.is_empty() {
            let _ = write!(
                svg,
                "<text x=\"{}\" y=\"{}\" class=\"empty\" text-anchor=\"middle\">no iterations yet</text></svg>",
                W / 2.0,
                H / 2.0
            );
            return svg;
        }
        let xmax = pts.iter().map(|p| p.0).fold(1.0, f64::max);
        let ys = pts
            .iter()
            .map(|p| f(p.1))
            .chain(self.rules.iter().map(|r| f(r.0)));
        let (mut y0, mut y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
        if self.log_y {
            y0 = y0.floor();
            y1 = y1.ceil().max(y0 + 1.0);
        } else {
            let pad = ((y1 - y0) * 0.08).max(0.5);
            y0 -= pad;
            y1 += pad;
        }
        let sx = |x: f64| L + x / xmax * (W - L - R);
        let sy = |y: f64| T + (1.0 - (y - y0) / (y1 - y0)) * (H - T - B);
        // Grid and ticks.
        let ticks: Vec<f64> = if self.log_y {
            (y0 as i32..=y1 as i32).map(f64::from).collect()
        } else {
            // Multiples of the step, not sums of it: a sum lands on -1e-14 and reads "-0".
            let st = nice_step(y1 - y0);
            let (k0, k1) = (
                (y0 / st - 1e-9).ceil() as i64,
                (y1 / st + 1e-9).floor() as i64,
            );
            (k0..=k1).map(|k| k as f64 * st).collect()
        };
        for t in ticks {
            let label = if self.log_y {
                format!("1e{t:.0}")
            } else {
                tick_label(t)
            };
            let y = sy(t);
            let _ = write!(
                svg,
                "<line x1=\"{L}\" x2=\"{}\" y1=\"{y:.1}\" y2=\"{y:.1}\" class=\"grid\"/><text x=\"{}\" y=\"{:.1}\" class=\"tick\" text-anchor=\"end\">{label}</text>",
                W - R,
                L - 6.0,
                y + 4.0
            );
        }
        let xstep = nice_step(xmax).max(1.0);
        let mut x = 0.0;
        while x <= xmax + 1e-9 {
            let _ = write!(
                svg,
                "<text x=\"{:.1}\" y=\"{}\" class=\"tick\" text-anchor=\"middle\">{x:.0}</text>",
                sx(x),
                H - B + 16.0
            );
            x += xstep;
        }
        let _ = write!(
            svg,
            "<text x=\"{}\" y=\"{}\" class=\"axis\" text-anchor=\"end\">iteration</text>",
            W - R,
            H - 2.0
        );
        let _ = write!(
            svg,
            "<text x=\"12\" y=\"{}\" class=\"axis\" transform=\"rotate(-90 12 {})\" text-anchor=\"middle\">{}</text>",
            H / 2.0,
            H / 2.0,
            esc(self.y_label)
        );
        for (v, label) in &self.rules {
            let y = sy(f(*v));
            let _ = write!(
                svg,
                "<line x1=\"{L}\" x2=\"{}\" y1=\"{y:.1}\" y2=\"{y:.1}\" class=\"rule\"/><text x=\"{}\" y=\"{:.1}\" class=\"rule-label\" text-anchor=\"end\">{}</text>",
                W - R,
                W - R - 2.0,
                y - 4.0,
                esc(label)
            );
        }
        for s in &self.series {
            let d: Vec<String> = s
                .points
                .iter()
                .map(|&(x, y)| format!("{:.1},{:.1}", sx(x), sy(f(y))))
                .collect();
            let dash = if s.dashed {
                " stroke-dasharray=\"5 4\""
            } else {
                ""
            };
            let _ = write!(
                svg,
                "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"2\"{dash}/>",
                d.join(" "),
                s.color
            );
            if !s.dashed {
                for &(x, y) in &s.points {
                    let _ = write!(
                        svg,
                        "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"2.6\" fill=\"{}\"/>",
                        sx(x),
                        sy(f(y)),
                        s.color
                    );
                }
            }
        }
        // Legend.
        let mut lx = L + 8.0;
        for s in &self.series {
            let dash = if s.dashed {
                " stroke-dasharray=\"5 4\""
            } else {
                ""
            };
            let _ = write!(
                svg,
                "<line x1=\"{lx}\" x2=\"{}\" y1=\"{}\" y2=\"{}\" stroke=\"{}\" stroke-width=\"2\"{dash}/><text x=\"{}\" y=\"{}\" class=\"legend\">{}</text>",
                lx + 16.0,
                13.0,
                13.0,
                s.color,
                lx + 20.0,
                17.0,
                esc(s.name)
            );
            lx += 30.0 + 6.5 * s.name.chars().count() as f64;
        }
        svg.push_str("</svg>");
        svg
    }
}

pub const TILT_COLOR: &str = "#4fc3f7";
pub const SWING_COLOR: &str = "#ffb74d";

/// The paper's Figures 2-5: tilt and swing encoders per iteration (solid), the zero pose
/// the estimate points at (dashed), in degrees.
pub fn joints_chart(its: &[IterationEvent]) -> String {
    let enc = |k: usize| {
        its.iter()
            .map(|i| (i.iteration as f64, i.encoders.get(k).to_degrees()))
            .collect()
    };
    let zero = |k: usize| {
        its.iter()
            .filter_map(|i| {
                i.estimate
                    .map(|e| (i.iteration as f64, -e.get(k).to_degrees()))
            })
            .collect()
    };
    Chart {
        y_label: "encoder (deg)",
        log_y: false,
        series: vec![
            Series {
                name: JOINTS[0],
                color: TILT_COLOR,
                points: enc(0),
                dashed: false,
            },
            Series {
                name: JOINTS[1],
                color: SWING_COLOR,
                points: enc(1),
                dashed: false,
            },
            Series {
                name: "tilt zero",
                color: TILT_COLOR,
                points: zero(0),
                dashed: true,
            },
            Series {
                name: "swing zero",
                color: SWING_COLOR,
                points: zero(1),
                dashed: true,
            },
        ],
        rules: vec![],
    }
    .to_svg()
}

/// The upright residual's norm per iteration on a log axis, against the noise floor.
pub fn residual_chart(its: &[IterationEvent], floor: f64) -> String {
    Chart {
        y_label: "residual norm",
        log_y: true,
        series: vec![Series {
            name: "residual",
            color: "#81c784",
            points: its
                .iter()
                .map(|i| (i.iteration as f64, i.residual_norm))
                .collect(),
            dashed: false,
        }],
        rules: if its.is_empty() {
            vec![]
        } else {
            vec![(floor, "noise floor")]
        },
    }
    .to_svg()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_and_log_charts_render() {
        assert!(residual_chart(&[], 0.1).contains("no iterations yet"));
        let c = Chart {
            y_label: "r",
            log_y: true,
            series: vec![Series {
                name: "a",
                color: "#fff",
                points: vec![(0.0, 0.5), (1.0, 0.01)],
                dashed: false,
            }],
            rules: vec![(0.03, "floor")],
        };
        let svg = c.to_svg();
        assert!(svg.contains("1e-2") && svg.contains("1e0") && svg.contains("floor"));
    }

    #[test]
    fn linear_ticks_are_multiples_of_the_step_and_never_minus_zero() {
        assert_eq!(tick_label(-1e-14), "0");
        assert_eq!(tick_label(0.1 + 0.2), "0.3");
        assert_eq!(tick_label(-20.0), "-20");
        assert_eq!(tick_label(2.5), "2.5");
        // The axis the Convergence panel showed as "60 40 20 -0" after an aborted run.
        let c = Chart {
            y_label: "encoder (deg)",
            log_y: false,
            series: vec![Series {
                name: "tilt",
                color: "#fff",
                points: vec![(0.0, -57.0), (1.0, 57.0)],
                dashed: false,
            }],
            rules: vec![],
        };
        let svg = c.to_svg();
        assert!(!svg.contains(">-0<"), "{svg}");
        for t in ["-40", "-20", ">0<", "20", "40"] {
            assert!(svg.contains(t), "tick {t} missing: {svg}");
        }
    }
}
