//! The eyes as the robot declares them (issue 21): which head joints are eyes tilt,
//! version and vergence (the boards' `AxisName`, else the iCub's 3, 4, 5), how the
//! calibrator calibrates each (`calibrationType`), and the eye motors' coupling (the
//! board's `matrixM2J`), for [`headcal_core::export::eye_deltas`].

use super::IcubFacts;
use super::error::IcubConfigError;
use headcal_core::export::eye_deltas::{EyeCalibration, MOTOR_LEVEL_TYPES};
use std::path::PathBuf;

/// The eyes' joints in the head part, with how they are calibrated.
#[derive(Clone, Debug, PartialEq)]
pub struct EyeFacts {
    /// Head part indices of eyes tilt, version, vergence.
    pub indices: [usize; 3],
    /// What the export needs.
    pub calibration: EyeCalibration,
    /// Where the coupling is written, where the eye motors are coupled.
    pub coupling_at: Option<String>,
}

const NAMES: [&str; 3] = ["eyes_tilt", "eyes_version", "eyes_vergence"];

impl IcubFacts {
    /// The eyes' joints, calibration types and coupling; an error naming the file where
    /// something the export needs is missing or contradicts.
    pub fn eyes(&self) -> Result<EyeFacts, IcubConfigError> {
        let joints = &self.motor.joints;
        let calib = &self.calibrator;
        let first = joints.first().map(|j| &j.at);
        let no_value = |file: PathBuf, line: usize, what: String| IcubConfigError::NoValue {
            file,
            line,
            what,
        };
        let mut indices = [3, 4, 5];
        if joints.iter().any(|j| j.name.is_some()) {
            for (k, n) in NAMES.iter().enumerate() {
                indices[k] = joints
                    .iter()
                    .position(|j| j.name.as_deref() == Some(n))
                    .ok_or_else(|| {
                        let at = first.expect("named joints exist");
                        no_value(
                            at.file.clone(),
                            at.line,
                            format!(
                                "no head joint is named {n}: the head has no eyes headcal knows"
                            ),
                        )
                    })?;
            }
        } else if joints.len() < 6 {
            return Err(no_value(
                calib.file.clone(),
                0,
                format!(
                    "the head part has {} joints, not the iCub's 6 with eyes",
                    joints.len()
                ),
            ));
        }
        let types = calib.types.as_ref().ok_or_else(|| {
            no_value(
                calib.file.clone(),
                calib.kind.at.line,
                "the calibrator has no calibrationType: how the eyes are calibrated is unknown"
                    .into(),
            )
        })?;
        let kind = |i: usize| -> Result<u8, IcubConfigError> {
            let v = types.value[i];
            if v.fract() != 0.0 || !(0.0..=255.0).contains(&v) {
                return Err(IcubConfigError::BadValue {
                    file: types.at.file.clone(),
                    line: types.at.line,
                    what: format!("calibrationType {v} of head joint {i} is not a type number"),
                });
            }
            Ok(v as u8)
        };
        let kinds = [kind(indices[0])?, kind(indices[1])?, kind(indices[2])?];
        let motor_level =
            MOTOR_LEVEL_TYPES.contains(&kinds[1]) || MOTOR_LEVEL_TYPES.contains(&kinds[2]);
        let (v, g) = (&joints[indices[1]], &joints[indices[2]]);
        let coupling = self.motor.couplings.iter().find(|c| c.device == v.device);
        let (m2j, coupling_at) = match coupling {
            Some(c) => {
                if g.device != v.device {
                    return Err(IcubConfigError::Contradiction {
                        file: v.at.file.clone(),
                        line: v.at.line,
                        other: g.at.file.clone(),
                        other_line: g.at.line,
                        what: "eyes version and vergence are on different boards, whose \
                               motors no one matrixM2J couples"
                            .into(),
                    });
                }
                let (a, b) = (v.local, g.local);
                let n = c.m2j.len();
                // Version and vergence must come from their own two motors alone.
                let leaks = [a, b]
                    .iter()
                    .any(|&r| (0..n).any(|col| col != a && col != b && c.m2j[r][col] != 0.0));
                if a >= n || b >= n || leaks {
                    return Err(IcubConfigError::BadValue {
                        file: c.at.file.clone(),
                        line: c.at.line,
                        what: format!(
                            "matrixM2J forms eyes version and vergence (board joints {a}, {b}) \
                             from other motors too: headcal splits offsets between two eye \
                             motors only"
                        ),
                    });
                }
                (
                    [[c.m2j[a][a], c.m2j[a][b]], [c.m2j[b][a], c.m2j[b][b]]],
                    Some(c.at.to_string()),
                )
            }
            None if motor_level => {
                return Err(no_value(
                    v.at.file.clone(),
                    v.at.line,
                    format!(
                        "the eye motors are calibrated one by one (calibrationType {} {}), but \
                         board {}'s files give no COUPLINGS matrixM2J to say how version and \
                         vergence are formed from them",
                        kinds[1], kinds[2], v.device
                    ),
                ));
            }
            None => ([[1.0, 0.0], [0.0, 1.0]], None),
        };
        Ok(EyeFacts {
            indices,
            calibration: EyeCalibration { types: kinds, m2j },
            coupling_at,
        })
    }
}
