//! The realistic experiment: an iCub head inside its real neck range, at its calibrators'
//! speed, with an IMU preset's noise and random error sources within the preset's spreads
//! (misalignment, bias, scale) and the wobble after each move. Each trial runs three
//! methods on the same head:
//! - `paper`: the designed method with the paper's three-offset model (the honest baseline:
//!   the error sources bias its zero);
//! - `extended`: the designed method with the extended model, K samples at every pose;
//! - `time-optimal`: the designed method with the extended model, poses and K chosen to
//!   reach the target 1-sigma on the head's zero in the fewest robot-seconds.
//!
//! Errors are of the head's zero (estimate minus the true offsets); the bound is each
//! method's own model's Cramér-Rao bound for the poses it visited, at the truth. A trial
//! fails when the method gives no estimate or one off by more than 0.5 rad (the paper's
//! success threshold); it is *flagged* when the method's own verdict is not "converged"
//! (its check at the zero saw a misfit), and counts in the errors all the same.
//!
//! Not simulated here: encoder quantisation (an iCub's 0.087° tick, if the controller leaves
//! the joint anywhere within it, adds about 0.025°/√N to each zero over N poses) and the
//! chest's tilt (level, and assumed level).

use super::{SUCCESS_THRESHOLD, wrap_angle};
use crate::estimate::{MeasurementModel, cramer_rao_bound};
use crate::extended::{ErrorModel, full_vector};
use crate::presets::ImuPreset;
use crate::rng::Rng;
use crate::sim::{self, SimConfig, SimTiming, SimulatedHead};
use crate::timing::MotionTiming;
use crate::urdf::{UrdfHead, UrdfLimitError};
use crate::{Calibration, HeadModel, JointLimits, Joints, Method, MethodConfig};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A real head's geometry, range and speeds, and the limits calibration may command.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RealisticHead {
    /// The chain: the joint axes, the IMU's mount `3RS` and the base `0RB`.
    pub head: HeadModel,
    /// The true joint range (radians): the robot's declared limits.
    pub range: JointLimits,
    /// The largest start-up offset expected (radians, each joint).
    pub max_offset: f64,
    /// Safety margin kept from the range (radians).
    pub margin: f64,
    /// Speeds, settling and IMU rate.
    pub timing: MotionTiming,
}

impl RealisticHead {
    /// Limits on commanded encoder displacements: the range shrunk by the largest start-up
    /// offset and the margin, so no command can reach past the real range.
    pub fn limits(&self) -> JointLimits {
        let shrink = Joints::splat(self.max_offset + self.margin);
        JointLimits {
            min: self.range.min + shrink,
            max: self.range.max - shrink,
        }
    }
}

impl RealisticHead {
    /// The realistic head of a robot's URDF chain: its joints' limits as the range, the
    /// speed [`realistic_head`]'s (10°/s, or the URDF's velocity limit where lower), and
    /// otherwise as [`realistic_head`] (offsets up to 10°, a 2° margin, 0.5 s of settling).
    /// Refused when a neck joint has no limit or one too narrow for the offsets and margin.
    pub fn from_urdf(urdf: &UrdfHead) -> Result<RealisticHead, UrdfLimitError> {
        let base = realistic_head();
        let range = urdf.calibration_limits(0.0, 0.0)?;
        // Checks the commanded range is not empty.
        urdf.calibration_limits(base.margin, base.max_offset)?;
        Ok(RealisticHead {
            head: urdf.model,
            range,
            timing: MotionTiming {
                speed: urdf.speed_limit(base.timing.speed.tilt),
                ..base.timing
            },
            ..base
        })
    }
}

