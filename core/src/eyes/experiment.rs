//! The eyes' accuracy experiment: many simulated heads (random eye and neck offsets, the
//! board jittered around 0.6 m in front), each calibrated from the designed poses with the
//! neck known to its sigma, the errors against the Cramér-Rao bound.

use super::chain::{Eye, HeadAngles, HeadVersion, Pose};
use super::design::{EyesDesignOptions, design_eyes_poses, eyes_robot_seconds};
use super::estimate::{EyesOptions, EyesPrior, estimate_eyes, eyes_fisher, offsets_covariance};
use super::model::{Layout, Rig};
use super::sim::{EyesTruth, board_in_front, simulate_views};
use super::{BoardSpec, Intrinsics};
use crate::rng::Rng;
use crate::timing::MotionTiming;
use nalgebra::{Rotation3, Vector3};

const DEG: f64 = std::f64::consts::PI / 180.0;

/// What the experiment draws and assumes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyesExperimentConfig {
    /// Seed of every draw.
    pub seed: u64,
    /// Corner noise, pixels per coordinate.
    pub pixel_sigma: f64,
    /// The neck's calibration's 1-sigma per joint (rad); its error is drawn with it.
    pub neck_sigma: f64,
    /// Half-width of the uniform draw of every eye and neck offset (rad).
    pub offset_spread: f64,
    /// The board's distance in front of the eyes (m).
    pub distance: f64,
    /// Whether the cameras' mountings are drawn (0.5 degree sigma) and estimated.
    pub mount: bool,
    /// Poses to design.
    pub poses: usize,
}

impl Default for EyesExperimentConfig {
    fn default() -> Self {
        EyesExperimentConfig {
            seed: 1,
            pixel_sigma: 0.3,
            neck_sigma: 0.05 * DEG,
            offset_spread: 2.0 * DEG,
            distance: 0.6,
            mount: false,
            poses: 8,
        }
    }
}

/// The setting every run shares: the rig (iCub head v2, iCubGenova11's cameras, the 8×6
/// 25 mm board) and the designed poses.
#[derive(Clone, Debug)]
pub struct EyesSetup {
    /// The rig.
    pub rig: Rig,
    /// The designed poses.
    pub poses: Vec<HeadAngles>,
    /// Robot seconds to visit them (0.5 rad/s, 0.3 s settling, 2 frames at 30 Hz).
    pub robot_seconds: f64,
}

/// The rig and its designed poses for `config`.
pub fn eyes_setup(config: &EyesExperimentConfig) -> EyesSetup {
    let rig = Rig::new(
        HeadVersion::V2,
        Intrinsics::icub_genova11_left(),
        Intrinsics::icub_genova11_right(),
        BoardSpec::icub(),
    );
    let nominal = nominal(&rig, config);
    let prior = EyesPrior {
        neck_offsets: [0.0; 3],
        neck_sigma: [config.neck_sigma; 3],
        pixel_sigma: config.pixel_sigma,
    };
    let options = EyesDesignOptions {
        margin_px: 14.0,
        poses: config.poses,
        ..EyesDesignOptions::default()
    };
    let layout = Layout {
        mount: config.mount,
    };
    let poses = design_eyes_poses(&rig, &nominal, &prior, layout, &options);
    let robot_seconds = eyes_robot_seconds(&poses, &MotionTiming::default(), 2, 30.0);
    EyesSetup {
        rig,
        poses,
        robot_seconds,
    }
}

fn nominal(rig: &Rig, config: &EyesExperimentConfig) -> EyesTruth {
    EyesTruth {
        offsets: [0.0; 3],
        neck: [0.0; 3],
        board: board_in_front(rig, config.distance),
        mounts: [(0.0, 0.0); 2],
    }
}

/// One run's outcome.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyesRun {
    /// Estimate minus truth (tilt, version, vergence), rad; `None` when the run failed.
    pub error: Option<[f64; 3]>,
    /// The bound's variance of each offset at this run's truth, rad².
    pub bound: [f64; 3],
}

/// One run's drawn truth, the neck's calibration as the eyes' fit receives it, and the
/// (pose, eye) of every image.
#[derive(Clone, Debug, PartialEq)]
pub struct EyesDraw {
    /// The simulated head and board.
    pub truth: EyesTruth,
    /// The neck's calibration (its error drawn with its sigma).
    pub prior: EyesPrior,
    /// Every image's encoders and eye, both eyes at each designed pose.
    pub at: Vec<(HeadAngles, Eye)>,
}

