//! The head's calibrator: `calibrators/head-calib.xml` (or `head_calib.xml` on older
//! robots): its device type (`parametricCalibratorEth` on Ethernet heads,
//! `parametricCalibrator` on CAN ones), its `GENERAL` `joints`, its `CALIBRATION`
//! `calibrationDelta` and `calibrationZero`, and what it calibrates (its startup action's
//! `target`, which must be the device the head's wrapper attaches to).

use super::Fact;
use super::error::IcubConfigError;
use super::motor::MotorFacts;
use super::xml::{Origin, Reader};
use std::path::PathBuf;

/// What the calibrator file says.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibFacts {
    /// The file (relative to the robot's folder).
    pub file: PathBuf,
    /// The device type.
    pub kind: Fact<String>,
    /// `GENERAL` `joints`.
    pub joints: Option<Fact<usize>>,
    /// `CALIBRATION` `calibrationDelta` (degrees), where given.
    pub delta: Option<Fact<Vec<f64>>>,
    /// `CALIBRATION` `calibrationZero` (degrees), where given.
    pub zero: Option<Fact<Vec<f64>>>,
    /// `CALIBRATION` `calibrationType`, per joint, where given.
    pub types: Option<Fact<Vec<f64>>>,
}

const NAMES: [&str; 2] = ["calibrators/head-calib.xml", "calibrators/head_calib.xml"];

/// Reads the calibrator and checks it against the motor control.
pub fn read(
    r: &Reader,
    included: &[(PathBuf, Origin)],
    motor: &MotorFacts,
) -> Result<CalibFacts, IcubConfigError> {
    let present: Vec<&str> = NAMES
        .iter()
        .copied()
        .filter(|n| r.root.join(n).is_file())
        .collect();
    let file = match present.as_slice() {
        [] => {
            return Err(IcubConfigError::Missing {
                file: PathBuf::from(NAMES[0]),
                what: "the head's calibrator",
                reason:
                    "neither calibrators/head-calib.xml nor calibrators/head_calib.xml is there"
                        .into(),
            });
        }
        [one] => PathBuf::from(one),
        both => {
            let inc: Vec<&&str> = both
                .iter()
                .filter(|n| included.iter().any(|(p, _)| p == &PathBuf::from(n)))
                .collect();
            match inc.as_slice() {
                [one] => PathBuf::from(**one),
                _ => {
                    return Err(IcubConfigError::Contradiction {
                        file: PathBuf::from(both[0]),
                        line: 0,
                        other: PathBuf::from(both[1]),
                        other_line: 0,
                        what: "two head calibrators, and the main file includes neither or both"
                            .into(),
                    });
                }
            }
        }
    };
    let dev = r.device(&r.root.join(&file), "the head's calibrator")?;
    let list = |name: &str| -> Result<Option<Fact<Vec<f64>>>, IcubConfigError> {
        dev.param("CALIBRATION", name)
            .map(|p| {
                Ok(Fact {
                    value: p.numbers()?,
                    at: p.at.clone(),
                })
            })
            .transpose()
    };
    let delta = list("calibrationDelta")?;
    let zero = list("calibrationZero")?;
    let types = list("calibrationType")?;
    let joints = match dev.param("GENERAL", "joints") {
        Some(p) => Some(Fact {
            value: p
                .text
                .trim()
                .parse::<usize>()
                .map_err(|_| IcubConfigError::BadValue {
                    file: p.at.file.clone(),
                    line: p.at.line,
                    what: format!("joints is a whole number, not {:?}", p.text),
                })?,
            at: p.at.clone(),
        }),
        None => None,
    };
    if let Some(j) = &joints
        && j.value != motor.joints.len()
    {
        let m = &motor.attached.at;
        return Err(IcubConfigError::Contradiction {
            file: j.at.file.clone(),
            line: j.at.line,
            other: m.file.clone(),
            other_line: m.line,
            what: format!(
                "the calibrator has {} joints, the head part {}",
                j.value,
                motor.joints.len()
            ),
        });
    }
    for row in [&delta, &zero, &types].into_iter().flatten() {
        if row.value.len() != motor.joints.len() {
            return Err(IcubConfigError::BadValue {
                file: row.at.file.clone(),
                line: row.at.line,
                what: format!(
                    "{} values for the head part's {} joints",
                    row.value.len(),
                    motor.joints.len()
                ),
            });
        }
    }
    if let Some((_, target, at)) = dev.attached.iter().find(|(k, _, _)| k == "target")
        && *target != motor.attached.value
    {
        return Err(IcubConfigError::Contradiction {
            file: at.file.clone(),
            line: at.line,
            other: motor.attached.at.file.clone(),
            other_line: motor.attached.at.line,
            what: format!(
                "the calibrator calibrates {target:?}, the head's wrapper attaches {:?}",
                motor.attached.value
            ),
        });
    }
    Ok(CalibFacts {
        file,
        kind: Fact {
            value: dev.kind.clone(),
            at: dev.at.clone(),
        },
        joints,
        delta,
        zero,
        types,
    })
}
