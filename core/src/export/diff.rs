//! A unified diff (the `diff -u` / `git diff` format) between two versions of a text, for a
//! person to read before a file is written.

use std::fmt::Write;

/// Lines of context around each change, as `diff -u` prints by default.
pub const CONTEXT: usize = 3;

/// The unified diff turning `old` into `new`, labelled `old_label` and `new_label`; empty
/// when the texts are equal. It is exact for edits that keep the number of lines (what the
/// exporters make); other edits come out as one hunk replacing the changed span.
pub fn unified_diff(old: &str, new: &str, old_label: &str, new_label: &str) -> String {
    if old == new {
        return String::new();
    }
    let a: Vec<&str> = old.split_inclusive('\n').collect();
    let b: Vec<&str> = new.split_inclusive('\n').collect();
    // Changed spans as (start, end_a, end_b), each over lines [start, end).
    let spans: Vec<(usize, usize, usize)> = if a.len() == b.len() {
        let mut spans = Vec::new();
        let mut i = 0;
        while i < a.len() {
            if a[i] == b[i] {
                i += 1;
                continue;
            }
            let start = i;
            while i < a.len() && a[i] != b[i] {
                i += 1;
            }
            spans.push((start, i, i));
        }
        spans
    } else {
        let head = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
        let tail = a[head..]
            .iter()
            .rev()
            .zip(b[head..].iter().rev())
            .take_while(|(x, y)| x == y)
            .count();
        vec![(head, a.len() - tail, b.len() - tail)]
    };
    let mut out = format!("--- {old_label}\n+++ {new_label}\n");
    // Join spans whose contexts touch, as diff does.
    let mut k = 0;
    while k < spans.len() {
        let mut last = k;
        while last + 1 < spans.len() && spans[last + 1].0 <= spans[last].1 + 2 * CONTEXT {
            last += 1;
        }
        let from = spans[k].0.saturating_sub(CONTEXT);
        let shift = |end_a: usize, end_b: usize| end_b as isize - end_a as isize;
        let to_a = (spans[last].1 + CONTEXT).min(a.len());
        let to_b = (to_a as isize + shift(spans[last].1, spans[last].2)) as usize;
        let _ = writeln!(
            out,
            "@@ -{} +{} @@",
            range(from, to_a - from),
            range(from, to_b - from)
        );
        let mut line = from;
        for &(start, end_a, end_b) in &spans[k..=last] {
            for l in &a[line..start] {
                push(&mut out, ' ', l);
            }
            for l in &a[start..end_a] {
                push(&mut out, '-', l);
            }
            for l in &b[start..end_b] {
                push(&mut out, '+', l);
            }
            line = end_a;
        }
        for l in &a[line..to_a] {
            push(&mut out, ' ', l);
        }
        k = last + 1;
    }
    out
}

/// `start,len` with 1-based lines; an empty range names the line before it.
fn range(start: usize, len: usize) -> String {
    match len {
        0 => format!("{start},0"),
        1 => format!("{}", start + 1),
        n => format!("{},{n}", start + 1),
    }
}

fn push(out: &mut String, mark: char, line: &str) {
    out.push(mark);
    out.push_str(line);
    if !line.ends_with('\n') {
        out.push_str("\n\\ No newline at end of file\n");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_texts_have_no_diff() {
        assert_eq!(unified_diff("a\nb\n", "a\nb\n", "x", "y"), "");
    }

    #[test]
    fn one_changed_line_in_context_as_diff_u_prints_it() {
        let old = "1\n2\n3\n4\n5\n6\n7\n8\n9\n";
        let new = "1\n2\n3\n4\nfive\n6\n7\n8\n9\n";
        assert_eq!(
            unified_diff(old, new, "a/f", "b/f"),
            "--- a/f\n+++ b/f\n@@ -2,7 +2,7 @@\n 2\n 3\n 4\n-5\n+five\n 6\n 7\n 8\n"
        );
    }

    #[test]
    fn near_changes_share_a_hunk_and_far_ones_do_not() {
        let old: String = (1..=30).map(|i| format!("{i}\n")).collect();
        let new = old
            .replace("\n3\n", "\nthree\n")
            .replace("\n6\n", "\nsix\n")
            .replace("\n25\n", "\ntwenty-five\n");
        let d = unified_diff(&old, &new, "a", "b");
        assert_eq!(d.matches("@@ -").count(), 2, "{d}");
        assert!(
            d.contains("@@ -1,9 +1,9 @@\n 1\n 2\n-3\n+three\n 4\n 5\n-6\n+six\n 7\n 8\n 9\n"),
            "{d}"
        );
        assert!(d.contains("@@ -22,7 +22,7 @@\n"), "{d}");
    }

    #[test]
    fn a_last_line_without_newline_is_marked() {
        let d = unified_diff("a\nb", "a\nc", "x", "y");
        assert_eq!(
            d,
            "--- x\n+++ y\n@@ -1,2 +1,2 @@\n a\n-b\n\\ No newline at end of file\n+c\n\\ No newline at end of file\n"
        );
    }

    #[test]
    fn edits_that_change_the_line_count_come_out_as_one_hunk() {
        let d = unified_diff("a\nb\nc\n", "a\nx\ny\nc\n", "x", "y");
        assert_eq!(d, "--- x\n+++ y\n@@ -1,3 +1,4 @@\n a\n-b\n+x\n+y\n c\n");
    }
}
