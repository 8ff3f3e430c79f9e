//! The calibration methods, each a [`Planner`]: given every pose measured so far, it says
//! where to move next (or to finish) and what it now believes the offsets are. The
//! [`Calibration`](crate::Calibration) state machine runs any of them.

mod broyden;
mod broyden_safe;
mod designed;
mod extended;
mod final_check;
mod honest;
mod model_based;
mod refuse;
mod systematic;

pub use broyden::PaperBroyden;
pub use broyden_safe::SafeBroyden;
pub use designed::Designed;
pub use extended::ExtendedError;
pub use final_check::{FinalCheck, final_check};
pub(crate) use final_check::{verify_estimate, verify_verdict};
pub use honest::misfit_threshold;
pub use refuse::Refuse;
pub use systematic::{MIN_PROBE_POSES, Systematic, default_probe_poses, probe_ring_within};

use crate::estimate::{LmOptions, MeasurementModel, PoseData, estimate_offsets};
use crate::extended::{ErrorModel, ExtendedEstimate};
use crate::procedure::{ChainCheckConfig, StillnessConfig, UndeterminedJoint};
use crate::protocol::RobotDescription;
use crate::timing::MotionTiming;
use crate::{
    Estimate, EstimateError, HeadModel, ImuKind, JointLimits, Joints, NoiseModel, PoseMeasurement,
    Validation, Verdict,
};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The four methods.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The paper's systematic approach (III-A): probe poses, a 12-coefficient fit, Newton.
    Systematic,
    /// The paper's Broyden method (III-B, Algorithm 1), faithfully.
    Broyden,
    /// Broyden made safe and convergent under noise, with the model-based estimate (ours).
    BroydenSafe,
    /// Probe poses designed to minimise the bound, model-based estimate (ours).
    Designed,
}

impl Method {
    /// The four, in the order menus and the experiment list them.
    pub const ALL: [Method; 4] = [
        Method::Systematic,
        Method::Broyden,
        Method::BroydenSafe,
        Method::Designed,
    ];

    /// The name on the command line and in the protocol (`"broyden-safe"`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Systematic => "systematic",
            Method::Broyden => "broyden",
            Method::BroydenSafe => "broyden-safe",
            Method::Designed => "designed",
        }
    }

    /// A one-line description for menus and help.
    pub fn description(self) -> &'static str {
        match self {
            Method::Systematic => "paper III-A: probe poses, 12-coefficient fit, Newton",
            Method::Broyden => "paper III-B: Broyden's method, 10 iterations, as published",
            Method::BroydenSafe => {
                "Broyden with trust radius, limits, step rejection, Jacobian rebuild, model-based estimate"
            }
            Method::Designed => {
                "probe poses that minimise the Cramér-Rao bound, model-based estimate"
            }
        }
    }

    /// The planner that implements this method. A configuration the method cannot run (an
    /// error model it does not fit, or one the IMU cannot give) gets a planner that refuses
    /// with the reason at the first pose.
    pub fn planner(self, config: &MethodConfig) -> Box<dyn Planner + Send> {
        if let Err(e) = config.model.check(config.imu) {
            return Box::new(Refuse::new(self, e.to_string()));
        }
        if !config.model.is_paper() && !matches!(self, Method::Designed | Method::BroydenSafe) {
            return Box::new(Refuse::new(
                self,
                format!(
                    "{self} fits the paper's three offsets only; the model {} (chest {:?}) needs the designed or the broyden-safe method",
                    config.model.set, config.model.chest
                ),
            ));
        }
        match self {
            Method::Systematic => Box::new(Systematic::new(config)),
            Method::Broyden => Box::new(PaperBroyden::new(config)),
            Method::BroydenSafe => Box::new(SafeBroyden::new(config)),
            Method::Designed => Box::new(Designed::new(config)),
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown method name.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("unknown method {0:?} (expected systematic, broyden, broyden-safe or designed)")]
pub struct UnknownMethod(pub String);

impl FromStr for Method {
    type Err = UnknownMethod;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownMethod(s.to_string()))
    }
}