/// Draws run `index`'s truth and prior from `rng` (random eye and neck offsets, the board
/// jittered, the mountings when `config.mount`).
pub fn eyes_draw(setup: &EyesSetup, config: &EyesExperimentConfig, rng: &mut Rng) -> EyesDraw {
    let rig = &setup.rig;
    let mut truth = nominal(rig, config);
    let s = config.offset_spread;
    for k in 0..3 {
        truth.offsets[k] = rng.uniform(-s, s);
        truth.neck[k] = rng.uniform(-s, s);
    }
    let w = Vector3::new(rng.gaussian(0.03), rng.gaussian(0.03), rng.gaussian(0.03));
    let dt = Vector3::new(rng.gaussian(0.02), rng.gaussian(0.02), rng.gaussian(0.02));
    truth.board = Pose {
        rotation: Rotation3::new(w).into_inner() * truth.board.rotation,
        translation: truth.board.translation + dt,
    };
    if config.mount {
        truth.mounts = std::array::from_fn(|_| (rng.gaussian(0.5 * DEG), rng.gaussian(0.5 * DEG)));
    }
    let prior = EyesPrior {
        neck_offsets: std::array::from_fn(|k| truth.neck[k] + rng.gaussian(config.neck_sigma)),
        neck_sigma: [config.neck_sigma; 3],
        pixel_sigma: config.pixel_sigma,
    };
    let at = setup
        .poses
        .iter()
        .flat_map(|q| [(*q, Eye::Left), (*q, Eye::Right)])
        .collect();
    EyesDraw { truth, prior, at }
}

/// The Cramér-Rao bound's variance of each offset for images at `at` under `draw`'s truth,
/// with `pixel_sigma` as the corners' noise; NaN when the images do not determine them.
pub fn eyes_bound(
    rig: &Rig,
    layout: Layout,
    draw: &EyesDraw,
    at: &[(HeadAngles, Eye)],
    pixel_sigma: f64,
) -> [f64; 3] {
    let prior = EyesPrior {
        pixel_sigma,
        ..draw.prior
    };
    eyes_fisher(rig, layout, &draw.truth.parameters(layout), at, &prior)
        .and_then(|h| offsets_covariance(&h, layout).ok())
        .map_or([f64::NAN; 3], |c| [c[(0, 0)], c[(1, 1)], c[(2, 2)]])
}

/// Run `index` of the experiment.
pub fn eyes_run(setup: &EyesSetup, config: &EyesExperimentConfig, index: u64) -> EyesRun {
    let mut rng = Rng::derive(config.seed, index);
    let rig = &setup.rig;
    let draw = eyes_draw(setup, config, &mut rng);
    let layout = Layout {
        mount: config.mount,
    };
    let bound = eyes_bound(rig, layout, &draw, &draw.at, config.pixel_sigma);
    let error = simulate_views(rig, &draw.truth, &draw.at, config.pixel_sigma, &mut rng).and_then(
        |views| {
            let options = EyesOptions {
                mount: config.mount,
                ..EyesOptions::default()
            };
            let e = estimate_eyes(rig, &views, &draw.prior, &options).ok()?;
            Some(std::array::from_fn(|k| {
                e.offsets[k] - draw.truth.offsets[k]
            }))
        },
    );
    EyesRun { error, bound }
}

/// What the runs add up to, per offset (tilt, version, vergence).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyesSummary {
    /// Runs.
    pub runs: usize,
    /// Runs without an estimate.
    pub failures: usize,
    /// Root-mean-square error over the successful runs (rad).
    pub rmse: [f64; 3],
    /// Square root of the mean bound variance (rad).
    pub bound: [f64; 3],
    /// Largest absolute error (rad).
    pub max_error: [f64; 3],
}

/// Sums runs up.
pub fn summarise(runs: &[EyesRun]) -> EyesSummary {
    let ok: Vec<[f64; 3]> = runs.iter().filter_map(|r| r.error).collect();
    let n = ok.len().max(1) as f64;
    EyesSummary {
        runs: runs.len(),
        failures: runs.len() - ok.len(),
        rmse: std::array::from_fn(|k| (ok.iter().map(|e| e[k] * e[k]).sum::<f64>() / n).sqrt()),
        bound: std::array::from_fn(|k| {
            (runs.iter().map(|r| r.bound[k]).sum::<f64>() / runs.len().max(1) as f64).sqrt()
        }),
        max_error: std::array::from_fn(|k| ok.iter().map(|e| e[k].abs()).fold(0.0, f64::max)),
    }
}