/// The realistic iCub head: the built-in iCub chain (`HeadModel::icub()`), the neck range of
/// the iCub's models (neck_pitch -40°..+22°, neck_roll ±20°, neck_yaw ±50°), start-up
/// offsets up to 10° and a 2° margin (commanded pitch -28°..+10°, roll ±8°, yaw ±38°), 10°/s
/// as the iCub's calibrators move the head, and 0.5 s of settling (an assumption, longer
/// than the presets' 0.4 s wobble).
///
/// A robot's own chain and range come from its URDF instead: [`RealisticHead::from_urdf`]
/// (`headcal experiment realistic --urdf`).
pub fn realistic_head() -> RealisticHead {
    let d = |v: f64| v.to_radians();
    RealisticHead {
        head: HeadModel::icub(),
        range: JointLimits {
            min: Joints::new(d(-40.0), d(-20.0), d(-50.0)),
            max: Joints::new(d(22.0), d(20.0), d(50.0)),
        },
        max_offset: d(10.0),
        margin: d(2.0),
        timing: MotionTiming {
            speed: Joints::splat(d(10.0)),
            acceleration: None,
            settle_s: 0.5,
            sample_rate_hz: 100.0,
        },
    }
}

/// The three methods of the experiment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RealisticMethod {
    /// The designed method with the paper's three-offset model, K samples at every pose.
    Paper,
    /// The designed method with the extended model, K samples at every pose.
    Extended,
    /// The designed method with the extended model, poses and K chosen for the fewest
    /// robot-seconds to the target 1-sigma.
    TimeOptimal,
}

impl RealisticMethod {
    /// The three, in the order the experiment reports them.
    pub const ALL: [RealisticMethod; 3] = [
        RealisticMethod::Paper,
        RealisticMethod::Extended,
        RealisticMethod::TimeOptimal,
    ];

    /// The name on the command line and in the JSON (`"time-optimal"`).
    pub fn name(self) -> &'static str {
        match self {
            RealisticMethod::Paper => "paper",
            RealisticMethod::Extended => "extended",
            RealisticMethod::TimeOptimal => "time-optimal",
        }
    }

    /// `"paper"` or `"extended"`: the model the method fits.
    pub fn model(self) -> &'static str {
        match self {
            RealisticMethod::Paper => "paper",
            _ => "extended",
        }
    }
}

/// How the experiment is run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RealisticConfig {
    /// Trials; each runs every method on the same head.
    pub trials: usize,
    /// The seed every trial's head derives from ([`RealisticConfig::trial_head`]).
    pub seed: u64,
    /// The IMU: its kind, noise, rate, error-source spreads and wobble.
    pub preset: ImuPreset,
    /// K for the fixed-K methods, and K at the start and the verification of the
    /// time-optimal one.
    pub samples_per_pose: usize,
    /// Target 1-sigma on the head's zero (radians): every method stops probing there.
    pub target_sigma: f64,
    /// Robot-seconds the time-optimal design may spend.
    pub time_budget_s: Option<f64>,
    /// Moves the fixed-K methods may make (the paper's budget: 10).
    pub max_moves: usize,
    /// The head: [`realistic_head`] (the built-in iCub chain), or one built from a robot's
    /// URDF ([`RealisticHead::from_urdf`]).
    pub head: RealisticHead,
}

impl Default for RealisticConfig {
    fn default() -> Self {
        RealisticConfig {
            trials: 1000,
            seed: 1,
            preset: ImuPreset::Bno055,
            samples_per_pose: 100,
            target_sigma: 0.05f64.to_radians(),
            time_budget_s: None,
            max_moves: 10,
            head: realistic_head(),
        }
    }
}

impl RealisticConfig {
    /// The method configuration of `method` on the realistic head.
    pub fn method_config(&self, method: RealisticMethod) -> MethodConfig {
        let rh = self.head;
        let spec = self.preset.spec();
        let timing = MotionTiming {
            sample_rate_hz: spec.rate_hz,
            ..rh.timing
        };
        MethodConfig {
            head: rh.head,
            limits: rh.limits(),
            imu: spec.kind,
            noise: spec.noise,
            samples_per_pose: self.samples_per_pose,
            max_moves: match method {
                RealisticMethod::TimeOptimal => 40,
                _ => self.max_moves,
            },
            target_sigma: self.target_sigma,
            model: match method {
                RealisticMethod::Paper => ErrorModel::default(),
                _ => ErrorModel::recommended(spec.kind),
            },
            timing,
            time_optimal: method == RealisticMethod::TimeOptimal,
            time_budget_s: self.time_budget_s,
            ..MethodConfig::default()
        }
    }

