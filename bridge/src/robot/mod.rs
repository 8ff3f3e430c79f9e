//! The robot configuration (`--config FILE`, TOML): what the bridge needs to know about a
//! head that the core does not: its chain (from its URDF, `[model]`), joint numbering on
//! the robot, limits, speed limits, the IMU and its rate, the encoder tick. Defaults are
//! built in, so a file only needs the keys it changes; the built-in limits and speed are a
//! real iCub's (its neck range shrunk by a margin and the largest start-up offset, 10 deg/s),
//! the built-in chain is the paper's, which no real iCub has: a real robot needs its URDF
//! (or its chain written out) and limits ([`RobotConfig::check_for_real_robot`]).
//!
//! Units are the protocol's: radians, rad/s, seconds, Hz.

mod from_icub;
pub mod icub_config;
mod model;

pub use from_icub::FromIcub;
pub use model::{ICUB_SPEED_DEG_S, ModelError, ModelSection, Resolved, Source, read_urdf};

use headcal_core::extended::{ChestTilt, ErrorSources};
use headcal_core::presets::ImuPreset;
use headcal_core::protocol::RobotDescription;
use headcal_core::{HeadModel, ImuKind, JointAxis, JointLimits, Joints, NoiseModel};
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
    /// `[model]` could not be resolved (the URDF, its chain or its limits).
    #[error("{origin}: {error}")]
    Model {
        origin: String,
        error: Box<ModelError>,
    },
    /// A real robot's link was asked for with what only suits a simulation.
    #[error("{0}")]
    NotForARealRobot(String),
    /// The robot's robots-configuration folder (`icub_config`, `--icub-config`) could not
    /// be read; the error names the file.
    #[error("the robot's configuration {origin}: {error}")]
    Icub {
        /// The folder (or main file) given.
        origin: String,
        /// What is wrong, naming the file.
        error: Box<icub_config::IcubConfigError>,
    },
}

/// The neck joints as the robot numbers and orients them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JointsConfig {
    /// The robot's names of the tilt, swing and pan joints (iCub: neck pitch, roll, yaw).
    pub names: [String; 3],
    /// The robot's indices of those joints (iCub head part: 0, 1, 2). Used by real links.
    pub indices: [usize; 3],
    /// Rotation axis of each joint in chain order: `"x"`, `"-y"`… or a vector `[x, y, z]`
    /// (the paper's iCub: y, x, z).
    pub axes: [JointAxis; 3],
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
    /// The true start-up offsets (default: drawn from `seed`, within ±`model.max_offset`).
    pub offsets: Option<Joints>,
    /// The body's azimuth (default: drawn from `seed`).
    pub psi: Option<f64>,
    /// Seed of the truth (when not given) and of the IMU noise.
    pub seed: u64,
    /// The simulated head's own URDF (relative to the configuration file), read with
    /// `[model]`'s base link, joints and IMU link: the truth the simulator moves, which may
    /// differ from the chain headcal is told (`[model]`), to see the chain check catch it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub urdf: Option<std::path::PathBuf>,
    /// With `[imu] preset`: draw the IMU's error sources from `seed` within the preset's
    /// spreads (default true). Ignored when `sources` is given.
    pub draw_sources: bool,
    /// The IMU's error sources, as written (`mount` radians about x, y, z; `bias` m/s² and
    /// `scale` ratios per sensor axis); default: drawn with a preset, else none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sources: Option<ErrorSources>,
    /// The chest's tilt from level (`pitch`, `roll`, radians); default level.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chest: Option<ChestTilt>,
}

impl Default for SimSection {
    fn default() -> Self {
        SimSection {
            offsets: None,
            psi: None,
            seed: 1,
            urdf: None,
            draw_sources: true,
            sources: None,
            chest: None,
        }
    }
}

