//! A heat map over a grid (the basin map): one cell per (column, row), a colour scale beside
//! it, labelled axes. Values are fractions in [0, 1]; a cell without a value yet is grey.

use crate::axis::tick_label;
use crate::chart::Size;
use crate::palette::{PENDING, viridis};
use crate::svg::{self, Anchor, CHAR_W, FONT, FRAME, INK, INK_DIM, esc, n1};
use std::fmt::Write;

/// A heat map. [`HeatMap::to_svg`] draws it at a size.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct HeatMap {
    /// Drawn above the map; `None` where a heading names it.
    pub title: Option<String>,
    /// The x axis's label.
    pub x_label: String,
    /// The y axis's label.
    pub y_label: String,
    /// Column values (x), left to right.
    pub columns: Vec<f64>,
    /// Row values (y), bottom to top.
    pub rows: Vec<f64>,
    /// `values[row][column]` in [0, 1]; `None`: not computed yet.
    pub values: Vec<Vec<Option<f64>>>,
    /// The colour scale's label, e.g. "success (%)"; its ticks read 0 to 100.
    pub scale_label: String,
    /// The unit a cell's tooltip gives its coordinates in, e.g. "°".
    pub unit: String,
}

const PAD: f64 = 8.0;

impl HeatMap {
    fn value(&self, r: usize, c: usize) -> Option<f64> {
        self.values
            .get(r)
            .and_then(|row| row.get(c))
            .copied()
            .flatten()
    }

    /// The map as one `<svg>` element `size` CSS pixels large; cells stay square.
    pub fn to_svg(&self, size: Size) -> String {
        let (w, h) = (size.width.max(160.0), size.height.max(140.0));
        let label = self.title.as_deref().unwrap_or("heat map");
        let mut out = String::new();
        svg::open(&mut out, (w, h), label);
        let mut top = PAD;
        if let Some(t) = &self.title {
            svg::text(&mut out, PAD, top + FONT, Anchor::Start, "title", INK, t);
            top += 20.0;
        }
        let (nc, nr) = (self.columns.len().max(1), self.rows.len().max(1));
        let ytexts: Vec<String> = self.rows.iter().map(|v| tick_label(*v)).collect();
        let widest = ytexts.iter().map(|t| t.chars().count()).max().unwrap_or(1) as f64;
        let left = PAD + FONT + 8.0 + widest * CHAR_W + 6.0;
        let scale_w = 14.0 + 8.0 + 4.0 * CHAR_W + FONT + 12.0;
        let avail_w = w - left - PAD - scale_w;
        let avail_h = h - top - PAD - 2.0 * 18.0 - 4.0;
        let cell = (avail_w / nc as f64).min(avail_h / nr as f64).max(2.0);
        let (gw, gh) = (cell * nc as f64, cell * nr as f64);
        let bottom = top + gh;

        // Cells, row 0 at the bottom.
        // Cells (their stroke on the group), then their values (anchor on the group).
        out.push_str("<g class=\"cells\" stroke=\"#ffffff\" stroke-width=\"0.5\">");
        let show_values = cell >= 26.0;
        let mut values = String::new();
        for r in 0..nr.min(self.rows.len()) {
            for c in 0..nc.min(self.columns.len()) {
                let v = self.value(r, c);
                let (x, y) = (left + c as f64 * cell, bottom - (r + 1) as f64 * cell);
                let fill = v.map_or(PENDING.to_string(), viridis);
                let tip = format!(
                    "{} {}{u}, {} {}{u}: {}",
                    self.x_label_name(),
                    tick_label(self.columns[c]),
                    self.y_label_name(),
                    tick_label(self.rows[r]),
                    v.map_or("pending".into(), |v| format!("{:.0}%", 100.0 * v)),
                    u = self.unit
                );
                let _ = write!(
                    out,
                    "<rect x=\"{}\" y=\"{}\" width=\"{w}\" height=\"{w}\" fill=\"{fill}\" data-value=\"{}\"><title>{}</title></rect>",
                    n1(x),
                    n1(y),
                    v.map_or("".into(), |v| format!("{v:.4}")),
                    esc(&tip),
                    w = n1(cell),
                );
                if let (true, Some(v)) = (show_values, v) {
                    let _ = write!(
                        values,
                        "<text x=\"{}\" y=\"{}\" fill=\"{}\">{:.0}</text>",
                        n1(x + cell / 2.0),
                        n1(y + cell / 2.0 + 4.0),
                        if v > 0.55 { "#111111" } else { "#ffffff" },
                        100.0 * v
                    );
                }
            }
        }
        out.push_str("</g>");
        if !values.is_empty() {
            let _ = write!(
                out,
                "<g class=\"values\" text-anchor=\"middle\">{values}</g>"
            );
        }
        svg::rect(
            &mut out,
            (left, top),
            (gw, gh),
            &format!(" class=\"frame\" fill=\"none\" stroke=\"{FRAME}\""),
        );

        // Axes: every column's value when they fit, else every k-th.
        let every = |n: usize, space: f64, widest: f64| {
            let per = (widest + 10.0) / space.max(1.0);
            (per.ceil() as usize).clamp(1, n.max(1))
        };
        let xw = self
            .columns
            .iter()
            .map(|v| svg::text_width(&tick_label(*v)))
            .fold(0.0, f64::max);
        let kx = every(nc, cell, xw);
        for (c, v) in self.columns.iter().enumerate() {
            if c % kx == 0 || c + 1 == nc {
                let x = left + (c as f64 + 0.5) * cell;
                svg::text(
                    &mut out,
                    x,
                    bottom + 4.0 + FONT,
                    Anchor::Middle,
                    "tick",
                    INK_DIM,
                    &tick_label(*v),
                );
            }
        }
        let ky = every(nr, cell, FONT);
        for (r, t) in ytexts.iter().enumerate() {
            if r % ky == 0 || r + 1 == nr {
                let y = bottom - (r as f64 + 0.5) * cell + 4.0;
                svg::text(&mut out, left - 6.0, y, Anchor::End, "tick", INK_DIM, t);
            }
        }
        svg::text(
            &mut out,
            left + gw / 2.0,
            bottom + 4.0 + FONT + 18.0,
            Anchor::Middle,
            "label",
            INK,
            &self.x_label,
        );
        let cy = top + gh / 2.0;
        let _ = write!(
            out,
            "<text x=\"{x}\" y=\"{y}\" text-anchor=\"middle\" class=\"label\" fill=\"{INK}\" transform=\"rotate(-90 {x} {y})\">{}</text>",
            esc(&self.y_label),
            x = n1(PAD + FONT - 2.0),
            y = n1(cy),
        );

        // Colour scale: 0 to 100 % bottom to top, ticks every 25 %.
        let sx = left + gw + 14.0;
        out.push_str("<g class=\"legend\">");
        let steps = 20;
        for k in 0..steps {
            let v0 = k as f64 / steps as f64;
            let y = bottom - (k + 1) as f64 * gh / steps as f64;
            svg::rect(
                &mut out,
                (sx, y),
                (14.0, gh / steps as f64 + 0.3),
                &format!(" fill=\"{}\"", viridis(v0 + 0.5 / steps as f64)),
            );
        }
        svg::rect(
            &mut out,
            (sx, top),
            (14.0, gh),
            &format!(" fill=\"none\" stroke=\"{FRAME}\""),
        );
        for k in 0..=4 {
            let v = k as f64 / 4.0;
            let y = bottom - v * gh;
            svg::line(
                &mut out,
                (sx + 14.0, y),
                (sx + 18.0, y),
                "frame",
                &format!(" stroke=\"{FRAME}\""),
            );
            svg::text(
                &mut out,
                sx + 21.0,
                y + 4.0,
                Anchor::Start,
                "tick",
                INK_DIM,
                &format!("{:.0}", 100.0 * v),
            );
        }
        let lx = sx + 21.0 + 3.0 * CHAR_W + 8.0 + FONT / 2.0;
        let _ = write!(
            out,
            "<text x=\"{x}\" y=\"{y}\" text-anchor=\"middle\" class=\"legend\" fill=\"{INK}\" transform=\"rotate(-90 {x} {y})\">{}</text>",
            esc(&self.scale_label),
            x = n1(lx),
            y = n1(cy),
        );
        out.push_str("</g></svg>");
        out
    }

