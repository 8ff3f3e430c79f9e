//! The paper's Monte Carlo experiment (Section IV) and convergence-basin maps.
//!
//! A trial draws the start-up pan uniformly in [-π/6, π/6] and the body's azimuth uniformly
//! in [-π, π), with the start tilt and swing given by the configuration, then runs one
//! method against the simulated head with the paper's noise. A trial succeeds when every
//! joint's error is below 0.5 rad. MAE and RMSE are over the successful trials; the bound is
//! the Cramér-Rao bound of the poses the method visited, at the truth, RMS over all trials.

pub mod realistic;
pub mod servo;
mod sigma_check;

pub use sigma_check::SigmaCheck;

use crate::estimate::{MeasurementModel, cramer_rao_bound};
use crate::rng::Rng;
use crate::sim::{self, SimConfig, SimulatedHead};
use crate::{Calibration, ImuKind, JointLimits, Joints, Method, MethodConfig, NoiseModel};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The four start configurations `(tilt, swing)` of the paper's Tables I and II.
pub const PAPER_CONFIGS: [(f64, f64); 4] = [
    (PI / 6.0, PI / 6.0),
    (PI / 6.0, PI / 12.0),
    (PI / 12.0, PI / 6.0),
    (PI / 12.0, PI / 12.0),
];

/// Error above which a joint counts as failed (radians).
pub const SUCCESS_THRESHOLD: f64 = 0.5;

/// One row of a table published in the paper: MAE per joint and failures out of 10.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PaperRow {
    /// Mean absolute error per joint over the successful trials (radians).
    pub mae: Joints,
    /// Trials that failed (some joint off by [`SUCCESS_THRESHOLD`] or more, or no estimate).
    pub failures: usize,
    /// Trials in the row (the paper ran 10).
    pub trials: usize,
}

/// Table I (the systematic/Newton method), rows in [`PAPER_CONFIGS`] order (the third row's
/// label in the paper is a typo for (π/12, π/6)).
pub const TABLE_I: [PaperRow; 4] = [
    PaperRow {
        mae: Joints::new(0.0509, 0.0629, 0.1067),
        failures: 1,
        trials: 10,
    },
    PaperRow {
        mae: Joints::new(0.0493, 0.0431, 0.0706),
        failures: 0,
        trials: 10,
    },
    PaperRow {
        mae: Joints::new(0.0436, 0.0902, 0.1460),
        failures: 1,
        trials: 10,
    },
    PaperRow {
        mae: Joints::new(0.0593, 0.0298, 0.1233),
        failures: 1,
        trials: 10,
    },
];

/// Table II (Broyden; its caption is a typo), rows in [`PAPER_CONFIGS`] order.
pub const TABLE_II: [PaperRow; 4] = [
    PaperRow {
        mae: Joints::new(0.0812, 0.0309, 0.1334),
        failures: 1,
        trials: 10,
    },
    PaperRow {
        mae: Joints::new(0.0778, 0.0709, 0.1404),
        failures: 1,
        trials: 10,
    },
    PaperRow {
        mae: Joints::new(0.0177, 0.0228, 0.0807),
        failures: 0,
        trials: 10,
    },
    PaperRow {
        mae: Joints::new(0.0222, 0.0179, 0.0692),
        failures: 2,
        trials: 10,
    },
];

/// The paper's published row for a method and configuration index, where it has one.
pub fn paper_row(method: Method, config_index: usize) -> Option<PaperRow> {
    match method {
        Method::Systematic => TABLE_I.get(config_index).copied(),
        Method::Broyden => TABLE_II.get(config_index).copied(),
        _ => None,
    }
}

/// How the experiment is run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExperimentConfig {
    /// Trials per method and start configuration (the paper: 10).
    pub trials: usize,
    /// The seed every trial's truth and noise derive from ([`trial_sim_config`]).
    pub seed: u64,
    /// IMU samples averaged per pose (the paper: 1).
    pub samples_per_pose: usize,
    /// The IMU noise the simulator draws and the estimators assume.
    pub noise: NoiseModel,
    /// The methods to run, in the order of the results.
    pub methods: Vec<Method>,
    /// What the simulated IMU reports (the paper: the full orientation).
    pub imu: ImuKind,
}

impl Default for ExperimentConfig {
    fn default() -> Self {
        ExperimentConfig {
            trials: 1000,
            seed: 1,
            samples_per_pose: 1,
            noise: NoiseModel::paper(),
            methods: Method::ALL.to_vec(),
            imu: ImuKind::Orientation,
        }
    }
}

impl ExperimentConfig {
    /// The method configuration a trial uses. The paper's methods run as published, with no
    /// joint limits (±2π); ours run inside the paper experiment's ±1 rad limits.
    pub fn method_config(&self, method: Method) -> MethodConfig {
        let limits = match method {
            Method::Systematic | Method::Broyden => JointLimits::symmetric(Joints::splat(2.0 * PI)),
            Method::BroydenSafe | Method::Designed => JointLimits::paper(),
        };
        MethodConfig {
            limits,
            imu: self.imu,
            noise: self.noise,
            samples_per_pose: self.samples_per_pose,
            ..MethodConfig::default()
        }
    }
}

