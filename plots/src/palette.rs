//! Colours: mid-tone series colours that read on white paper and on the console's dark
//! panels, and a perceptually even colour map for heat maps.

use headcal_core::Method;

/// Tilt, swing, pan.
pub const JOINT_COLORS: [&str; 3] = ["#2f8fd8", "#e8890c", "#3aa655"];
/// The bound (CRB) and other references.
pub const BOUND: &str = "#d9534f";
/// A neutral key colour (a style explained in the legend).
pub const NEUTRAL: &str = "#8a929c";
/// A heat-map cell with no value yet.
pub const PENDING: &str = "#c9ced6";
/// Extra series colours after the joints' (Table III's five entries).
pub const MORE: [&str; 2] = ["#8e6bd0", "#b0413e"];

/// One colour per method, the same in every figure.
pub fn method_color(m: Method) -> &'static str {
    match m {
        Method::Systematic => "#8e6bd0",
        Method::Broyden => "#2f8fd8",
        Method::BroydenSafe => "#e8890c",
        Method::Designed => "#3aa655",
    }
}

/// Viridis (matplotlib's default map: perceptually even, readable in grey and by
/// colour-blind readers) at `v` in [0, 1], interpolated between nine of its samples.
pub fn viridis(v: f64) -> String {
    const STOPS: [(f64, f64, f64); 9] = [
        (68.0, 1.0, 84.0),
        (71.0, 44.0, 122.0),
        (59.0, 81.0, 139.0),
        (44.0, 113.0, 142.0),
        (33.0, 144.0, 141.0),
        (39.0, 173.0, 129.0),
        (92.0, 200.0, 99.0),
        (170.0, 220.0, 50.0),
        (253.0, 231.0, 37.0),
    ];
    let v = if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let f = v * (STOPS.len() - 1) as f64;
    let i = (f.floor() as usize).min(STOPS.len() - 2);
    let k = f - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * k).round() as u8;
    format!(
        "#{:02x}{:02x}{:02x}",
        mix(a.0, b.0),
        mix(a.1, b.1),
        mix(a.2, b.2)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_runs_from_purple_to_yellow_and_clamps() {
        assert_eq!(viridis(0.0), "#440154");
        assert_eq!(viridis(1.0), "#fde725");
        assert_eq!(viridis(2.0), "#fde725");
        assert_eq!(viridis(f64::NAN), "#440154");
        assert_eq!(viridis(0.5), "#21908d");
    }
}
