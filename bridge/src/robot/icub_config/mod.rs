//! `--icub-config DIR` (and `icub_config` in robot.toml): what an iCub already declares in
//! its robots-configuration folder, each fact with the file and line it came from.
//!
//! Read, relative to the robot's folder (the layouts of robotology/robots-configuration:
//! iCubGenova11, ergoCubSN001, iCubErzelli02, iCubGenova06):
//! - the main file (`yarprobotinterface.ini`'s `config`, else `icub_all.xml`): `<robot
//!   name portprefix>`;
//! - `iKinGazeCtrl.ini`: `head_version`, the head's generation (picks the URDF when the
//!   icub-models package has no folder of the robot's name);
//! - `hardware/inertials/head-inertial.xml`: the head's IMU device (`embObjIMU` with its
//!   `SENSORS` `sensorName` and `SETTINGS` `acquisitionRate` in ms, `imuBosch_BNO055`,
//!   `xsensmtx`) -> headcal's IMU preset and rate;
//! - `wrappers/inertials/head-inertials_wrapper.xml`: the `multipleanalogsensorsserver`'s
//!   `name` (`/icub/head/inertials`; the stream is that plus `/measures:o`);
//! - `wrappers/motorControl/head-mc_wrapper.xml` and `head-mc_remapper.xml`, and the boards'
//!   files: [`motor`];
//! - `calibrators/head-calib.xml` (or `head_calib.xml`): [`calib`].

pub mod calib;
mod error;
pub mod eyes;
pub mod models;
pub mod motor;
mod print;
pub mod xml;

pub use error::IcubConfigError;
pub use xml::Origin;

use headcal_core::presets::ImuPreset;
use std::path::{Path, PathBuf};
use xml::Reader;

/// A value and where the robot's files say it.
#[derive(Clone, Debug, PartialEq)]
pub struct Fact<T> {
    /// The value.
    pub value: T,
    /// Where it is written.
    pub at: Origin,
}

/// How the head's boards are driven, from their motor-control device type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MotorKind {
    /// `embObjMotionControl`: the zero is the calibrator's `calibrationDelta`.
    Eth,
    /// `canmotioncontrol` (icub-main's `CanBusMotionControl`): the zero is the board's
    /// `Zeros` (docs/icub-calibration.md).
    Can,
}

/// The head's IMU.
#[derive(Clone, Debug, PartialEq)]
pub struct ImuFacts {
    /// The device type.
    pub device: Fact<String>,
    /// `embObjIMU`: the sensor's name in its `SENSORS` group (`head_imu_0`).
    pub sensor: Option<Fact<String>>,
    /// `embObjIMU`: `acquisitionRate` (ms).
    pub period_ms: Option<Fact<f64>>,
    /// The preset it maps to.
    pub preset: ImuPreset,
    /// The IMU wrapper's port (`/icub/head/inertials`).
    pub port: Fact<String>,
}

/// What a robot's robots-configuration folder declares about its head.
#[derive(Clone, Debug, PartialEq)]
pub struct IcubFacts {
    /// The robot's folder.
    pub root: PathBuf,
    /// The main file read (relative to `root`).
    pub main: PathBuf,
    /// The robot's name (`<robot name>`).
    pub robot: Fact<String>,
    /// `<robot portprefix>`, where given.
    pub portprefix: Option<Fact<String>>,
    /// `head_version` of `iKinGazeCtrl.ini`, where given.
    pub head_version: Option<(String, Origin)>,
    /// The head's IMU.
    pub imu: ImuFacts,
    /// The head's motor control.
    pub motor: motor::MotorFacts,
    /// The head's calibrator.
    pub calibrator: calib::CalibFacts,
}