/// One trial's outcome.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialOutcome {
    /// Estimate minus truth (pan wrapped to (-π, π]); `None` when there was no estimate.
    pub error: Option<Joints>,
    /// Whether every joint's error is under [`SUCCESS_THRESHOLD`] (the paper's scoring).
    pub success: bool,
    /// Whether the method's own verdict was "converged" (its online diagnosis).
    pub converged: bool,
    /// The bound's 1-sigma at the truth for the poses visited.
    pub bound: Option<Joints>,
    /// Moves the run made.
    pub moves: usize,
    /// Robot time the run took (seconds: moves, settling, samples).
    pub robot_seconds: f64,
}

/// Runs one method on one simulated head and scores it against the truth.
pub fn run_trial(method: Method, config: &MethodConfig, sim_config: SimConfig) -> TrialOutcome {
    run_trial_with(method, config, sim_config, |_| {})
}

/// [`run_trial`], calling `on_event` for every event of the calibration (the figures of
/// `headcal experiment paper` draw its iterations).
pub fn run_trial_with(
    method: Method,
    config: &MethodConfig,
    sim_config: SimConfig,
    on_event: impl FnMut(&crate::Event),
) -> TrialOutcome {
    let truth = sim_config.offsets;
    let mut sim_config = sim_config;
    sim_config.limits = config.limits;
    sim_config.imu = config.imu;
    let mut head = SimulatedHead::new(sim_config);
    let mut calibration = Calibration::new(method, config.clone());
    let report = sim::run_with(
        &mut calibration,
        &mut head,
        &sim::SimTiming::default(),
        on_event,
    );
    let error = report.offsets.map(|o| {
        let e = o - truth;
        Joints::new(e.tilt, e.swing, wrap_angle(e.pan))
    });
    let success = error.is_some_and(|e| e.is_finite() && e.max_abs() < SUCCESS_THRESHOLD);
    let bound = bound_at_truth(config, truth, &report.poses);
    TrialOutcome {
        error,
        success,
        converged: report.verdict.is_success(),
        bound,
        moves: report.moves,
        robot_seconds: report.robot_seconds,
    }
}

fn bound_at_truth(
    config: &MethodConfig,
    truth: Joints,
    poses: &[crate::PoseMeasurement],
) -> Option<Joints> {
    let model = MeasurementModel {
        head: config.head,
        full_matrix: config.imu == ImuKind::Orientation,
    };
    let var = config.noise.entry_variance(config.imu);
    let visited: Vec<(Joints, f64)> = poses
        .iter()
        .map(|p| (p.encoders, p.samples as f64 / var))
        .collect();
    let c = cramer_rao_bound(&model, truth, &visited).ok()?;
    Some(Joints::new(
        c[(0, 0)].sqrt(),
        c[(1, 1)].sqrt(),
        c[(2, 2)].sqrt(),
    ))
}

/// Wraps an angle to (-π, π]: the one wrapping of the workspace (the fits' pan, the
/// experiments' errors, the console's differences all use it).
pub fn wrap_angle(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI { w - 2.0 * PI } else { w }
}

/// The start configuration of a result.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StartConfig {
    /// The start-up offset of tilt (radians, the truth `theta0`).
    pub tilt: f64,
    /// The start-up offset of swing (radians); pan's is drawn uniform in [-π/6, π/6].
    pub swing: f64,
}

/// Statistics of one method on one start configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MethodResult {
    /// The method.
    pub method: Method,
    /// The start configuration.
    pub config: StartConfig,
    /// Trials run.
    pub trials: usize,
    /// Trials that failed (see [`TrialOutcome::success`]).
    pub failures: usize,
    /// Trials whose own verdict was not "converged" (false alarms where it succeeded).
    pub not_converged: usize,
    /// Mean absolute error over the successful trials (radians).
    pub mae: Joints,
    /// Root-mean-square error over the successful trials (radians).
    pub rmse: Joints,
    /// The bound's 1-sigma, RMS over all trials (radians).
    pub crb: Joints,
    /// Moves per trial, on average over all trials.
    pub mean_moves: f64,
    /// Robot seconds per trial, on average over all trials.
    pub mean_robot_seconds: f64,
}

/// Accumulates trial outcomes into a [`MethodResult`].
#[derive(Clone, Debug, Default)]
pub struct Tally {
    trials: usize,
    failures: usize,
    not_converged: usize,
    abs: [f64; 3],
    sq: [f64; 3],
    bound_sq: [f64; 3],
    bound_n: usize,
    moves: f64,
    seconds: f64,
}

impl Tally {
    /// Counts one trial's outcome.
    pub fn add(&mut self, t: &TrialOutcome) {
        self.trials += 1;
        self.not_converged += usize::from(!t.converged);
        self.moves += t.moves as f64;
        self.seconds += t.robot_seconds;
        match t.error {
            Some(e) if t.success => {
                for i in 0..3 {
                    self.abs[i] += e.get(i).abs();
                    self.sq[i] += e.get(i).powi(2);
                }
            }
            _ => self.failures += 1,
        }
        if let Some(b) = t.bound {
            self.bound_n += 1;
            for i in 0..3 {
                self.bound_sq[i] += b.get(i).powi(2);
            }
        }
    }

