//! The iCub's calibrator file, patched with headcal's result.
//!
//! An iCub applies each joint's zero through its calibrator's configuration in
//! robots-configuration, `calibrators/head-calib.xml`: a `<device type="parametricCalibratorEth">`
//! whose `<group name="CALIBRATION">` holds `<param name="calibrationDelta">`, one value per
//! joint of the part (head: neck pitch, roll, yaw, then the eyes), in degrees.
//!
//! **What a delta does** (docs/icub-calibration.md has the sources): the calibrator adds
//! `calibrationDelta` to `calibrationZero` (robotology/icub-main,
//! `src/libraries/icubmod/parametricCalibratorEth/parametricCalibratorEth.cpp`,
//! `paramZero += calibrationDelta`), and the board reports the joint's position minus that
//! sum (robotology/icub-firmware, `AbsEncoder.c`: `position = … - zero`). So raising a
//! joint's delta by `d` degrees lowers every reading of that joint by `d`: the pose that
//! reads 0 moves `d` degrees the joint's positive way. iCub's calibration guide says the same
//! as `Delta = Theta - Theta_desired` (the reading minus the true angle at one pose).
//!
//! **headcal's result in those terms**: headcal's chain angle is `q = e + theta0`, `e` the
//! encoder as the bridge reads it (radians), and the bridge reads `e = sign * (robot's
//! reading)` per joint ([`NeckJoints::signs`]). The robot's reading minus the true angle is
//! then `-sign * theta0`, so the new delta is `old - sign * theta0` (degrees): after the
//! robot restarts, its readings are true angles and its `startupPosition` of 0 is the true
//! zero. The offsets must be relative to the robot's own readings (no zero applied by the
//! bridge when the calibration ran).

use super::diff::unified_diff;
use super::number::quantise;
use super::rewrite::rewrite;
use super::xml_scan::line_of;
use crate::{CalibrationReport, Joints};
use locate::find;

mod locate;

/// The device type whose `calibrationDelta` this module writes.
pub const CALIBRATOR: &str = "parametricCalibratorEth";

/// Calibration types whose use of `calibrationDelta` was read in the firmware: 3 (absolute
/// digital encoder) and 12 (absolute sensor), the iCub necks' in robots-configuration.
pub const CHECKED_TYPES: [&str; 2] = ["3", "12"];

/// A correction larger than this (degrees) is worth a second look at the signs.
pub const LARGE_CORRECTION_DEG: f64 = 10.0;

/// Where the neck is in the calibrator's joint list, and how the robot's joints turn
/// against headcal's chain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeckJoints {
    /// Index in `calibrationDelta` of the tilt, swing and pan joints (iCub head part: 0 neck
    /// pitch, 1 neck roll, 2 neck yaw; the robot configuration's `joints.indices`).
    pub indices: [usize; 3],
    /// Per joint, +1 or -1: headcal's chain angle is `sign * the robot's reading` (the YARP
    /// link's `signs`). +1 for all three unless the robot's model says otherwise.
    pub signs: [f64; 3],
    /// Refuse a calibrator that does not name itself a head's (guards against patching an
    /// arm's file by mistake).
    pub require_head: bool,
}

impl Default for NeckJoints {
    fn default() -> Self {
        NeckJoints {
            indices: [0, 1, 2],
            signs: [1.0; 3],
            require_head: true,
        }
    }
}