impl IcubFacts {
    /// Reads the robot's folder (or the folder of the main file given).
    pub fn read(path: &Path) -> Result<IcubFacts, IcubConfigError> {
        let path = xml::normalise(&std::path::absolute(path).unwrap_or(path.to_path_buf()));
        let (root, main) = if path.is_dir() {
            (path.clone(), main_file(&path)?)
        } else if path.is_file() {
            let root = path.parent().unwrap_or(Path::new(".")).to_path_buf();
            let main = path.strip_prefix(&root).unwrap_or(&path).to_path_buf();
            (root, main)
        } else {
            return Err(IcubConfigError::NotAFolder { path });
        };
        let r = Reader { root: root.clone() };
        let robot_file = r.robot(&root.join(&main))?;
        let (name, at) = robot_file
            .name
            .clone()
            .ok_or_else(|| IcubConfigError::NoValue {
                file: main.clone(),
                line: 0,
                what: "<robot> has no name attribute".into(),
            })?;
        let motor = motor::read(&r, &robot_file.includes)?;
        let imu = imu(&r)?;
        let calibrator = calib::read(&r, &robot_file.includes, &motor)?;
        let portprefix = robot_file.portprefix.map(|(value, at)| Fact { value, at });
        let facts = IcubFacts {
            head_version: models::head_version(&root),
            root,
            main,
            robot: Fact { value: name, at },
            portprefix,
            imu,
            motor,
            calibrator,
        };
        facts.check_prefix()?;
        Ok(facts)
    }

    /// The YARP robot prefix: the head's port without its `/head` (`/icub/head` -> `/icub`).
    pub fn yarp_robot(&self) -> String {
        let p = self.motor.port.value.trim_end_matches('/');
        p.strip_suffix("/head").unwrap_or(p).to_string()
    }

    /// The IMU's stream port: the wrapper's name and `/measures:o`
    /// (`multipleanalogsensorsserver`'s output).
    pub fn imu_stream(&self) -> String {
        format!("{}/measures:o", self.imu.port.value.trim_end_matches('/'))
    }

    /// The head part's indices of the three neck joints named `names` (chain order), from
    /// the boards' `AxisName`; `None` where the files name no joints.
    pub fn neck_indices(&self, names: &[String; 3]) -> Result<Option<[usize; 3]>, IcubConfigError> {
        let j = &self.motor.joints;
        if j.iter().all(|p| p.name.is_none()) {
            return Ok(None);
        }
        let mut out = [0; 3];
        for (k, n) in names.iter().enumerate() {
            let normal = |s: &str| s.replace('-', "_").to_ascii_lowercase();
            out[k] = j
                .iter()
                .position(|p| p.name.as_deref().map(normal) == Some(normal(n)))
                .ok_or_else(|| IcubConfigError::NoValue {
                    file: j[0].at.file.clone(),
                    line: j[0].at.line,
                    what: format!(
                        "no head joint is named {n} (AxisName: {})",
                        j.iter()
                            .map(|p| p.name.clone().unwrap_or("?".into()))
                            .collect::<Vec<_>>()
                            .join(" ")
                    ),
                })?;
        }
        Ok(Some(out))
    }

    /// Checks the ports against `<robot portprefix>`.
    fn check_prefix(&self) -> Result<(), IcubConfigError> {
        let Some(p) = &self.portprefix else {
            return Ok(());
        };
        for port in [&self.motor.port, &self.imu.port] {
            if !port.value.starts_with(&format!("{}/", p.value)) {
                return Err(IcubConfigError::Contradiction {
                    file: port.at.file.clone(),
                    line: port.at.line,
                    other: p.at.file.clone(),
                    other_line: p.at.line,
                    what: format!(
                        "port {} does not start with the robot's portprefix {}",
                        port.value, p.value
                    ),
                });
            }
        }
        Ok(())
    }

    /// The facts as lines for a person, each with its source (`headcal model`).
    pub fn describe(&self, names: &[String; 3]) -> Vec<String> {
        print::lines(self, names)
    }
}

/// `yarprobotinterface.ini`'s `config`, else `icub_all.xml`.
fn main_file(root: &Path) -> Result<PathBuf, IcubConfigError> {
    if let Ok(text) = std::fs::read_to_string(root.join("yarprobotinterface.ini")) {
        for l in text.lines() {
            let mut it = l.split_whitespace();
            if it.next() == Some("config")
                && let Some(f) = it.next()
            {
                // `config /icub_all.xml` (as some robots write it) means the robot's own.
                let rel = xml::normalise(Path::new(f.trim_start_matches('/')));
                if root.join(&rel).is_file() {
                    return Ok(rel);
                }
            }
        }
    }
    if root.join("icub_all.xml").is_file() {
        return Ok(PathBuf::from("icub_all.xml"));
    }
    Err(IcubConfigError::Missing {
        file: PathBuf::from("icub_all.xml"),
        what: "the robot's main file (its <robot name portprefix>)",
        reason: "neither yarprobotinterface.ini's `config` nor icub_all.xml is there; give the \
                 main file itself"
            .into(),
    })
}