    /// Adds another tally's trials (from a parallel chunk).
    pub fn merge(&mut self, o: &Tally) {
        self.trials += o.trials;
        self.failures += o.failures;
        self.not_converged += o.not_converged;
        for i in 0..3 {
            self.abs[i] += o.abs[i];
            self.sq[i] += o.sq[i];
            self.bound_sq[i] += o.bound_sq[i];
        }
        self.bound_n += o.bound_n;
        self.moves += o.moves;
        self.seconds += o.seconds;
    }

    /// The statistics so far, labelled with `method` and `config`.
    pub fn result(&self, method: Method, config: StartConfig) -> MethodResult {
        let ok = (self.trials - self.failures).max(1) as f64;
        let bn = self.bound_n.max(1) as f64;
        let n = self.trials.max(1) as f64;
        MethodResult {
            method,
            config,
            trials: self.trials,
            failures: self.failures,
            not_converged: self.not_converged,
            mae: Joints::from_array(self.abs.map(|v| v / ok)),
            rmse: Joints::from_array(self.sq.map(|v| (v / ok).sqrt())),
            crb: Joints::from_array(self.bound_sq.map(|v| (v / bn).sqrt())),
            mean_moves: self.moves / n,
            mean_robot_seconds: self.seconds / n,
        }
    }
}

/// Runs `trials` trials of `method` from one start configuration. Trial `i` of a
/// configuration draws the same truth for every method (common random numbers).
pub fn run_configuration(
    exp: &ExperimentConfig,
    method: Method,
    config_index: usize,
    start: StartConfig,
    trials: std::ops::Range<usize>,
) -> Tally {
    let mc = exp.method_config(method);
    let mut tally = Tally::default();
    for i in trials {
        let sim_config = trial_sim_config(exp, config_index, start, i);
        tally.add(&run_trial(method, &mc, sim_config));
    }
    tally
}

/// The simulated head of trial `trial` from a start configuration: the truth and noise seed
/// that every method meets there (what [`run_configuration`] runs).
pub fn trial_sim_config(
    exp: &ExperimentConfig,
    config_index: usize,
    start: StartConfig,
    trial: usize,
) -> SimConfig {
    let mut rng = Rng::derive(exp.seed, (config_index as u64) << 32 | trial as u64);
    SimConfig {
        noise: exp.noise,
        ..SimConfig::paper_trial(start.tilt, start.swing, &mut rng)
    }
}

/// The whole experiment: every method on the four configurations.
pub fn paper_experiment(exp: &ExperimentConfig) -> Vec<MethodResult> {
    let mut out = Vec::new();
    for &method in &exp.methods {
        for (ci, &(tilt, swing)) in PAPER_CONFIGS.iter().enumerate() {
            let start = StartConfig { tilt, swing };
            let tally = run_configuration(exp, method, ci, start, 0..exp.trials);
            out.push(tally.result(method, start));
        }
    }
    out
}

/// Success rate of one method over a grid of start configurations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BasinMap {
    /// The method.
    pub method: Method,
    /// Start tilts (radians), one per column.
    pub tilts: Vec<f64>,
    /// Start swings (radians), one per row.
    pub swings: Vec<f64>,
    /// Trials per cell.
    pub trials_per_cell: usize,
    /// `success[row][column]`: the fraction of successful trials.
    pub success: Vec<Vec<f64>>,
}

/// `n` evenly spaced values from `lo` to `hi` inclusive.
pub fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    match n {
        0 => vec![],
        1 => vec![lo],
        _ => (0..n)
            .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
            .collect(),
    }
}

/// The success rate of one cell of a basin map.
pub fn basin_cell(exp: &ExperimentConfig, method: Method, tilt: f64, swing: f64, cell: u64) -> f64 {
    let mc = exp.method_config(method);
    let mut ok = 0;
    for i in 0..exp.trials {
        let mut rng = Rng::derive(exp.seed ^ 0xBA51, cell << 32 | i as u64);
        let sim_config = SimConfig {
            noise: exp.noise,
            ..SimConfig::paper_trial(tilt, swing, &mut rng)
        };
        ok += run_trial(method, &mc, sim_config).success as usize;
    }
    ok as f64 / exp.trials.max(1) as f64
}

/// A basin map over `tilts` x `swings` with `exp.trials` trials per cell.
pub fn basin_map(
    exp: &ExperimentConfig,
    method: Method,
    tilts: &[f64],
    swings: &[f64],
) -> BasinMap {
    let success = swings
        .iter()
        .enumerate()
        .map(|(r, &s)| {
            tilts
                .iter()
                .enumerate()
                .map(|(c, &t)| basin_cell(exp, method, t, s, (r * tilts.len() + c) as u64))
                .collect()
        })
        .collect();
    BasinMap {
        method,
        tilts: tilts.to_vec(),
        swings: swings.to_vec(),
        trials_per_cell: exp.trials,
        success,
    }
}
