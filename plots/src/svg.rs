//! Writing SVG text: escaping, fixed-decimal numbers and the text metrics the layouts use.

use std::fmt::Write;

/// Font size of every chart's text, in CSS pixels (= SVG user units).
pub const FONT: f64 = 12.0;
/// Font size of a figure's title.
pub const TITLE_FONT: f64 = 15.0;
/// Width of an average character at [`FONT`], for layout: DejaVu Sans and system-ui average
/// about 6.6 px at 12 px; a little more keeps labels from touching.
pub const CHAR_W: f64 = 7.0;
/// The font stack written on each chart's root.
pub const FONT_FAMILY: &str = "DejaVu Sans, Verdana, Arial, sans-serif";

/// Text colour of labels and titles (the light theme).
pub const INK: &str = "#222222";
/// Text colour of tick labels.
pub const INK_DIM: &str = "#555555";
/// Grid lines.
pub const GRID: &str = "#e3e6ea";
/// The plot area's frame.
pub const FRAME: &str = "#9aa0a6";
/// Background.
pub const PAPER: &str = "#ffffff";

/// Escapes text and attribute values.
pub fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            c => out.push(c),
        }
    }
    out
}

/// A coordinate with one decimal, never "-0.0" and never NaN (written as 0).
pub fn n1(v: f64) -> String {
    let r = (v * 10.0).round() / 10.0;
    if r == 0.0 || !r.is_finite() {
        "0".into()
    } else if r.fract() == 0.0 {
        format!("{r:.0}")
    } else {
        format!("{r:.1}")
    }
}

/// The estimated width of `text` at [`FONT`].
pub fn text_width(text: &str) -> f64 {
    text.chars().count() as f64 * CHAR_W
}

/// Text anchors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Anchor {
    /// Text starts at the point.
    Start,
    /// Text is centred on the point.
    Middle,
    /// Text ends at the point.
    End,
}

impl Anchor {
    fn as_str(self) -> &'static str {
        match self {
            Anchor::Start => "start",
            Anchor::Middle => "middle",
            Anchor::End => "end",
        }
    }
}

/// Appends a `<text>` element.
pub fn text(svg: &mut String, x: f64, y: f64, anchor: Anchor, class: &str, fill: &str, s: &str) {
    let _ = write!(
        svg,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"{}\" class=\"{class}\" fill=\"{fill}\">{}</text>",
        n1(x),
        n1(y),
        anchor.as_str(),
        esc(s)
    );
}

/// Appends a `<line>`.
pub fn line(
    svg: &mut String,
    (x1, y1): (f64, f64),
    (x2, y2): (f64, f64),
    class: &str,
    extra: &str,
) {
    let _ = write!(
        svg,
        "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" class=\"{class}\"{extra}/>",
        n1(x1),
        n1(y1),
        n1(x2),
        n1(y2)
    );
}

/// Appends a `<rect>`.
pub fn rect(svg: &mut String, (x, y): (f64, f64), (w, h): (f64, f64), extra: &str) {
    let _ = write!(
        svg,
        "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"{extra}/>",
        n1(x),
        n1(y),
        n1(w.max(0.0)),
        n1(h.max(0.0))
    );
}

/// The opening tag of a chart: its size in CSS pixels, the same viewBox, the theme's font.
pub fn open(svg: &mut String, (w, h): (f64, f64), label: &str) {
    let _ = write!(
        svg,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"chart\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" role=\"img\" aria-label=\"{}\" font-family=\"{FONT_FAMILY}\" font-size=\"{FONT}\">",
        esc(label),
        w = n1(w),
        h = n1(h),
    );
    rect(
        svg,
        (0.0, 0.0),
        (w, h),
        &format!(" class=\"bg\" fill=\"{PAPER}\""),
    );
}

/// Splits `s` into lines of at most `width` pixels at [`FONT`], at spaces.
pub fn wrap(s: &str, width: f64) -> Vec<String> {
    let max = ((width / CHAR_W).floor() as usize).max(10);
    let mut lines = Vec::new();
    for para in s.split('\n') {
        let mut cur = String::new();
        for word in para.split(' ') {
            if !cur.is_empty() && cur.chars().count() + 1 + word.chars().count() > max {
                lines.push(std::mem::take(&mut cur));
            }
            if !cur.is_empty() {
                cur.push(' ');
            }
            cur.push_str(word);
        }
        lines.push(cur);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_fixed_and_never_minus_zero() {
        assert_eq!(n1(-0.04), "0");
        assert_eq!(n1(12.0), "12");
        assert_eq!(n1(12.25), "12.3");
        assert_eq!(n1(-3.17), "-3.2");
        assert_eq!(n1(f64::NAN), "0");
    }

    #[test]
    fn escaping_and_wrapping() {
        assert_eq!(esc("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
        let lines = wrap("one two three four five six seven", 10.0 * CHAR_W);
        assert_eq!(lines, ["one two", "three four", "five six", "seven"]);
        assert!(lines.iter().all(|l| l.len() <= 10));
    }
}
