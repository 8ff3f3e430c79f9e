//! What leaves the console: numbers formatted for people, the core's JSON report and a
//! configuration snippet for the robot.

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

/// A YARP-style `.ini` group for the robot's configuration (iCub reads neck calibration
/// offsets in degrees, in joint order).
pub fn config_snippet(report: &CalibrationReport) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "# headcal neck calibration · method {} · {}\n",
        report.method.name(),
        crate::app::verdict_text(&report.verdict)
    ));
    s.push_str("# true angle = encoder + offset; joint order: tilt swing pan\n");
    s.push_str("[NECK_CALIBRATION]\n");
    let fmt = |j: Joints, f: &dyn Fn(f64) -> f64, p: usize| {
        format!("({:.p$} {:.p$} {:.p$})", f(j.tilt), f(j.swing), f(j.pan))
    };
    match report.offsets {
        Some(o) => {
            s.push_str(&format!("offsets_deg   {}\n", fmt(o, &f64::to_degrees, 4)));
            s.push_str(&format!("offsets_rad   {}\n", fmt(o, &|x| x, 6)));
            if let Some(sg) = report.sigma {
                s.push_str(&format!("sigma_deg     {}\n", fmt(sg, &f64::to_degrees, 4)));
            }
            if let Some(z) = report.zero_pose {
                s.push_str(&format!("zero_pose_deg {}\n", fmt(z, &f64::to_degrees, 4)));
            }
        }
        None => s.push_str("# no estimate: nothing to apply\n"),
    }
    s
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