/// Everything a method needs to know about the robot and the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MethodConfig {
    /// The chain: the joint axes, the IMU's mount `3RS` and the base `0RB`.
    pub head: HeadModel,
    /// Limits on commanded encoder displacements.
    pub limits: JointLimits,
    /// What the IMU reports.
    pub imu: ImuKind,
    /// The noise the estimators and the bound assume.
    pub noise: NoiseModel,
    /// What IMU samples are accepted.
    pub validation: Validation,
    /// IMU samples averaged per pose (the paper: 1).
    pub samples_per_pose: usize,
    /// Moves allowed (the paper's budget: 10 moves, 11 poses).
    pub max_moves: usize,
    /// The systematic method's probe poses, `(tilt, swing)` displacements from the start
    /// pose, the start itself first; at least 6 (eqs 17-18 have 6 coefficients each); empty:
    /// [`default_probe_poses`], fitted inside the limits ([`probe_ring_within`]). Given
    /// poses are used as they are: one outside the limits stops the run before it moves.
    pub probe_poses: Vec<[f64; 2]>,
    /// The systematic method's pan: weighted least squares over every probe pose (Section
    /// III-C's suggestion) instead of eqs 29-31 at the start pose (the paper's default).
    pub pan_over_all_poses: bool,
    /// Largest step of the safeguarded Broyden (radians, Euclidean norm).
    pub trust_radius: f64,
    /// A move that ends further than this from its target raises a warning (radians).
    pub motion_tolerance: f64,
    /// Samples refused before the calibration gives up.
    pub max_rejected_samples: usize,
    /// Seconds without a sample before a stall is reported.
    pub sample_timeout_s: f64,
    /// Seconds without the end of a move before a stall is reported.
    pub move_timeout_s: f64,
    /// Half-width of the box the start-up offsets are assumed to lie in (radians).
    pub prior_half_width: f64,
    /// The model-based methods stop probing once every joint's 1-sigma is below this
    /// (radians); the default, about 0.1 degrees, is the iCub's encoder tick.
    pub target_sigma: f64,
    /// The chain check before the method (off by default: the paper's protocol; on for a
    /// robot, [`MethodConfig::for_robot`]).
    pub chain_check: ChainCheckConfig,
    /// The model the model-based estimator fits: which error sources beside the offsets
    /// (default: none, the paper's model), the chest's tilt, priors.
    pub model: ErrorModel,
    /// The robot's time per pose (moves under the speed limits, settling, samples at the
    /// IMU's rate): the cost the time-optimal design minimises.
    pub timing: MotionTiming,
    /// The designed method chooses its poses *and* K per pose to bring every offset's
    /// 1-sigma to `target_sigma` in the fewest robot-seconds (instead of K =
    /// `samples_per_pose` at every pose).
    pub time_optimal: bool,
    /// Robot-seconds the time-optimal design may spend, the return to the zero included
    /// (`None`: bounded by `max_moves` only).
    pub time_budget_s: Option<f64>,
    /// The stillness gate: sample a pose only once the head is still (off by default, the
    /// paper's protocol; on for a robot, [`MethodConfig::for_robot`]).
    pub stillness: StillnessConfig,
    /// The robot's IMU preset, when it names one: its error sources need the extended model,
    /// and a verdict says so when the method fitted less.
    pub preset: Option<crate::presets::ImuPreset>,
    /// The encoders' resolution (radians; 0: ideal encoders, the paper's). At one pose every
    /// sample reads the same tick, so its rounding does not average out: the estimators
    /// weight each pose by its effective samples ([`MethodConfig::effective_samples`]) and
    /// the stated sigma includes it.
    pub encoder_tick: f64,
}

impl Default for MethodConfig {
    fn default() -> Self {
        MethodConfig {
            head: HeadModel::icub(),
            limits: JointLimits::paper(),
            imu: ImuKind::Orientation,
            noise: NoiseModel::paper(),
            validation: Validation::default(),
            samples_per_pose: 1,
            max_moves: 10,
            probe_poses: Vec::new(),
            pan_over_all_poses: false,
            trust_radius: 0.35,
            motion_tolerance: 0.01,
            max_rejected_samples: 50,
            sample_timeout_s: 2.0,
            move_timeout_s: 30.0,
            prior_half_width: 0.7,
            target_sigma: 0.0017,
            chain_check: ChainCheckConfig::default(),
            model: ErrorModel::default(),
            timing: MotionTiming::default(),
            time_optimal: false,
            time_budget_s: None,
            stillness: StillnessConfig::default(),
            preset: None,
            encoder_tick: 0.0,
        }
    }
}

/// Robot-seconds the default run's design may spend (the return to the zero included): a
/// noisy IMU that cannot reach the target in it stops there and says how far it got.
pub const ROBOT_TIME_BUDGET_S: f64 = 60.0;

/// Moves the time-optimal design may make (it stops at its target long before, or at its
/// time budget).
pub const TIME_OPTIMAL_MAX_MOVES: usize = 40;

/// The robot's encoder tick: what its bridge describes, else the iCub's 12-bit encoders'.
fn robot_tick(robot: &RobotDescription) -> f64 {
    if robot.encoder_resolution.is_finite() && robot.encoder_resolution > 0.0 {
        robot.encoder_resolution
    } else {
        crate::servo::ENCODER_TICK
    }
}

