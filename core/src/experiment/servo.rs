//! Calibrations on the servo-level head ([`crate::servo`]): issue 18's cases (a stiff or a
//! soft servo, with or without the IMU's error sources) on the realistic iCub head with a
//! BNO055-class accelerometer, run as an owner would (the robot's configuration, the
//! automatic model), with the outcome against the truth.

use super::realistic::{RealisticConfig, RealisticMethod};
use super::wrap_angle;
use crate::extended::ErrorSources;
use crate::presets::ImuPreset;
use crate::procedure::StillnessConfig;
use crate::protocol::RobotDescription;
use crate::rng::Rng;
use crate::servo::{self, ENCODER_TICK, ServoHead, ServoPreset};
use crate::{Calibration, CalibrationReport, Joints, Method, MethodConfig, SimConfig, Verdict};
use serde::{Deserialize, Serialize};

/// One case: the servos, and whether the IMU has its error sources.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ServoCase {
    /// The servos' preset.
    pub servo: ServoPreset,
    /// The IMU's misalignment, bias and scale, drawn within the BNO055 preset's spreads
    /// (or, with `fixed`, 1° about x and 0.05 m/s² on every axis).
    pub sources: bool,
}

/// How the robot is driven: the old way (sample `settle_s` after "done") or with the
/// stillness gate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Driving {
    /// Wait this long after "done", then sample (no gate).
    FixedSettle(f64),
    /// The stillness gate decides (no fixed wait).
    Gate,
}

/// The realistic head, BNO055, automatic (recommended) model configuration of `method`:
/// what `MethodConfig::for_robot` with the preset gives, and as `driving` says.
pub fn case_config(method: Method, model_auto: bool, driving: Driving) -> MethodConfig {
    let realistic = RealisticConfig::default();
    let which = if model_auto {
        RealisticMethod::Extended
    } else {
        RealisticMethod::Paper
    };
    let mut config = realistic.method_config(which);
    config.samples_per_pose = 50;
    config.target_sigma = 0.03f64.to_radians();
    config.max_moves = 12;
    config.encoder_tick = ENCODER_TICK;
    if method == Method::BroydenSafe {
        config.max_moves = 16;
    }
    match driving {
        Driving::FixedSettle(s) => config.timing.settle_s = s,
        Driving::Gate => {
            config.timing.settle_s = 0.0;
            config.stillness = StillnessConfig::on();
        }
    }
    config
}

/// Trial `seed`'s head: offsets within 10°, a random azimuth, the case's error sources, the
/// iCub's 12-bit encoders.
pub fn case_head(case: ServoCase, seed: u64) -> SimConfig {
    let realistic = RealisticConfig {
        seed,
        ..RealisticConfig::default()
    };
    let mut head = realistic.trial_head(0);
    head.encoder_resolution = ENCODER_TICK;
    head.seed = Rng::derive(seed, 77).next_u64();
    if !case.sources {
        head.sources = ErrorSources::NONE;
    }
    head
}

/// The servo head's robot as a bridge describes it: the realistic iCub head (its limits
/// and 10°/s), a BNO055 at its rate, the iCub's 12-bit encoders.
pub fn servo_robot() -> RobotDescription {
    let rh = super::realistic::realistic_head();
    let spec = ImuPreset::Bno055.spec();
    RobotDescription {
        name: "servo-level iCub head".into(),
        link: "sim".into(),
        head: rh.head,
        limits: rh.limits(),
        speed_limit: rh.timing.speed,
        imu: spec.kind,
        imu_rate_hz: spec.rate_hz,
        encoder_resolution: ENCODER_TICK,
        noise: spec.noise,
        joint_names: Joints::NAMES.map(String::from),
        max_offset: rh.max_offset,
        target_sigma: None,
    }
}

/// The default run's configuration on the servo head, as an owner gets it:
/// [`MethodConfig::for_robot`] of [`servo_robot`] with its IMU preset (the automatic model),
/// the stillness gate on and the time-optimal design toward a third of the tick; the
/// driver waits the configuration's `timing.settle_s` after "done" (the bridge's 0.3 s).
pub fn robot_config(samples_per_pose: usize) -> MethodConfig {
    MethodConfig::for_robot(&servo_robot(), samples_per_pose).with_preset(Some(ImuPreset::Bno055))
}

/// A run's outcome against the truth.
#[derive(Clone, Debug, PartialEq)]
pub struct ServoOutcome {
    /// The final report.
    pub report: CalibrationReport,
    /// Estimate minus truth (pan wrapped), if there is an estimate.
    pub error: Option<Joints>,
    /// The largest of |error| / sigma over the joints, if both exist.
    pub sigma_ratio: Option<f64>,
}

impl ServoOutcome {
    /// Whether the run said "converged".
    pub fn converged(&self) -> bool {
        self.report.verdict.is_success()
    }
}

/// Runs `method` with `config` on the head `head` with servos `servo`, driven as `config`
/// says (its `timing.settle_s` waited after every "done").
pub fn run_servo(
    method: Method,
    config: &MethodConfig,
    head: SimConfig,
    servo: ServoPreset,
) -> ServoOutcome {
    let truth = head.offsets;
    let mut h = ServoHead::new(head, servo.params(), config.timing.sample_rate_hz);
    let mut calibration = Calibration::new(method, config.clone());
    let report = servo::run_with(
        &mut calibration,
        &mut h,
        config.timing.speed,
        config.timing.settle_s,
        |_| {},
    );
    let error = report.offsets.map(|o| {
        let e = o - truth;
        Joints::new(e.tilt, e.swing, wrap_angle(e.pan))
    });
    let sigma_ratio = match (error, report.sigma) {
        (Some(e), Some(s)) => Some(
            (0..3)
                .map(|i| e.get(i).abs() / s.get(i).max(1e-12))
                .fold(0.0, f64::max),
        ),
        _ => None,
    };
    ServoOutcome {
        report,
        error,
        sigma_ratio,
    }
}

/// The BNO055 preset's noise (what every case's IMU has).
pub fn case_noise() -> crate::NoiseModel {
    ImuPreset::Bno055.spec().noise
}

/// Whether a verdict is an honest one for an outcome: converged only within `limit` sigma.
pub fn honest(outcome: &ServoOutcome, limit: f64) -> bool {
    match outcome.report.verdict {
        Verdict::Converged { .. } => outcome.sigma_ratio.is_some_and(|r| r <= limit),
        _ => true,
    }
}