    /// Trial `i`'s simulated head: offsets within the largest start-up offset, a random
    /// azimuth, error sources within the preset's spreads (the same for every method).
    pub fn trial_head(&self, i: usize) -> SimConfig {
        let rh = self.head;
        let spec = self.preset.spec();
        let mut rng = Rng::derive(self.seed ^ 0x5EA1, i as u64);
        let m = rh.max_offset;
        SimConfig {
            head: rh.head,
            offsets: Joints::new(rng.uniform(-m, m), rng.uniform(-m, m), rng.uniform(-m, m)),
            psi: rng.uniform(-PI, PI),
            imu: spec.kind,
            noise: spec.noise,
            encoder_resolution: 0.0,
            limits: rh.limits(),
            sources: spec.spreads.draw(&mut rng),
            settling: spec.settling,
            seed: rng.next_u64(),
            ..SimConfig::default()
        }
    }
}

/// One trial of one method.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RealisticOutcome {
    /// Estimate minus the true offsets (pan wrapped); `None` without an estimate.
    pub error: Option<Joints>,
    /// Whether the method's own verdict was "converged".
    pub converged: bool,
    /// The method's own model's bound's 1-sigma at the truth for the poses it visited.
    pub bound: Option<Joints>,
    /// Robot time the run took (seconds).
    pub robot_seconds: f64,
    /// Poses measured (the start and the verification included).
    pub poses: usize,
}

/// Runs `method` on trial `i`'s head.
pub fn run_trial(cfg: &RealisticConfig, method: RealisticMethod, i: usize) -> RealisticOutcome {
    let config = cfg.method_config(method);
    let sim_config = cfg.trial_head(i);
    let truth = sim_config.offsets;
    let truth_vector = full_vector(truth, &sim_config.sources, sim_config.chest, sim_config.psi);
    let mut head = SimulatedHead::new(sim_config);
    let mut calibration = Calibration::new(Method::Designed, config.clone());
    let timing = SimTiming::from_motion(&config.timing);
    let report = sim::run_with(&mut calibration, &mut head, &timing, |_| {});
    let error = report.offsets.map(|o| {
        let e = o - truth;
        Joints::new(e.tilt, e.swing, wrap_angle(e.pan))
    });
    let bound = if config.model.is_paper() {
        let model = MeasurementModel {
            head: config.head,
            full_matrix: config.imu == crate::ImuKind::Orientation,
        };
        let var = config.noise.entry_variance(config.imu);
        let visited: Vec<(Joints, f64)> = report
            .poses
            .iter()
            .map(|p| (p.encoders, p.samples as f64 / var))
            .collect();
        cramer_rao_bound(&model, truth, &visited)
            .ok()
            .map(|c| Joints::new(c[(0, 0)].sqrt(), c[(1, 1)].sqrt(), c[(2, 2)].sqrt()))
    } else {
        config.extended_bound(&truth_vector, &report.poses)
    };
    RealisticOutcome {
        error,
        converged: report.verdict.is_success(),
        bound,
        robot_seconds: report.robot_seconds,
        poses: report.poses.len(),
    }
}

/// Running sums of outcomes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RealisticTally {
    trials: usize,
    failures: usize,
    flagged: usize,
    sq: [f64; 3],
    max: [f64; 3],
    bound_sq: [f64; 3],
    bound_n: usize,
    seconds: f64,
    seconds_max: f64,
    poses: usize,
}

/// Mean and largest robot-seconds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Seconds {
    /// The mean over the trials (seconds).
    pub mean: f64,
    /// The largest (seconds).
    pub max: f64,
}