/// Why a calibrator file was not patched. Nothing is written in any of these cases.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IcubCalibError {
    /// The file is not XML that yarprobotinterface could read (the file's fault).
    #[error("malformed XML, line {line}: {reason}")]
    MalformedXml {
        /// The 1-based line where reading failed.
        line: usize,
        /// What the XML reader said.
        reason: String,
    },
    /// No `<device type="parametricCalibratorEth">` in the file.
    #[error(
        "no <device type=\"{CALIBRATOR}\"> in the file (devices found: {found}); a CAN iCub's \
         parametricCalibrator does not apply calibrationDelta: its zero is the board's Zeros \
         (in the mechanicals file its canmotioncontrol device includes; `headcal export icub \
         --icub-config DIR` patches it)"
    )]
    NoCalibrator {
        /// The device types the file has, for the message.
        found: String,
    },
    /// The calibrator does not look like the head's (its name and deviceName lack "head").
    #[error(
        "the calibrator on line {line} is \"{name}\", not a head's: give the head's calibrator \
         file (calibrators/head-calib.xml), or allow any device if this robot names it otherwise"
    )]
    NotTheHead {
        /// The calibrator's line.
        line: usize,
        /// Its `name` attribute.
        name: String,
    },
    /// The calibrator has no `calibrationDelta` in its `CALIBRATION` group.
    #[error(
        "the {CALIBRATOR} on line {line} has no <param name=\"calibrationDelta\"> in its \
         <group name=\"CALIBRATION\">"
    )]
    NoCalibrationDelta {
        /// The calibrator's line.
        line: usize,
    },
    /// More than one candidate: which one the robot reads is not for headcal to guess.
    #[error("calibrationDelta appears more than once (lines {lines:?}): keep one")]
    Ambiguous {
        /// The lines of every candidate.
        lines: Vec<usize>,
    },
    /// Fewer values than the neck's largest index needs.
    #[error("calibrationDelta on line {line} has {found} values; the neck needs index {needed}")]
    TooFewValues {
        /// The values' line.
        line: usize,
        /// How many values it holds.
        found: usize,
        /// The largest neck index ([`NeckJoints::indices`]).
        needed: usize,
    },
    /// The value count differs from the part's `joints` (the calibrator itself refuses that).
    #[error(
        "calibrationDelta on line {line} has {found} values but GENERAL says joints = {joints}: \
         the calibrator refuses such a file; fix it first"
    )]
    CountMismatch {
        /// The values' line.
        line: usize,
        /// How many values it holds.
        found: usize,
        /// The part's `joints` in its `GENERAL` group.
        joints: usize,
    },
    /// A value that is not a finite number.
    #[error("calibrationDelta on line {line}: \"{token}\" is not a number")]
    NotANumber {
        /// The values' line.
        line: usize,
        /// The offending token as written.
        token: String,
    },
    /// Markup or CDATA inside the param's values.
    #[error("calibrationDelta on line {line} holds markup, not only numbers")]
    NotPlainText {
        /// The values' line.
        line: usize,
    },
    /// The neck mapping itself is wrong (the caller's input).
    #[error("bad neck mapping: {0}")]
    BadMapping(String),
    /// The calibration did not converge: its offsets must not reach a robot.
    #[error("the calibration did not converge ({reason}): nothing to write")]
    NotConverged {
        /// The report's verdict, in words.
        reason: String,
    },
    /// A converged report without offsets, or with non-finite ones.
    #[error("the report holds no usable offsets")]
    NoOffsets,
    /// The data determine none of the three joints.
    #[error("nothing to write: {reason}")]
    Undetermined {
        /// The undetermined joints, in words.
        reason: String,
    },
}

/// Something a person should read before using the patched file.
#[derive(Clone, Debug, PartialEq)]
pub enum CalibWarning {
    /// A neck joint's `calibrationType` is one whose firmware was not read for this.
    UncheckedType {
        /// The joint's index in the part (as in `calibrationDelta`).
        joint: usize,
        /// Its `calibrationType` as written.
        calibration_type: String,
    },
    /// A joint whose offset the data cannot determine: its delta is left as it was.
    Undetermined {
        /// The joint's index in the part (as in `calibrationDelta`).
        joint: usize,
        /// Which joint and why, in words.
        reason: String,
    },
    /// A correction over [`LARGE_CORRECTION_DEG`].
    LargeCorrection {
        /// The joint's index in the part (as in `calibrationDelta`).
        joint: usize,
        /// The correction (degrees).
        degrees: f64,
    },
}

