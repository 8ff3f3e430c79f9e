//! Axes: round tick steps, tick labels, and the range a set of values needs.

/// A linear axis label: up to three decimals, no trailing zeros, never "-0".
pub fn tick_label(t: f64) -> String {
    let text = format!("{t:.3}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" { "0" } else { text }.to_string()
}

/// A round step (1, 2 or 5 times a power of ten) that cuts `span` into about `parts`.
pub fn nice_step(span: f64, parts: f64) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / parts.max(1.0);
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

/// The multiples of `step` inside `[lo, hi]` (multiples, not sums: a sum lands on -1e-14
/// and reads "-0").
pub fn ticks(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let (k0, k1) = (
        (lo / step - 1e-9).ceil() as i64,
        (hi / step + 1e-9).floor() as i64,
    );
    (k0..=k1).map(|k| k as f64 * step).collect()
}

/// The smallest and largest finite values, or `None` when there are none.
pub fn extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((a, b)) => Some((a.min(v), b.max(v))),
        })
}

/// A linear range around `(lo, hi)` with 8 % padding; a single value gets ±max(10 %, 0.5).
pub fn padded((lo, hi): (f64, f64)) -> (f64, f64) {
    let span = hi - lo;
    let pad = if span > 1e-12 {
        span * 0.08
    } else {
        (lo.abs() * 0.1).max(0.5)
    };
    (lo - pad, hi + pad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_short_and_never_minus_zero() {
        assert_eq!(tick_label(-1e-14), "0");
        assert_eq!(tick_label(0.1 + 0.2), "0.3");
        assert_eq!(tick_label(-20.0), "-20");
        assert_eq!(tick_label(2.5), "2.5");
    }

    #[test]
    fn steps_are_round_and_ticks_are_multiples() {
        assert_eq!(nice_step(114.0, 5.0), 20.0);
        assert_eq!(nice_step(0.9, 5.0), 0.2);
        assert_eq!(nice_step(0.0, 5.0), 1.0);
        let t = ticks(-57.0, 57.0, 20.0);
        assert_eq!(t, [-40.0, -20.0, 0.0, 20.0, 40.0]);
        assert!(t.iter().all(|v| tick_label(*v) != "-0"));
    }

    #[test]
    fn extents_skip_non_finite_values() {
        assert_eq!(
            extent([1.0, f64::NAN, -2.0, f64::INFINITY]),
            Some((-2.0, 1.0))
        );
        assert_eq!(extent([]), None);
        assert_eq!(padded((3.0, 3.0)), (2.5, 3.5));
    }
}