/// One method's statistics (radians, errors of the head's zero): the JSON of
/// `headcal experiment realistic --json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RealisticResult {
    /// The method's name ([`RealisticMethod::name`]).
    pub method: String,
    /// The model it fits ([`RealisticMethod::model`]).
    pub model: String,
    /// Trials run.
    pub trials: usize,
    /// Trials with no estimate or one off by [`SUCCESS_THRESHOLD`] or more.
    pub failures: usize,
    /// Trials whose own verdict was not "converged" (failures included).
    pub flagged: usize,
    /// RMSE over the trials that did not fail.
    pub rmse: Joints,
    /// Largest absolute error over the trials that did not fail.
    pub max: Joints,
    /// The bound's 1-sigma, RMS over the trials.
    pub bound: Joints,
    /// Robot time per calibration.
    pub robot_seconds: Seconds,
    /// Mean poses per calibration (the start and the verification included).
    pub mean_poses: f64,
}

impl RealisticTally {
    /// Counts one trial's outcome.
    pub fn add(&mut self, o: &RealisticOutcome) {
        self.trials += 1;
        self.seconds += o.robot_seconds;
        self.seconds_max = self.seconds_max.max(o.robot_seconds);
        self.poses += o.poses;
        self.flagged += usize::from(!o.converged);
        match o.error {
            Some(e) if e.is_finite() && e.max_abs() < SUCCESS_THRESHOLD => {
                for i in 0..3 {
                    self.sq[i] += e.get(i).powi(2);
                    self.max[i] = self.max[i].max(e.get(i).abs());
                }
            }
            _ => self.failures += 1,
        }
        if let Some(b) = o.bound {
            self.bound_n += 1;
            for i in 0..3 {
                self.bound_sq[i] += b.get(i).powi(2);
            }
        }
    }

    /// Adds another tally's trials (from a parallel chunk).
    pub fn merge(&mut self, o: &RealisticTally) {
        self.trials += o.trials;
        self.failures += o.failures;
        self.flagged += o.flagged;
        for i in 0..3 {
            self.sq[i] += o.sq[i];
            self.max[i] = self.max[i].max(o.max[i]);
            self.bound_sq[i] += o.bound_sq[i];
        }
        self.bound_n += o.bound_n;
        self.seconds += o.seconds;
        self.seconds_max = self.seconds_max.max(o.seconds_max);
        self.poses += o.poses;
    }

    /// The statistics so far, labelled with `method`.
    pub fn result(&self, method: RealisticMethod) -> RealisticResult {
        let ok = (self.trials - self.failures).max(1) as f64;
        let n = self.trials.max(1) as f64;
        RealisticResult {
            method: method.name().into(),
            model: method.model().into(),
            trials: self.trials,
            failures: self.failures,
            flagged: self.flagged,
            rmse: Joints::from_array(self.sq.map(|v| (v / ok).sqrt())),
            max: Joints::from_array(self.max),
            bound: Joints::from_array(
                self.bound_sq
                    .map(|v| (v / self.bound_n.max(1) as f64).sqrt()),
            ),
            robot_seconds: Seconds {
                mean: self.seconds / n,
                max: self.seconds_max,
            },
            mean_poses: self.poses as f64 / n,
        }
    }
}

/// Trials `range` of `method`.
pub fn run_trials(
    cfg: &RealisticConfig,
    method: RealisticMethod,
    range: std::ops::Range<usize>,
) -> RealisticTally {
    let mut t = RealisticTally::default();
    for i in range {
        t.add(&run_trial(cfg, method, i));
    }
    t
}

/// The whole experiment, one thread.
pub fn realistic_experiment(cfg: &RealisticConfig) -> Vec<RealisticResult> {
    RealisticMethod::ALL
        .iter()
        .map(|&m| run_trials(cfg, m, 0..cfg.trials).result(m))
        .collect()
}