/// One robot, as `--config` describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// Human-readable name shown by the console.
    pub name: String,
    /// The robot's folder of robots-configuration (relative to this file), read for what
    /// the keys here do not give: the name, the URDF (icub-models), the IMU, the neck's
    /// indices and the YARP ports (docs/icub-calibration.md, "The robot's own files").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub icub_config: Option<std::path::PathBuf>,
    /// The chain from the robot's URDF; without `urdf`, `joints.axes` and `mount` give it.
    pub model: ModelSection,
    pub joints: JointsConfig,
    /// `3RS`, the IMU's orientation in the head frame, row-major (the paper's iCub:
    /// `ROTz(pi)`); not with `[model] urdf`, which gives it.
    pub mount: [[f64; 3]; 3],
    /// Limits on commanded encoder displacements (radians). Leave room for the unknown
    /// start-up offsets: these bound encoders, not true angles. Default: from the URDF's
    /// joint limits, else the iCub's neck range, shrunk by `model.limit_margin` and
    /// `model.max_offset` on each side.
    pub limits: JointLimits,
    /// Largest joint speed (rad/s) per joint; every move runs at it. Default: 10 deg/s,
    /// the iCub calibrators' (or the URDF's velocity limit where lower).
    pub speed_limit: Joints,
    /// Time the head takes to come to rest after a move (seconds).
    pub settle_s: f64,
    /// Encoder tick (radians), 0 when ideal or unknown (iCub neck: about 0.087 degrees).
    pub encoder_resolution: f64,
    /// The 1-sigma wanted on each offset (degrees): the default run's time-optimal design
    /// stops there. Absent: a third of the encoder tick (0.03° on the iCub).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_sigma_deg: Option<f64>,
    pub imu: ImuConfig,
    pub sim: SimSection,
    /// Settings of a real robot's link backend (e.g. YARP port names), left for that
    /// backend to read and check; the simulator ignores them.
    pub link: toml::Table,
    /// What `[model]` resolved to and where the chain, limits and speed came from.
    #[serde(skip)]
    pub resolved: Resolved,
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig::icub()
    }
}

impl RobotConfig {
    /// The built-in head: the paper's chain with a real iCub's limits (its neck range in the
    /// official models, shrunk by 2 degrees of margin and 5 of start-up offset) and speed
    /// (10 deg/s).
    pub fn icub() -> Self {
        let model = ModelSection::default();
        RobotConfig {
            name: "iCub head".into(),
            icub_config: None,
            limits: model.icub_limits(),
            model,
            joints: JointsConfig::default(),
            mount: HeadModel::icub().mount,
            speed_limit: Joints::splat(ICUB_SPEED_DEG_S.to_radians()),
            settle_s: 0.3,
            encoder_resolution: 0.087f64.to_radians(),
            target_sigma_deg: None,
            imu: ImuConfig::default(),
            sim: SimSection::default(),
            link: toml::Table::new(),
            resolved: Resolved::default(),
        }
    }

    /// The simulated head of the paper, what `headcal serve --robot sim` runs without
    /// `--config`: the paper's chain, its ±1 rad of displacement at 0.5 rad/s, start-up
    /// offsets up to 30 degrees. A simulation only: [`RobotConfig::check_for_real_robot`]
    /// refuses it.
    pub fn paper_sim() -> Self {
        let mut c = RobotConfig::icub();
        c.limits = JointLimits::paper();
        c.speed_limit = Joints::splat(0.5);
        c.model.max_offset = 30f64.to_radians();
        c
    }

