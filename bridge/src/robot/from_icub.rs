//! Filling a robot configuration from the robot's own robots-configuration folder: every
//! key the TOML does not give and the robot's files declare.

use super::icub_config::{IcubConfigError, IcubFacts, models};
use super::{ConfigError, RobotConfig};
use std::path::{Path, PathBuf};

/// What the robot's files gave the configuration, for the messages.
#[derive(Clone, Debug, PartialEq)]
pub struct FromIcub {
    /// The facts read.
    pub facts: IcubFacts,
    /// Why the URDF is the one it is (`None`: `[model] urdf` gave it).
    pub urdf_why: Option<String>,
    /// The keys the facts filled (`name`, `model.urdf`, `imu`, `joints.indices`,
    /// `link.robot`, `link.imu_port`).
    pub filled: Vec<&'static str>,
}

impl RobotConfig {
    /// Reads the robot's folder (`cli`, else `icub_config` relative to `dir`) and fills
    /// what `table` (the TOML as written) leaves out.
    pub(super) fn apply_icub(
        &mut self,
        table: &toml::Table,
        dir: &Path,
        cli: Option<&Path>,
    ) -> Result<Option<Box<FromIcub>>, ConfigError> {
        let path: PathBuf = match (cli, &self.icub_config) {
            (Some(p), _) => p.to_path_buf(),
            (None, Some(rel)) => dir.join(rel),
            (None, None) => return Ok(None),
        };
        let wrap = |e: IcubConfigError| ConfigError::Icub {
            origin: path.display().to_string(),
            error: Box::new(e),
        };
        let facts = IcubFacts::read(&path).map_err(wrap)?;
        self.icub_config = Some(std::path::absolute(&path).unwrap_or(path.clone()));
        let sub = |k: &str, key: &str| {
            table
                .get(k)
                .and_then(|t| t.as_table())
                .is_some_and(|t| t.contains_key(key))
        };
        let mut filled = Vec::new();
        if !table.contains_key("name") {
            self.name = format!("{} head", facts.robot.value);
            filled.push("name");
        }
        let mut urdf_why = None;
        if self.model.urdf.is_none() {
            let found = models::find(
                &facts.robot.value,
                facts.head_version.as_ref(),
                &models::search_dirs(),
            )
            .map_err(wrap)?;
            self.model.urdf = Some(found.path);
            urdf_why = Some(found.why);
            filled.push("model.urdf");
        }
        if !table.contains_key("imu") {
            let spec = facts.imu.preset.spec();
            self.imu.preset = Some(facts.imu.preset);
            self.imu.kind = spec.kind;
            self.imu.noise = spec.noise;
            self.imu.rate_hz = facts
                .imu
                .period_ms
                .as_ref()
                .map_or(spec.rate_hz, |p| 1000.0 / p.value);
            filled.push("imu");
        }
        if !sub("joints", "indices")
            && let Some(ix) = facts.neck_indices(&self.model.joints).map_err(wrap)?
        {
            self.joints.indices = ix;
            filled.push("joints.indices");
        }
        for (key, value) in [
            ("robot", facts.yarp_robot()),
            ("imu_port", facts.imu_stream()),
        ] {
            if !self.link.contains_key(key) {
                self.link.insert(key.into(), toml::Value::String(value));
                filled.push(if key == "robot" {
                    "link.robot"
                } else {
                    "link.imu_port"
                });
            }
        }
        Ok(Some(Box::new(FromIcub {
            facts,
            urdf_why,
            filled,
        })))
    }

    /// Keeps the limits inside the boards' own (`jntPosMin`, `jntPosMax` of each neck
    /// joint, shrunk by `model.limit_margin`): limits written in the configuration must lie
    /// there, the derived ones are cut to them. Both bound the robot's readings (encoders),
    /// so the start-up offset is not taken off again.
    pub(super) fn apply_board_limits(&mut self, limits_given: bool) -> Result<(), ConfigError> {
        let Some(i) = &self.resolved.icub else {
            return Ok(());
        };
        let margin = self.model.limit_margin;
        let (mut min, mut max) = (self.limits.min.to_array(), self.limits.max.to_array());
        for k in 0..3 {
            let Some(l) = i
                .facts
                .motor
                .joints
                .get(self.joints.indices[k])
                .and_then(|j| j.limits.as_ref())
            else {
                continue;
            };
            let (lo, hi) = (
                l.value[0].to_radians() + margin,
                l.value[1].to_radians() - margin,
            );
            let past = min[k] < lo - 1e-12 || max[k] > hi + 1e-12;
            if limits_given && past {
                return Err(ConfigError::Invalid(format!(
                    "limits of {} [{:.2}, {:.2}] deg go past the board's [{}, {}] deg ({}) \
                     shrunk by the margin",
                    headcal_core::Joints::NAMES[k],
                    min[k].to_degrees(),
                    max[k].to_degrees(),
                    l.value[0],
                    l.value[1],
                    l.at
                )));
            }
            min[k] = min[k].max(lo);
            max[k] = max[k].min(hi);
            if min[k] >= max[k] {
                return Err(ConfigError::Invalid(format!(
                    "{}: the board's limits [{}, {}] deg ({}) leave no room inside the model's",
                    headcal_core::Joints::NAMES[k],
                    l.value[0],
                    l.value[1],
                    l.at
                )));
            }
        }
        self.limits.min = headcal_core::Joints::from_array(min);
        self.limits.max = headcal_core::Joints::from_array(max);
        Ok(())
    }

    /// One line saying what the robot's own files gave, for `headcal serve`.
    pub fn icub_summary(&self) -> Option<String> {
        let i = self.resolved.icub.as_ref()?;
        let f = &i.facts;
        Some(format!(
            "robot {} from {} ({}): IMU {} -> {} at {:.0} Hz, ports {} and {}, {} head, \
             calibrator {}; limits within the boards' jntPosMin/jntPosMax; filled {}",
            f.robot.value,
            f.root.display(),
            f.main.display(),
            f.imu.device.value,
            f.imu.preset.name(),
            self.imu.rate_hz,
            f.motor.port.value,
            f.imu_stream(),
            match f.motor.kind {
                super::icub_config::MotorKind::Eth => "Ethernet",
                super::icub_config::MotorKind::Can => "CAN",
            },
            f.calibrator.file.display(),
            i.filled.join(", ")
        ))
    }
}
