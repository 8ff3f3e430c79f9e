//! The console's charts: `headcal-plots` drawn at the size each chart is shown at, so one
//! SVG unit is one CSS pixel and the 12 px labels render at 12 px whatever the window's
//! width. The command line's figures embed the same functions' output (`headcal experiment
//! paper --figures`), byte for byte for the same data and size.

use headcal_core::IterationEvent;
use headcal_plots::Size;

/// The Convergence charts' height (CSS pixels); their width is their container's.
pub const CHART_HEIGHT: f64 = 250.0;
/// The width used before the container has been laid out (or when it reports none).
pub const FALLBACK_WIDTH: f64 = 460.0;

/// The size a chart is drawn at in a container `width` CSS pixels wide (0: unknown).
pub fn chart_size(width: f64) -> Size {
    let w = if width.is_finite() && width >= 1.0 {
        width.round().clamp(240.0, 1600.0)
    } else {
        FALLBACK_WIDTH
    };
    Size::new(w, CHART_HEIGHT)
}

/// The paper's Figures 2-5 as the console shows them: all three joints' encoders per
/// iteration and the estimated zero pose inside the bound's band (degrees).
pub fn joints_chart(its: &[IterationEvent], width: f64) -> String {
    headcal_plots::calibration::joints_chart(its, chart_size(width))
}

/// How the estimate settles into the bound: each joint's estimate minus the latest, with
/// the ±1σ bound as a band (degrees).
pub fn settling_chart(its: &[IterationEvent], width: f64) -> String {
    headcal_plots::calibration::settling_chart(its, chart_size(width))
}

/// The upright residual per iteration on a log axis, against the noise floor.
pub fn residual_chart(its: &[IterationEvent], floor: f64, width: f64) -> String {
    headcal_plots::calibration::residual_chart(its, floor, chart_size(width))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn charts_take_their_container_width_and_a_fallback() {
        assert_eq!(chart_size(0.0), Size::new(FALLBACK_WIDTH, CHART_HEIGHT));
        assert_eq!(chart_size(f64::NAN).width, FALLBACK_WIDTH);
        assert_eq!(chart_size(288.4).width, 288.0);
        assert_eq!(chart_size(100.0).width, 240.0);
        let svg = residual_chart(&[], 0.1, 288.0);
        assert!(svg.contains("width=\"288\"") && svg.contains("no iterations yet"));
        assert!(joints_chart(&[], 600.0).contains("viewBox=\"0 0 600 250\""));
    }
}