    /// Reads and checks a TOML file; keys it does not give keep the defaults. A URDF it
    /// names is read relative to the file's folder.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: shown.clone(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::parse_in(&text, &shown, dir)
    }

    /// Parses and checks TOML text (`origin` names it in errors); a URDF it names is read
    /// relative to the current folder.
    #[cfg(test)]
    pub fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        Self::parse_in(text, origin, Path::new("."))
    }

    /// Parses and checks TOML text, reading a URDF it names relative to `dir`.
    pub fn parse_in(text: &str, origin: &str, dir: &Path) -> Result<Self, ConfigError> {
        Self::parse_with_icub(text, origin, dir, None)
    }

    /// [`RobotConfig::load`], with the robot's robots-configuration folder `icub` (relative
    /// to the current folder; over the file's `icub_config`).
    pub fn load_with_icub(path: &Path, icub: Option<&Path>) -> Result<Self, ConfigError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: shown.clone(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::parse_with_icub(&text, &shown, dir, icub)
    }

    /// A configuration from the robot's robots-configuration folder alone (built-in
    /// defaults for the rest).
    pub fn from_icub(icub: &Path) -> Result<Self, ConfigError> {
        Self::parse_with_icub("", "--icub-config", Path::new("."), Some(icub))
    }

    /// Parses and checks TOML text, with the robot's own files (`icub`, else the text's
    /// `icub_config` relative to `dir`) filling what the text does not give.
    pub fn parse_with_icub(
        text: &str,
        origin: &str,
        dir: &Path,
        icub: Option<&Path>,
    ) -> Result<Self, ConfigError> {
        let parse_error = |e: toml::de::Error| ConfigError::Parse {
            path: origin.to_string(),
            message: e.to_string(),
        };
        let mut config: RobotConfig = toml::from_str(text).map_err(parse_error)?;
        if let Some(preset) = config.imu.preset {
            let spec = preset.spec();
            config.imu.kind = spec.kind;
            config.imu.rate_hz = spec.rate_hz;
            config.imu.noise = spec.noise;
        }
        let table: toml::Table = toml::from_str(text).map_err(parse_error)?;
        let has = |k: &str| table.contains_key(k);
        let axes = table
            .get("joints")
            .and_then(|j| j.as_table())
            .is_some_and(|t| t.contains_key("axes"));
        let icub = config.apply_icub(&table, dir, icub)?;
        config
            .resolve(dir, has("mount") || axes, has("limits"), has("speed_limit"))
            .map_err(|error| ConfigError::Model {
                origin: origin.to_string(),
                error: Box::new(error),
            })?;
        config.resolved.icub = icub;
        config.apply_board_limits(has("limits"))?;
        config.validate()?;
        Ok(config)
    }

    /// Reads `[model] urdf` if given and fills the chain, limits and speed the file left
    /// to it; records where each came from.
    fn resolve(
        &mut self,
        dir: &Path,
        chain_given: bool,
        limits_given: bool,
        speed_given: bool,
    ) -> Result<(), ModelError> {
        let m = &self.model;
        if !(m.limit_margin.is_finite()
            && m.max_offset.is_finite()
            && (0.0..=1.0).contains(&m.limit_margin)
            && (0.0..=1.0).contains(&m.max_offset))
        {
            return Err(ModelError::BadShrink);
        }
        let given = |g: bool| if g { Source::Config } else { Source::Builtin };
        self.resolved = Resolved {
            urdf: None,
            sim_head: None,
            head: given(chain_given),
            limits: given(limits_given),
            speed: given(speed_given),
            icub: None,
        };
        if !limits_given {
            self.limits = self.model.icub_limits();
        }
        if let Some(rel) = &self.sim.urdf {
            let head = model::read_urdf(&dir.join(rel), &self.model)?;
            self.resolved.sim_head = Some(head.model);
        }
        let Some(rel) = self.model.urdf.clone() else {
            return Ok(());
        };
        if chain_given {
            return Err(ModelError::Conflict);
        }
        let path = dir.join(rel);
        let head = model::read_urdf(&path, &self.model)?;
        let explicit = limits_given.then_some(&self.limits);
        if let Some(l) = model::urdf_limits(&head, &path, &self.model, explicit)? {
            self.limits = l;
            self.resolved.limits = Source::Urdf;
        }
        if !speed_given {
            self.speed_limit = head.speed_limit(ICUB_SPEED_DEG_S.to_radians());
            self.resolved.speed = Source::Urdf;
        }
        self.joints.axes = head.model.axes;
        self.mount = head.model.mount;
        self.resolved.head = Source::Urdf;
        self.resolved.urdf = Some((path, head));
        Ok(())
    }

    /// Refuses a configuration that would move a real head on built-in guesses: the chain
    /// and the limits must come from the robot (its URDF) or be written in the file.
    pub fn check_for_real_robot(&self) -> Result<(), ConfigError> {
        let mut missing = Vec::new();
        if self.resolved.head == Source::Builtin {
            missing.push(
                "the head's chain: `[model] urdf = \"…/model.urdf\"` (an iCub's is \
                 share/iCub/robots/<robot>/model.urdf in the icub-models package, see \
                 docs/robot-model.md), or `mount` and `[joints] axes`",
            );
        }
        if self.resolved.limits == Source::Builtin {
            missing.push(
                "the joint limits: a URDF with <limit> on the neck joints, or `[limits.min]` \
                 and `[limits.max]` (radians of encoder displacement)",
            );
        }
        if missing.is_empty() {
            return Ok(());
        }
        Err(ConfigError::NotForARealRobot(format!(
            "headcal does not move a real head it has no model of; give, in --config: {}",
            missing.join("; and ")
        )))
    }

    /// One line saying where the chain, the limits and the speed came from.
    pub fn provenance(&self) -> String {
        let r = &self.resolved;
        let chain = match &r.urdf {
            Some((path, head)) => {
                let torso: Vec<String> = head
                    .base_joints
                    .iter()
                    .map(|(n, a)| format!("{n} {:.1}°", a.to_degrees()))
                    .collect();
                let configured = if self.model.base_angles.is_empty() {
                    "at zero"
                } else {
                    "as configured"
                };
                format!(
                    "chain from {} ({} -> {} -> {}; up: {} +z through {} {configured})",
                    path.display(),
                    head.base_link,
                    head.joints.each_ref().map(|j| j.name.as_str()).join(", "),
                    head.imu_link,
                    head.root_link,
                    if torso.is_empty() {
                        "no joints".to_string()
                    } else {
                        torso.join(", ")
                    }
                )
            }
            None if r.head == Source::Config => {
                "chain: joints.axes and mount from the configuration".into()
            }
            None => "chain: the paper's (built-in; no real iCub has it)".into(),
        };
        let source = |s: Source| match s {
            Source::Builtin => "built-in",
            Source::Config => "configuration",
            Source::Urdf => "URDF",
        };
        let deg = |j: Joints| {
            j.to_degrees()
                .to_array()
                .map(|v| format!("{v:.1}"))
                .join(", ")
        };
        format!(
            "{chain}; limits ({}): min [{}] max [{}] deg; speed ({}): [{}] deg/s",
            source(r.limits),
            deg(self.limits.min),
            deg(self.limits.max),
            source(r.speed),
            deg(self.speed_limit)
        )
    }

    /// The configuration as TOML (for `headcal serve --print-config`); with a URDF, without
    /// the chain it gives (`mount`, `joints.axes`), so that the text reads back.
    pub fn to_toml(&self) -> String {
        let mut table = match toml::Table::try_from(self) {
            Ok(t) => t,
            Err(e) => return format!("# cannot serialise: {e}\n"),
        };
        if self.resolved.urdf.is_some() {
            table.remove("mount");
            if let Some(j) = table.get_mut("joints").and_then(|j| j.as_table_mut()) {
                j.remove("axes");
            }
        }
        toml::to_string(&table).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    pub fn head(&self) -> HeadModel {
        match &self.resolved.urdf {
            Some((_, head)) => head.model,
            None => HeadModel {
                axes: self.joints.axes,
                mount: self.mount,
                ..HeadModel::icub()
            },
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
        if let Some(t) = self.target_sigma_deg
            && !(t.is_finite() && t > 0.0 && t <= 5.0)
        {
            return bad("target_sigma_deg must be within (0, 5] degrees");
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
        if let Some(s) = &self.sim.sources {
            let within = |v: &[f64; 3], max: f64| v.iter().all(|x| x.is_finite() && x.abs() <= max);
            if !(within(&s.mount, 0.2) && within(&s.bias, 1.0) && within(&s.scale, 0.2)) {
                return bad(
                    "sim.sources: mount within ±0.2 rad, bias within ±1 m/s², scale within ±0.2",
                );
            }
        }
        if let Some(c) = self.sim.chest
            && !(c.pitch.is_finite()
                && c.roll.is_finite()
                && c.pitch.abs() < 0.5
                && c.roll.abs() < 0.5)
        {
            return bad("sim.chest: pitch and roll finite and within ±0.5 rad");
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
            joint_names: self.joint_names(),
            max_offset: self.model.max_offset,
            target_sigma: self.target_sigma_deg.map(f64::to_radians),
        }
    }

    /// The chain the simulator moves: `[sim] urdf`'s if given, else the one headcal is told.
    pub fn sim_head(&self) -> HeadModel {
        self.resolved.sim_head.unwrap_or_else(|| self.head())
    }

    /// The joints' names for messages: the URDF's when the chain comes from one, else
    /// `joints.names`.
    pub fn joint_names(&self) -> [String; 3] {
        match &self.resolved.urdf {
            Some((_, head)) => head.joints.each_ref().map(|j| j.name.clone()),
            None => self.joints.names.clone(),
        }
    }
}

#[cfg(test)]
mod tests;