impl std::fmt::Display for CalibWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CalibWarning::UncheckedType {
                joint,
                calibration_type,
            } => write!(
                f,
                "joint {joint} uses calibrationType {calibration_type}: headcal checked how the \
                 firmware applies calibrationDelta for types 3 and 12 only"
            ),
            CalibWarning::Undetermined { joint, reason } => write!(
                f,
                "joint {joint} is left as it was: {reason}; only the other joints are corrected"
            ),
            CalibWarning::LargeCorrection { joint, degrees } => write!(
                f,
                "joint {joint} moves by {degrees:+.3} degrees: if that is not expected, check \
                 the joint's sign before restarting the robot"
            ),
        }
    }
}

/// The patched file and what changed in it.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibPatch {
    /// The whole file, only the three neck values of `calibrationDelta` changed.
    pub text: String,
    /// 1-based line of the `calibrationDelta` values.
    pub line: usize,
    /// The delta's neck values before (degrees, chain order tilt, swing, pan).
    pub old_deg: [f64; 3],
    /// The delta's neck values after, as written: `old_deg + correction_deg` (degrees, chain
    /// order).
    pub new_deg: [f64; 3],
    /// What was added (degrees, quantised to 0.001).
    pub correction_deg: [f64; 3],
    /// The neck's tokens as written before.
    pub old_tokens: [String; 3],
    /// The neck's tokens as written after, in the style of the row's other values.
    pub new_tokens: [String; 3],
    /// What a person should read before using the file.
    pub warnings: Vec<CalibWarning>,
}

impl CalibPatch {
    /// A unified diff from `original` (the text given to the patcher) to the patched file.
    pub fn diff(&self, original: &str, label: &str) -> String {
        unified_diff(original, &self.text, label, &format!("{label} (headcal)"))
    }
}

/// The change of `calibrationDelta` (degrees, chain order) that makes the robot read true
/// angles, from start-up offsets `theta0` (radians): `-sign * theta0`, quantised to 0.001
/// degrees so that the opposite change restores the file's numbers exactly.
pub fn delta_correction(offsets: Joints, signs: [f64; 3]) -> [f64; 3] {
    let o = offsets.to_degrees().to_array();
    std::array::from_fn(|i| quantise(-signs[i] * o[i]))
}

/// The correction for a report: refused unless the calibration converged with finite offsets.
/// A joint the data cannot determine ([`CalibrationReport::undetermined`]) gets no
/// correction (its delta is kept); every joint undetermined is refused.
pub fn report_correction(
    report: &CalibrationReport,
    signs: [f64; 3],
) -> Result<[f64; 3], IcubCalibError> {
    report_correction_over(report, Joints::ZERO, signs)
}

/// [`report_correction`] for a run measured from a zero the bridge had applied (protocol
/// encoders = raw + `zero`): the correction is for `zero` plus the applicable offsets, so a
/// joint the data cannot determine keeps `zero`'s part.
pub fn report_correction_over(
    report: &CalibrationReport,
    zero: Joints,
    signs: [f64; 3],
) -> Result<[f64; 3], IcubCalibError> {
    if !report.verdict.is_success() {
        return Err(IcubCalibError::NotConverged {
            reason: report.verdict.reason().to_string(),
        });
    }
    match report.offsets {
        Some(o) if o.is_finite() => report
            .applicable_offsets()
            .map(|a| delta_correction(zero + a, signs))
            .ok_or_else(|| IcubCalibError::Undetermined {
                reason: report.undetermined_words().unwrap_or_default(),
            }),
        _ => Err(IcubCalibError::NoOffsets),
    }
}

/// Patches `text` with a converged report's offsets (see [`patch_calibration_delta`]).
pub fn patch_from_report(
    text: &str,
    report: &CalibrationReport,
    neck: &NeckJoints,
) -> Result<CalibPatch, IcubCalibError> {
    patch_from_report_over(text, report, Joints::ZERO, neck)
}

