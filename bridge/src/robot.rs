//! The robot configuration (`--config FILE`, TOML): what the bridge needs to know about a
//! head that the core does not: joint numbering on the robot, limits, speed limits, the IMU
//! and its rate, the encoder tick. The iCub defaults are built in, so a file only needs the
//! keys it changes.
//!
//! Units are the protocol's: radians, rad/s, seconds, Hz.

use headcal_core::presets::ImuPreset;
use headcal_core::protocol::RobotDescription;
use headcal_core::{Axis, HeadModel, ImuKind, JointLimits, Joints, NoiseModel};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Why a robot configuration was refused. All are the config file's fault.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("reading {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    /// Not valid TOML, or a key of the wrong type or unknown.
    #[error("parsing {path}: {message}")]
    Parse { path: String, message: String },
    /// Parsed, but the values cannot describe a robot.
    #[error("invalid robot configuration: {0}")]
    Invalid(String),
}

/// The neck joints as the robot numbers and orients them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JointsConfig {
    /// The robot's names of the tilt, swing and pan joints (iCub: neck pitch, roll, yaw).
    pub names: [String; 3],
    /// The robot's indices of those joints (iCub head part: 0, 1, 2). Used by real links.
    pub indices: [usize; 3],
    /// Rotation axis of each joint in chain order (iCub: Y, X, Z).
    pub axes: [Axis; 3],
}

impl Default for JointsConfig {
    fn default() -> Self {
        JointsConfig {
            names: ["neck_pitch".into(), "neck_roll".into(), "neck_yaw".into()],
            indices: [0, 1, 2],
            axes: HeadModel::icub().axes,
        }
    }
}

/// The inertial sensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImuConfig {
    /// A named IMU (`bno055`, `xsens-mtx`, `paper`; see `headcal_core::presets`): when
    /// given, it sets `kind`, `rate_hz` and `noise` (whatever the file says for them).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<ImuPreset>,
    /// `orientation` (full matrix, Xsens-like) or `accelerometer`.
    pub kind: ImuKind,
    /// Sample rate (Hz).
    pub rate_hz: f64,
    /// The noise the estimators assume (and the simulator injects).
    pub noise: NoiseModel,
}

impl Default for ImuConfig {
    fn default() -> Self {
        ImuConfig {
            preset: None,
            kind: ImuKind::Orientation,
            rate_hz: 100.0,
            noise: NoiseModel::paper(),
        }
    }
}

/// Settings that only the simulated robot reads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimSection {
    /// The true start-up offsets (default: drawn from `seed`, within ±30 degrees).
    pub offsets: Option<Joints>,
    /// The body's azimuth (default: drawn from `seed`).
    pub psi: Option<f64>,
    /// Seed of the truth (when not given) and of the IMU noise.
    pub seed: u64,
}

impl Default for SimSection {
    fn default() -> Self {
        SimSection {
            offsets: None,
            psi: None,
            seed: 1,
        }
    }
}

/// One robot, as `--config` describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// Human-readable name shown by the console.
    pub name: String,
    pub joints: JointsConfig,
    /// `3RS`, the IMU's orientation in the head frame, row-major (iCub: `ROTz(pi)`).
    pub mount: [[f64; 3]; 3],
    /// Limits on commanded encoder displacements (radians). Leave room for the unknown
    /// start-up offsets: these bound encoders, not true angles.
    pub limits: JointLimits,
    /// Largest joint speed (rad/s) per joint; every move runs at it.
    pub speed_limit: Joints,
    /// Time the head takes to come to rest after a move (seconds).
    pub settle_s: f64,
    /// Encoder tick (radians), 0 when ideal or unknown (iCub neck: about 0.087 degrees).
    pub encoder_resolution: f64,
    pub imu: ImuConfig,
    pub sim: SimSection,
    /// Settings of a real robot's link backend (e.g. YARP port names), left for that
    /// backend to read and check; the simulator ignores them.
    pub link: toml::Table,
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig::icub()
    }
}

impl RobotConfig {
    /// The iCub head of the paper.
    pub fn icub() -> Self {
        RobotConfig {
            name: "iCub head".into(),
            joints: JointsConfig::default(),
            mount: HeadModel::icub().mount,
            limits: JointLimits::paper(),
            speed_limit: Joints::splat(0.5),
            settle_s: 0.3,
            encoder_resolution: 0.087f64.to_radians(),
            imu: ImuConfig::default(),
            sim: SimSection::default(),
            link: toml::Table::new(),
        }
    }