impl MethodConfig {
    /// The model a robot whose IMU is `preset` needs: the set the core recommends for its
    /// kind ([`ErrorModel::recommended`]); without a preset, the configuration as it is (the
    /// paper's three offsets by default), as `headcal calibrate --model` leaves it.
    pub fn with_preset(mut self, preset: Option<crate::presets::ImuPreset>) -> Self {
        if preset.is_some() {
            self.model = ErrorModel::recommended(self.imu);
        }
        self.preset = preset;
        self
    }

    /// The configuration for the robot a bridge describes: its chain, limits, IMU, noise,
    /// speeds and IMU rate (the robot time the time-optimal design plans with), the chain
    /// check on, with the robot's joint names and expected offsets, the stillness gate on,
    /// the encoders' tick in the sigma, and the time-optimal design toward the robot's
    /// target (`target_sigma`), else a third of the tick ([`MethodConfig::time_optimal`],
    /// [`MethodConfig::target_sigma`]).
    pub fn for_robot(robot: &RobotDescription, samples_per_pose: usize) -> Self {
        MethodConfig {
            head: robot.head,
            limits: robot.limits,
            imu: robot.imu,
            noise: robot.noise,
            samples_per_pose,
            timing: MotionTiming {
                speed: robot.speed_limit,
                sample_rate_hz: robot.imu_rate_hz,
                ..MotionTiming::default()
            },
            chain_check: ChainCheckConfig {
                enabled: true,
                names: robot.joint_names.clone(),
                max_offset: robot.max_offset,
                ..ChainCheckConfig::default()
            },
            // A real servo says "done" while the head still rings: sample only once it is
            // still (a recording keeps the gate's wait; `headcal replay` leaves it out).
            stillness: StillnessConfig::on(),
            encoder_tick: robot_tick(robot),
            // The default run is the time-optimal design toward a stated target: a third of
            // the encoders' tick (0.03° on the iCub's 12-bit encoders).
            time_optimal: true,
            time_budget_s: Some(ROBOT_TIME_BUDGET_S),
            target_sigma: robot
                .target_sigma
                .filter(|t| t.is_finite() && *t > 0.0)
                .unwrap_or(robot_tick(robot) / 3.0),
            max_moves: TIME_OPTIMAL_MAX_MOVES,
            ..MethodConfig::default()
        }
    }

    /// What `samples` samples at one pose are worth once the encoders' tick is counted: the
    /// rounding of each joint (variance `tick² / 12`) moves the up direction by about the
    /// joint's error on two of its three components, so each component gets `2/3 · tick² /
    /// 12` of variance that K does not divide: `1 / (1 / K + (2/3) · tick² / 12 / var)`.
    pub fn effective_samples(&self, samples: usize) -> f64 {
        let k = samples.max(1) as f64;
        1.0 / (1.0 / k + self.sample_floor())
    }

    /// The encoders' tick's share of one pose's variance, in samples' worth:
    /// `(2/3) · tick² / 12 / var` (0 with ideal encoders); a pose is worth at most its
    /// inverse in samples, whatever K ([`MethodConfig::effective_samples`]).
    pub fn sample_floor(&self) -> f64 {
        let var = self.noise.entry_variance(self.imu);
        if self.encoder_tick <= 0.0 || var <= 0.0 {
            return 0.0;
        }
        2.0 / 3.0 * self.encoder_tick.powi(2) / 12.0 / var
    }

    /// Whether the procedure takes `obs`: the configured IMU's kind, a valid reading
    /// ([`MethodConfig::validation`]), encoders inside the limits (with its slack).
    pub fn check_observation(&self, obs: &crate::Observation) -> Result<(), crate::ImuError> {
        let got = obs.imu.kind();
        if got != self.imu {
            return Err(crate::ImuError::WrongKind {
                expected: self.imu,
                got,
            });
        }
        self.validation.check(&obs.imu)?;
        self.validation.check_encoders(obs.encoders, &self.limits)
    }

    /// The measurement model the model-based estimator uses for this IMU.
    pub fn measurement_model(&self) -> MeasurementModel {
        MeasurementModel {
            head: self.head,
            full_matrix: self.imu == ImuKind::Orientation,
        }
    }

    /// Standard deviation of one component of the averaged upright residual.
    pub fn residual_sigma(&self) -> f64 {
        (self.noise.entry_variance(self.imu) / self.samples_per_pose.max(1) as f64).sqrt()
    }

    /// The residual norm below which the head counts as upright: 3 sigma of a 2-D Gaussian
    /// (exceeded by chance in about 1% of poses).
    pub fn noise_floor(&self) -> f64 {
        3.0 * self.residual_sigma()
    }