    /// The x label without its unit, for tooltips ("start tilt (deg)" reads "start tilt").
    fn x_label_name(&self) -> &str {
        self.x_label.split(" (").next().unwrap_or(&self.x_label)
    }

    fn y_label_name(&self) -> &str {
        self.y_label.split(" (").next().unwrap_or(&self.y_label)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> HeatMap {
        HeatMap {
            title: Some("broyden".into()),
            x_label: "start tilt (deg)".into(),
            y_label: "start swing (deg)".into(),
            columns: vec![0.0, 30.0, 60.0],
            rows: vec![0.0, 30.0],
            values: vec![
                vec![Some(0.0), Some(0.5), None],
                vec![Some(1.0), Some(0.25), Some(0.75)],
            ],
            scale_label: "success (%)".into(),
            unit: "°".into(),
        }
    }

    #[test]
    fn every_cell_is_drawn_with_its_value_and_row_zero_at_the_bottom() {
        let svg = map().to_svg(Size::new(420.0, 300.0));
        let d = roxmltree::Document::parse(&svg).unwrap();
        let cells: Vec<_> = d
            .descendants()
            .filter(|n| n.has_tag_name("rect") && n.attribute("data-value").is_some())
            .collect();
        assert_eq!(cells.len(), 6);
        assert_eq!(cells[2].attribute("fill"), Some(PENDING));
        let y = |i: usize| cells[i].attribute("y").unwrap().parse::<f64>().unwrap();
        assert!(y(0) > y(3), "row 0 must be below row 1");
        let texts: Vec<&str> = d.descendants().filter_map(|n| n.text()).collect();
        for s in [
            "start tilt (deg)",
            "start swing (deg)",
            "success (%)",
            "100",
            "0",
            "broyden",
        ] {
            assert!(texts.contains(&s), "{s} missing: {texts:?}");
        }
    }
}
