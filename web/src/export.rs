//! What leaves the console: numbers formatted for people and the core's JSON report (the
//! robot's own calibrator file is [`crate::calib_export`]'s).

use headcal_core::{CalibrationReport, Joints};

pub const JOINTS: [&str; 3] = ["tilt", "swing", "pan"];

/// `12.345° ± 0.210°`, or without the ± where there is no sigma.
pub fn deg(v: f64, sigma: Option<f64>) -> String {
    match sigma {
        Some(s) => format!("{:+.3}° ± {:.3}°", v.to_degrees(), s.to_degrees()),
        None => format!("{:+.3}°", v.to_degrees()),
    }
}

pub fn rad(v: f64, sigma: Option<f64>) -> String {
    match sigma {
        Some(s) => format!("{v:+.5} ± {s:.5} rad"),
        None => format!("{v:+.5} rad"),
    }
}

/// The downloadable JSON: the core's report, plus the truth when it is a simulation.
pub fn report_json(report: &CalibrationReport, truth: Option<Joints>) -> String {
    let value = match truth {
        Some(t) => serde_json::json!({ "report": report, "simulator_truth": t }),
        None => serde_json::json!({ "report": report }),
    };
    serde_json::to_string_pretty(&value).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_degrees_with_uncertainty() {
        assert_eq!(
            deg(std::f64::consts::PI / 6.0, Some(0.01)),
            "+30.000° ± 0.573°"
        );
        assert_eq!(rad(0.5, None), "+0.50000 rad");
    }
}