    /// The model-based estimate from every pose (global start, plus `warm` if given).
    pub fn model_estimate(
        &self,
        poses: &[PoseMeasurement],
        warm: Option<Joints>,
    ) -> Result<Estimate, EstimateError> {
        let data: Vec<PoseData> = poses
            .iter()
            .map(|m| PoseData {
                weight: self.effective_samples(m.samples)
                    / self.noise.entry_variance(self.imu).max(1e-12),
                ..PoseData::from_measurement(m, &self.noise, self.imu)
            })
            .collect();
        let options = LmOptions {
            prior_half_width: self.prior_half_width,
            initial: warm,
            ..LmOptions::default()
        };
        estimate_offsets(&self.measurement_model(), &data, &options)
    }

    /// The model-based estimate tracked from `warm` only (cheap, for per-pose display).
    pub fn tracked_estimate(
        &self,
        poses: &[PoseMeasurement],
        warm: Joints,
    ) -> Result<Estimate, EstimateError> {
        let data: Vec<PoseData> = poses
            .iter()
            .map(|m| PoseData {
                weight: self.effective_samples(m.samples)
                    / self.noise.entry_variance(self.imu).max(1e-12),
                ..PoseData::from_measurement(m, &self.noise, self.imu)
            })
            .collect();
        estimate_offsets(&self.measurement_model(), &data, &LmOptions::warm(warm))
    }
}

/// What a planner believes now.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanEstimate {
    /// The start-up offsets `theta0` believed now (radians): true angle = encoder + offset.
    pub offsets: Joints,
    /// Their 1-sigma (radians), where the method has a bound for them.
    pub sigma: Option<Joints>,
    /// The body's azimuth `psi` about the vertical (radians), where it was estimated (orientation
    /// IMUs only).
    pub psi: Option<f64>,
    /// The extended model's estimate (error sources and their sigmas), when the method
    /// fits one; `offsets` and `sigma` are then its offsets.
    pub extended: Option<Box<ExtendedEstimate>>,
    /// Joints the poses the method used cannot determine (beyond those whose `sigma` is over
    /// [`UNDETERMINED_SIGMA`](crate::procedure::UNDETERMINED_SIGMA), which the procedure
    /// finds itself): the paper's methods' pan from one pose.
    pub undetermined: Vec<UndeterminedJoint>,
    /// The fit's chi-square and degrees of freedom over every pose, where the method fits
    /// its model to them (the honest verdict's misfit test).
    pub fit: Option<(f64, usize)>,
}

impl From<&Estimate> for PlanEstimate {
    fn from(e: &Estimate) -> Self {
        PlanEstimate {
            offsets: e.offsets,
            sigma: Some(e.sigma),
            psi: e.psi,
            extended: None,
            undetermined: Vec::new(),
            fit: Some((e.chi_square, e.dof)),
        }
    }
}

impl From<&ExtendedEstimate> for PlanEstimate {
    fn from(e: &ExtendedEstimate) -> Self {
        PlanEstimate {
            offsets: e.offsets,
            sigma: Some(e.offsets_sigma()),
            psi: e
                .free
                .contains(&crate::extended::Parameter::Azimuth)
                .then(|| e.values[14]),
            extended: Some(Box::new(e.clone())),
            undetermined: Vec::new(),
            fit: Some((e.chi_square, e.dof)),
        }
    }
}

/// Where to go next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step {
    /// Move there and take `samples_per_pose` samples.
    MoveTo(Joints),
    /// Move there and take this many samples.
    Probe {
        /// The encoder displacement to move to (radians).
        target: Joints,
        /// How many samples to take there.
        samples: usize,
    },
    /// Stop: the plan's verdict is final.
    Finish,
}

/// A planner's answer after a pose.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// What to do next.
    pub step: Step,
    /// The belief after this pose, when the method has one.
    pub estimate: Option<PlanEstimate>,
    /// `Running` while moving on; final when `step` is `Finish`.
    pub verdict: Verdict,
}

/// A calibration method: one trait for every solver.
pub trait Planner {
    /// Which method this planner implements.
    fn method(&self) -> Method;
    /// Called after each pose with every pose measured so far (the last is new) and the
    /// moves made; returns the next step.
    fn plan(&mut self, poses: &[PoseMeasurement], moves: usize) -> Plan;
    /// Why the planner refuses to run at all, if it does: the procedure then fails before
    /// anything moves (the chain check included).
    fn refusal(&self) -> Option<&str> {
        None
    }
}

/// The residual norm a correct result stays under at its estimated zero: 3.5 sigma of the
/// residual there, from the samples' noise (`residual_sigma`, per component) and, where
/// known, the estimate's own uncertainty on tilt and swing; a correct result exceeds it by
/// chance in about 0.2% of checks. The methods' final verdict and the console's Verify use it.
pub fn upright_threshold(residual_sigma: f64, sigma: Option<Joints>) -> f64 {
    let estimate_var = sigma.map_or(0.0, |s| (s.tilt.powi(2) + s.swing.powi(2)) / 2.0);
    3.5 * (residual_sigma.powi(2) + estimate_var).sqrt()
}

#[cfg(test)]
mod verify_tests;