fn imu(r: &Reader) -> Result<ImuFacts, IcubConfigError> {
    let path = r.root.join("hardware/inertials/head-inertial.xml");
    let dev = r.device(&path, "the head's IMU")?;
    let device = Fact {
        value: dev.kind.clone(),
        at: dev.at.clone(),
    };
    let (preset, sensor, period_ms) = match dev.kind.as_str() {
        "embObjIMU" => {
            // Older files list no sensorName: the board's IMU is then the stream's only one.
            let sensor = match dev.param("SERVICE/PROPERTIES/SENSORS", "sensorName") {
                None => None,
                Some(names) => {
                    let tokens = names.tokens();
                    let first = tokens.first().cloned().unwrap_or_default();
                    if tokens.iter().any(|t| *t != first) {
                        return Err(IcubConfigError::BadValue {
                            file: names.at.file.clone(),
                            line: names.at.line,
                            what: format!(
                                "sensorName names more than one sensor ({}): which is the head's?",
                                tokens.join(" ")
                            ),
                        });
                    }
                    Some(Fact {
                        value: first,
                        at: names.at.clone(),
                    })
                }
            };
            let rate = dev
                .param("SERVICE/SETTINGS", "acquisitionRate")
                .map(|p| -> Result<Fact<f64>, IcubConfigError> {
                    let v = p.numbers()?;
                    match v.as_slice() {
                        [ms] if *ms >= 1.0 && *ms <= 1000.0 => Ok(Fact {
                            value: *ms,
                            at: p.at.clone(),
                        }),
                        _ => Err(IcubConfigError::BadValue {
                            file: p.at.file.clone(),
                            line: p.at.line,
                            what: format!(
                                "acquisitionRate is one period in ms within [1, 1000], not {:?}",
                                p.text
                            ),
                        }),
                    }
                })
                .transpose()?;
            (ImuPreset::Bno055, sensor, rate)
        }
        "imuBosch_BNO055" => (ImuPreset::Bno055, None, None),
        "xsensmtx" => (ImuPreset::XsensMtx, None, None),
        other => {
            return Err(IcubConfigError::BadValue {
                file: dev.at.file.clone(),
                line: dev.at.line,
                what: format!(
                    "the head's IMU is a {other:?} device: headcal knows embObjIMU, \
                     imuBosch_BNO055 and xsensmtx"
                ),
            });
        }
    };
    let wpath = r.root.join("wrappers/inertials/head-inertials_wrapper.xml");
    let w = r.device(&wpath, "the head IMU's wrapper (its port)")?;
    if w.kind != "multipleanalogsensorsserver" {
        return Err(IcubConfigError::BadValue {
            file: w.at.file.clone(),
            line: w.at.line,
            what: format!(
                "the IMU's wrapper is a {:?}: headcal reads a multipleanalogsensorsserver",
                w.kind
            ),
        });
    }
    let name = w
        .param("", "name")
        .ok_or_else(|| IcubConfigError::NoValue {
            file: w.at.file.clone(),
            line: w.at.line,
            what: "the IMU's wrapper has no <param name=\"name\"> (its port)".into(),
        })?;
    if let Some((_, other, at)) = w.attached.iter().find(|(_, d, _)| *d != dev.name) {
        return Err(IcubConfigError::Contradiction {
            file: at.file.clone(),
            line: at.line,
            other: dev.at.file.clone(),
            other_line: dev.at.line,
            what: format!(
                "the IMU's wrapper attaches {other:?}, but the head's IMU device is {:?}",
                dev.name
            ),
        });
    }
    Ok(ImuFacts {
        device,
        sensor,
        period_ms,
        preset,
        port: Fact {
            value: name.text.clone(),
            at: name.at.clone(),
        },
    })
}

#[cfg(test)]
mod tests;
