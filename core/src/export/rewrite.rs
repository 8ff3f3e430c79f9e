//! Rewriting some values of a row in place: each chosen value becomes `old + correction`,
//! written in the style of the row's untouched values; every other byte is kept. Shared by
//! the calibrator's `calibrationDelta` and a CAN board's `Zeros`.

use super::number::{decimals, format_like};
use std::ops::Range;

/// What a rewrite changed.
pub(crate) struct Rewritten {
    /// The whole text after.
    pub text: String,
    /// The chosen values before (as numbers).
    pub old: Vec<f64>,
    /// The chosen tokens before and after.
    pub old_tokens: Vec<String>,
    /// The chosen tokens as written after.
    pub new_tokens: Vec<String>,
    /// The chosen values as written after.
    pub new: Vec<f64>,
}

/// Adds `changes` (`(index into the row, correction)`) to the row whose tokens are at
/// `row` in `text`. The caller has checked that every token of the row parses and that the
/// indices are distinct and in range.
pub(crate) fn rewrite(text: &str, row: &[Range<usize>], changes: &[(usize, f64)]) -> Rewritten {
    let value = |i: usize| text[row[i].clone()].parse::<f64>().unwrap_or(0.0);
    let untouched: Vec<usize> = (0..row.len())
        .filter(|j| !changes.iter().any(|(i, _)| i == j))
        .filter_map(|j| decimals(&text[row[j].clone()]))
        .collect();
    let mut out = Rewritten {
        text: text.to_string(),
        old: Vec::new(),
        old_tokens: Vec::new(),
        new_tokens: Vec::new(),
        new: Vec::new(),
    };
    for &(i, c) in changes {
        let token = text[row[i].clone()].to_string();
        let old = value(i);
        let style = match untouched.iter().max() {
            Some(&d) => d,
            None => decimals(&token).unwrap_or(0),
        };
        let new_token = format_like(&token, style, old + c);
        out.new.push(new_token.parse().unwrap_or(old + c));
        out.old.push(old);
        out.old_tokens.push(token);
        out.new_tokens.push(new_token);
    }
    // Replace from the last token back, so earlier ranges stay valid.
    let mut order: Vec<usize> = (0..changes.len()).collect();
    order.sort_by_key(|&k| std::cmp::Reverse(changes[k].0));
    for k in order {
        out.text
            .replace_range(row[changes[k].0].clone(), &out.new_tokens[k]);
    }
    out
}
