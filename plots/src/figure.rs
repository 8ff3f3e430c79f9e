//! A figure for a file: a title, panels on a grid, and a caption saying what made it. Each
//! panel is a chart's own `<svg>`, embedded byte for byte (inside a translated group), so a
//! figure's panel is exactly what the console draws for the same data and size.

use crate::chart::Size;
use crate::svg::{self, Anchor, FONT, INK, INK_DIM, PAPER, TITLE_FONT, esc, n1};
use std::fmt::Write;

/// A drawn panel: its SVG and the size it was drawn at.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// The chart's `<svg>` element as text.
    pub svg: String,
    /// The size it was drawn at (CSS pixels).
    pub size: Size,
}

/// A titled, captioned grid of panels.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// The title above the panels.
    pub title: String,
    /// What the figure shows and the command and seed that made it; wrapped to the width.
    pub caption: String,
    /// Panels per row.
    pub columns: usize,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
}

const MARGIN: f64 = 12.0;
const GAP: f64 = 10.0;
const LINE: f64 = 16.0;

impl Figure {
    /// The figure as a standalone SVG document.
    pub fn to_svg(&self) -> String {
        let cols = self.columns.max(1);
        let rows: Vec<&[Panel]> = self.panels.chunks(cols).collect();
        let col_w: Vec<f64> = (0..cols)
            .map(|c| {
                rows.iter()
                    .filter_map(|r| r.get(c))
                    .map(|p| p.size.width)
                    .fold(0.0, f64::max)
            })
            .collect();
        let row_h: Vec<f64> = rows
            .iter()
            .map(|r| r.iter().map(|p| p.size.height).fold(0.0, f64::max))
            .collect();
        let inner_w = col_w.iter().sum::<f64>() + GAP * (cols.saturating_sub(1)) as f64;
        // Bold title characters are about 0.65 em wide.
        let title_w = self.title.chars().count() as f64 * TITLE_FONT * 0.65;
        let width = (inner_w.max(title_w) + 2.0 * MARGIN).max(320.0);
        let caption = svg::wrap(&self.caption, width - 2.0 * MARGIN);
        let head = MARGIN + TITLE_FONT + 10.0;
        let body = row_h.iter().sum::<f64>() + GAP * (rows.len().saturating_sub(1)) as f64;
        let height = head + body + 10.0 + LINE * caption.len() as f64 + MARGIN;

        let mut out = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"figure\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"{}\" font-size=\"{FONT}\">",
            svg::FONT_FAMILY,
            w = n1(width),
            h = n1(height)
        );
        let _ = write!(out, "<title>{}</title>", esc(&self.title));
        svg::rect(
            &mut out,
            (0.0, 0.0),
            (width, height),
            &format!(" fill=\"{PAPER}\""),
        );
        let _ = write!(
            out,
            "<text x=\"{}\" y=\"{}\" class=\"figure-title\" fill=\"{INK}\" font-size=\"{TITLE_FONT}\" font-weight=\"bold\">{}</text>",
            n1(MARGIN),
            n1(MARGIN + TITLE_FONT),
            esc(&self.title)
        );
        let mut y = head;
        for (r, row) in rows.iter().enumerate() {
            let mut x = MARGIN;
            for (c, p) in row.iter().enumerate() {
                let _ = write!(
                    out,
                    "<g class=\"panel\" transform=\"translate({},{})\">",
                    n1(x),
                    n1(y)
                );
                out.push_str(&p.svg);
                out.push_str("</g>");
                x += col_w[c] + GAP;
            }
            y += row_h[r] + GAP;
        }
        y += 10.0 - GAP;
        for line in &caption {
            y += LINE;
            svg::text(
                &mut out,
                MARGIN,
                y - 4.0,
                Anchor::Start,
                "caption",
                INK_DIM,
                line,
            );
        }
        out.push_str("</svg>");
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chart::{Chart, Series};

    #[test]
    fn panels_are_embedded_byte_for_byte_with_title_and_caption() {
        let size = Size::new(300.0, 200.0);
        let a = Chart {
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![Series::line("s", "#000", vec![(0.0, 0.0), (1.0, 1.0)])],
            ..Chart::default()
        }
        .to_svg(size);
        let f = Figure {
            title: "A <title>".into(),
            caption: "made by `headcal experiment paper --seed 1` on purpose".into(),
            columns: 2,
            panels: vec![
                Panel {
                    svg: a.clone(),
                    size,
                },
                Panel {
                    svg: a.clone(),
                    size,
                },
                Panel {
                    svg: a.clone(),
                    size,
                },
            ],
        };
        let svg = f.to_svg();
        assert_eq!(svg.matches(&a).count(), 3);
        let d = roxmltree::Document::parse(&svg).unwrap();
        let root = d.root_element();
        assert_eq!(root.attribute("width"), Some("634"));
        let texts: Vec<&str> = d.descendants().filter_map(|n| n.text()).collect();
        assert!(texts.contains(&"A <title>"));
        assert!(texts.iter().any(|t| t.contains("--seed 1")));
    }
}
