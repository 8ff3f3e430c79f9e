//! Writing a changed number the way the file wrote the old one.

/// Decimals written for a changed value at least (0.001 degrees, finer than the iCub's
/// encoders: 1 iCub degree = 360/65536 = 0.0055 degrees).
pub(crate) const MIN_DECIMALS: usize = 3;

/// Rounds to [`MIN_DECIMALS`] decimals (corrections are quantised so that applying one and
/// then its opposite gives the original numbers back exactly).
pub(crate) fn quantise(v: f64) -> f64 {
    let scale = 10f64.powi(MIN_DECIMALS as i32);
    (v * scale).round() / scale + 0.0
}

/// Decimals after the point in a plain decimal token ("8.7" → 1, "0" → 0); `None` for
/// other notations (exponents).
pub(crate) fn decimals(token: &str) -> Option<usize> {
    if token.contains(['e', 'E']) {
        return None;
    }
    Some(token.split_once('.').map_or(0, |(_, f)| f.len()))
}

/// `value` written in its row's style: at least `row_decimals` decimals (those of the values
/// the patch does not touch, so the style survives patching back and forth), more where it
/// needs them, up to `max(row, old token's, MIN_DECIMALS)`; never as `-0`.
pub(crate) fn format_like(old_token: &str, row_decimals: usize, value: f64) -> String {
    let keep = row_decimals;
    let most = keep.max(decimals(old_token).unwrap_or(0)).max(MIN_DECIMALS);
    let mut s = format!("{value:.most$}");
    if s.contains('.') {
        let mut extra = most - keep;
        while extra > 0 && s.ends_with('0') {
            s.pop();
            extra -= 1;
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    match s.strip_prefix('-') {
        Some(abs) if abs.bytes().all(|b| b == b'0' || b == b'.') => abs.to_string(),
        _ => s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_rows_style() {
        assert_eq!(format_like("8.7", 1, 8.7), "8.7");
        assert_eq!(format_like("8.7", 1, 10.0), "10.0");
        assert_eq!(format_like("8.7", 1, 6.466), "6.466");
        assert_eq!(
            format_like("-18.256", 1, 5.2),
            "5.2",
            "the row's style, not the token's"
        );
        assert_eq!(format_like("0", 0, 1.0), "1");
        assert_eq!(format_like("0", 0, -2.25), "-2.25");
        assert_eq!(format_like("1.25", 0, 0.0), "0");
        assert_eq!(format_like("0.00", 2, 1.5), "1.50");
        assert_eq!(format_like("0.12345", 1, 0.12345), "0.12345");
        assert_eq!(format_like("1e-3", 1, 0.5), "0.5");
    }

    #[test]
    fn never_writes_minus_zero() {
        assert_eq!(format_like("0.0", 1, -0.0), "0.0");
        assert_eq!(format_like("0.0", 1, -0.0001), "0.0");
        assert_eq!(format_like("0", 0, -0.0004), "0");
    }

    #[test]
    fn quantises_to_a_thousandth() {
        assert_eq!(quantise(1.23456), 1.235);
        assert_eq!(quantise(-0.0004), 0.0);
        assert!(quantise(-0.0004).is_sign_positive());
    }
}