/// [`patch_from_report`] for a run measured from an applied `zero`
/// ([`report_correction_over`]).
pub fn patch_from_report_over(
    text: &str,
    report: &CalibrationReport,
    zero: Joints,
    neck: &NeckJoints,
) -> Result<CalibPatch, IcubCalibError> {
    check_mapping(neck)?;
    let correction = report_correction_over(report, zero, neck.signs)?;
    let mut patch = patch_calibration_delta(text, correction, neck)?;
    for u in &report.undetermined {
        patch.warnings.insert(
            0,
            CalibWarning::Undetermined {
                joint: neck.indices[u.joint.index()],
                reason: u.to_string(),
            },
        );
    }
    Ok(patch)
}

fn check_mapping(neck: &NeckJoints) -> Result<(), IcubCalibError> {
    if let Some(s) = neck.signs.iter().find(|s| **s != 1.0 && **s != -1.0) {
        return Err(IcubCalibError::BadMapping(format!(
            "joint signs are +1 or -1, not {s}"
        )));
    }
    let i = neck.indices;
    if i[0] == i[1] || i[1] == i[2] || i[0] == i[2] {
        return Err(IcubCalibError::BadMapping(format!(
            "the three neck joints need three different indices, not {i:?}"
        )));
    }
    Ok(())
}

/// Adds `correction_deg` (tilt, swing, pan) to the neck's values of `calibrationDelta`:
/// each value at `neck.indices` becomes `old + correction`, written in the old value's
/// style; every other byte of `text` is kept.
pub fn patch_calibration_delta(
    text: &str,
    correction_deg: [f64; 3],
    neck: &NeckJoints,
) -> Result<CalibPatch, IcubCalibError> {
    check_mapping(neck)?;
    if correction_deg.iter().any(|c| !c.is_finite()) {
        return Err(IcubCalibError::NoOffsets);
    }
    let found = find(text, neck.require_head)?;
    let line = line_of(
        text,
        found.delta.first().map_or(found.param_at, |t| t.start),
    );
    let needed = neck.indices.iter().max().copied().unwrap_or(0);
    if found.delta.len() <= needed {
        return Err(IcubCalibError::TooFewValues {
            line,
            found: found.delta.len(),
            needed,
        });
    }
    if let Some(joints) = found.joints
        && joints != found.delta.len()
    {
        return Err(IcubCalibError::CountMismatch {
            line,
            found: found.delta.len(),
            joints,
        });
    }
    let mut values = Vec::with_capacity(found.delta.len());
    for r in &found.delta {
        let token = &text[r.clone()];
        match token.parse::<f64>() {
            Ok(v) if v.is_finite() => values.push(v),
            _ => {
                return Err(IcubCalibError::NotANumber {
                    line: line_of(text, r.start),
                    token: token.to_string(),
                });
            }
        }
    }
    let mut warnings = Vec::new();
    for (k, &j) in neck.indices.iter().enumerate() {
        if let Some(t) = found.types.get(j)
            && !CHECKED_TYPES.contains(&t.as_str())
        {
            warnings.push(CalibWarning::UncheckedType {
                joint: j,
                calibration_type: t.clone(),
            });
        }
        if correction_deg[k].abs() > LARGE_CORRECTION_DEG {
            warnings.push(CalibWarning::LargeCorrection {
                joint: j,
                degrees: correction_deg[k],
            });
        }
    }
    let changes: Vec<(usize, f64)> = (0..3)
        .map(|k| (neck.indices[k], correction_deg[k]))
        .collect();
    let r = rewrite(text, &found.delta, &changes);
    let three = |v: &[f64]| -> [f64; 3] { std::array::from_fn(|k| v[k]) };
    let tokens = |v: &[String]| -> [String; 3] { std::array::from_fn(|k| v[k].clone()) };
    debug_assert!(values.len() == found.delta.len());
    Ok(CalibPatch {
        line,
        old_deg: three(&r.old),
        new_deg: three(&r.new),
        correction_deg,
        old_tokens: tokens(&r.old_tokens),
        new_tokens: tokens(&r.new_tokens),
        text: r.text,
        warnings,
    })
}

#[cfg(test)]
mod tests;
