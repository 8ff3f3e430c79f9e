//! What leaves the console: numbers formatted for people and the JSON report, which says
//! what it is: when, which robot and session, whether Verify passed, whether the zero was
//! applied, and in which units (the robot's own calibrator file is
//! [`crate::calib_export`]'s; [`with_applied_note`] heads it with the applied state).

use crate::app::{App, AppliedZero, Mode, ResultOrigin, Verify, VerifyResult, summary};
use headcal_core::{CalibrationReport, Joints};
use serde::Serialize;

pub const JOINTS: [&str; 3] = ["tilt", "swing", "pan"];

/// The JSON report's format name; a reader checks it before the fields.
pub const REPORT_FORMAT: &str = "headcal-console-report/2";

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

/// A result and where it stands, as the exports describe it.
#[derive(Clone, Debug, Serialize)]
pub struct ExportContext<'a> {
    pub format: &'static str,
    /// When the export was made (UTC).
    pub exported_at: String,
    pub exported_at_unix_s: f64,
    pub units: Units,
    pub mode: Mode,
    /// The robot and session the result was computed on (and its zero then).
    pub origin: Option<&'a ResultOrigin>,
    /// The bridge's address, in live mode.
    pub bridge: Option<&'a str>,
    pub report: &'a CalibrationReport,
    pub verify: Option<&'a VerifyResult>,
    /// `null` while the zero has not been applied.
    pub zero_applied: Option<AppliedExport<'a>>,
    /// Offline: the simulator's true offsets.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub simulator_truth: Option<Joints>,
}

/// The units of every number in the export.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Units {
    /// Offsets, their sigmas, encoders, the mount misalignment.
    pub angles: &'static str,
    /// The accelerometer's bias (`report.model.parameters`' bias x/y/z).
    pub bias: &'static str,
    /// The accelerometer's scale error: a ratio (0.01 is 1%).
    pub scale: &'static str,
    pub time: &'static str,
    pub unix_time: &'static str,
}

/// [`AppliedZero`] with its time in words.
#[derive(Clone, Debug, Serialize)]
pub struct AppliedExport<'a> {
    #[serde(flatten)]
    pub applied: &'a AppliedZero,
    pub at: String,
}

impl<'a> ExportContext<'a> {
    /// The app's result at page time `now`, or `None` without one.
    pub fn of(app: &'a App, now: f64, bridge: Option<&'a str>) -> Option<Self> {
        let report = app.report.as_ref()?;
        let unix = app.unix_at_zero() + now;
        Some(ExportContext {
            format: REPORT_FORMAT,
            exported_at: summary::iso_utc(unix),
            exported_at_unix_s: unix,
            units: Units {
                angles: "rad",
                bias: "m/s²",
                scale: "ratio (0.01 = 1%)",
                time: "s",
                unix_time: "s since 1970-01-01 UTC",
            },
            mode: app.mode,
            origin: app.origin.as_ref(),
            bridge: bridge.filter(|_| app.mode == Mode::Live),
            report,
            verify: match &app.verify {
                Some(Verify::Done(v)) => Some(v),
                _ => None,
            },
            zero_applied: app.applied.as_ref().map(|a| AppliedExport {
                applied: a,
                at: summary::iso_utc(a.unix_s),
            }),
            simulator_truth: app.truth(),
        })
    }
}

/// The downloadable JSON: the core's report (`report`), with where it came from and what
/// became of it.
pub fn report_json(ctx: &ExportContext) -> String {
    serde_json::to_string_pretty(ctx).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"))
}

/// The applied state in words, when the result's zero was applied through the bridge: so
/// nobody applies it twice (once more through the bridge, or also into the robot's file
/// while the bridge still adds it).
pub fn applied_note(ctx: &ExportContext) -> Option<String> {
    ctx.zero_applied.as_ref().map(|a| {
        let via = if ctx.mode == Mode::Live {
            " through headcal serve"
        } else {
            ""
        };
        format!(
            "APPLIED{via} on {} (session {}) at {}: its encoders read true angles now. \
             Do not apply these offsets again. If you also write them into head-calib.xml, restart headcal serve \
             when the robot restarts: otherwise its applied zero and the file would count them twice.\n\n",
            a.applied.robot, a.applied.session, a.at
        )
    })
}

/// The export panel's text: [`applied_note`] first, then `text`.
pub fn with_applied_note(ctx: &ExportContext, text: String) -> String {
    match applied_note(ctx) {
        Some(note) => note + &text,
        None => text,
    }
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
