//! Plain-text tables for the terminal: every column as wide as its widest cell (header
//! included), the first column left-aligned and the others right-aligned, so rows line up
//! whatever a label's width (`(pi/6, pi/6)` beside `(pi/6, pi/12)`).

/// A table built row by row, then rendered.
#[derive(Clone, Debug, Default)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these column headers (units in them, e.g. "MAE (rad)").
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Table {
        Table {
            header: header.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    /// Adds a row; missing cells are blank, extra cells are kept.
    pub fn row<S: Into<String>>(&mut self, cells: impl IntoIterator<Item = S>) {
        self.rows.push(cells.into_iter().map(Into::into).collect());
    }

    /// The table, one line per row after the header, columns two spaces apart, no
    /// trailing spaces.
    pub fn render(&self) -> String {
        let cols = std::iter::once(&self.header)
            .chain(&self.rows)
            .map(Vec::len)
            .max()
            .unwrap_or(0);
        let width = |c: usize| {
            std::iter::once(&self.header)
                .chain(&self.rows)
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        };
        let widths: Vec<usize> = (0..cols).map(width).collect();
        let mut out = String::new();
        for row in std::iter::once(&self.header).chain(&self.rows) {
            let mut line = String::new();
            for (c, w) in widths.iter().enumerate() {
                let cell = row.get(c).map_or("", String::as_str);
                let pad = w - cell.chars().count();
                if c > 0 {
                    line.push_str("  ");
                }
                if c == 0 {
                    line.push_str(cell);
                    line.push_str(&" ".repeat(pad));
                } else {
                    line.push_str(&" ".repeat(pad));
                    line.push_str(cell);
                }
            }
            out.push_str(line.trim_end());
            out.push('\n');
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_line_up_whatever_the_label_width() {
        let mut t = Table::new(["start (rad)", "MAE (rad)", "paper"]);
        t.row(["(pi/6, pi/6)", "0.0645", "1/10"]);
        t.row(["(pi/6, pi/12)", "0.0329", "—"]);
        let text = t.render();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        // Every row's cells end at the same columns: the right edges line up.
        let ends = |l: &str, cell: &str| {
            l.find(cell)
                .map(|i| l[..i].chars().count() + cell.chars().count())
        };
        assert_eq!(ends(lines[1], "0.0645"), ends(lines[2], "0.0329"));
        assert_eq!(ends(lines[0], "MAE (rad)"), ends(lines[1], "0.0645"));
        assert_eq!(lines[1].chars().count(), lines[2].chars().count());
        assert_eq!(lines[0], "start (rad)    MAE (rad)  paper");
    }
}