    /// Reads and checks a TOML file; keys it does not give keep the iCub defaults.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: shown.clone(),
            source,
        })?;
        Self::parse(&text, &shown)
    }

    /// Parses and checks TOML text (`origin` names it in errors).
    pub fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let mut config: RobotConfig = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        if let Some(preset) = config.imu.preset {
            let spec = preset.spec();
            config.imu.kind = spec.kind;
            config.imu.rate_hz = spec.rate_hz;
            config.imu.noise = spec.noise;
        }
        config.validate()?;
        Ok(config)
    }

    /// The default configuration as TOML (for `headcal serve --print-config`).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    pub fn head(&self) -> HeadModel {
        HeadModel {
            axes: self.joints.axes,
            mount: self.mount,
        }
    }

    /// Refuses values no robot can have; the bridge's safety rests on these.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |m: &str| Err(ConfigError::Invalid(m.to_string()));
        if !self.head().is_valid() {
            return bad("mount must be a rotation matrix and consecutive joint axes must differ");
        }
        if !self.limits.is_valid() {
            return bad("limits must be finite with min <= max on every joint");
        }
        if !self.speed_limit.is_finite() || self.speed_limit.to_array().iter().any(|&s| s <= 0.0) {
            return bad("speed_limit must be positive and finite on every joint");
        }
        if !(self.settle_s.is_finite() && (0.0..=10.0).contains(&self.settle_s)) {
            return bad("settle_s must be within [0, 10] seconds");
        }
        if !(self.encoder_resolution.is_finite() && (0.0..0.1).contains(&self.encoder_resolution)) {
            return bad("encoder_resolution must be within [0, 0.1) radians");
        }
        if !(self.imu.rate_hz.is_finite() && self.imu.rate_hz > 0.0 && self.imu.rate_hz <= 1000.0) {
            return bad("imu.rate_hz must be within (0, 1000]");
        }
        let n = self.imu.noise;
        if ![n.orientation_variance, n.accel_std, n.gravity]
            .iter()
            .all(|v| v.is_finite() && *v >= 0.0)
            || n.gravity <= 0.0
        {
            return bad("imu.noise values must be finite and non-negative, gravity positive");
        }
        if let Some(o) = self.sim.offsets
            && !(o.is_finite() && o.max_abs() <= std::f64::consts::PI)
        {
            return bad("sim.offsets must be finite and within ±pi");
        }
        Ok(())
    }

    /// What the bridge tells clients about this robot.
    pub fn description(&self, link: &str) -> RobotDescription {
        RobotDescription {
            name: self.name.clone(),
            link: link.to_string(),
            head: self.head(),
            limits: self.limits,
            speed_limit: self.speed_limit,
            imu: self.imu.kind,
            imu_rate_hz: self.imu.rate_hz,
            encoder_resolution: self.encoder_resolution,
            noise: self.imu.noise,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_through_toml() {
        let c = RobotConfig::icub();
        let back = RobotConfig::parse(&c.to_toml(), "default").unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn partial_files_keep_defaults_and_bad_values_are_refused() {
        let c = RobotConfig::parse("name = \"x\"\n[imu]\nrate_hz = 50.0\n", "t").unwrap();
        assert_eq!(c.name, "x");
        assert_eq!(c.imu.rate_hz, 50.0);
        assert_eq!(c.speed_limit, RobotConfig::icub().speed_limit);
        assert!(
            RobotConfig::parse("[speed_limit]\ntilt = 0.0\nswing = 1.0\npan = 1.0\n", "t").is_err()
        );
        assert!(RobotConfig::parse("nonsense = 1\n", "t").is_err());
        let c = RobotConfig::parse("[link]\nremote = \"/icub/head\"\n", "t").unwrap();
        assert_eq!(c.link["remote"].as_str(), Some("/icub/head"));
        assert!(
            RobotConfig::parse("mount = [[1.0,0.0,0.0],[0.0,1.0,0.0],[0.0,0.0,2.0]]\n", "t")
                .is_err()
        );
    }

    #[test]
    fn an_imu_preset_sets_kind_rate_and_noise() {
        let c = RobotConfig::parse("[imu]\npreset = \"bno055\"\n", "t").unwrap();
        let spec = ImuPreset::Bno055.spec();
        assert_eq!(c.imu.kind, ImuKind::Accelerometer);
        assert_eq!(c.imu.noise, spec.noise);
        assert_eq!(c.imu.rate_hz, spec.rate_hz);
        assert_eq!(RobotConfig::parse(&c.to_toml(), "round trip").unwrap(), c);
        assert!(RobotConfig::parse("[imu]\npreset = \"mpu6050\"\n", "t").is_err());
    }
}
