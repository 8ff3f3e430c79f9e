//! The simulated head: true offsets, the body's azimuth, the paper's noise (or an
//! accelerometer's), joint limits and encoder quantisation, on a seeded RNG. It is the
//! offline demo's robot, the bridge's `sim` link and the test harness, and [`run`] drives a
//! [`Calibration`] against it on virtual time.

use crate::procedure::{VirtualRobot, drive};
use crate::rng::Rng;
use crate::{
    Calibration, CalibrationReport, Event, HeadModel, ImuKind, ImuReading, JointLimits, Joints,
    LimitError, NoiseModel, Observation,
};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// What the simulated robot is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SimConfig {
    pub head: HeadModel,
    /// The true start-up offsets: true angle = encoder + offset.
    pub offsets: Joints,
    /// The body's azimuth (`GR0 = ROTz(psi)`).
    pub psi: f64,
    pub imu: ImuKind,
    pub noise: NoiseModel,
    /// Encoder tick (radians); 0 for ideal encoders. iCub neck: about 0.087 degrees.
    pub encoder_resolution: f64,
    /// Limits on encoder displacement the simulated controller enforces.
    pub limits: JointLimits,
    pub seed: u64,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            head: HeadModel::icub(),
            offsets: Joints::new(PI / 6.0, PI / 12.0, 0.2),
            psi: 0.7,
            imu: ImuKind::Orientation,
            noise: NoiseModel::paper(),
            encoder_resolution: 0.0,
            limits: JointLimits::paper(),
            seed: 1,
        }
    }
}

impl SimConfig {
    /// The paper's trial: tilt and swing offsets given, pan uniform in [-π/6, π/6], psi
    /// uniform in [-π, π), drawn from `rng`.
    pub fn paper_trial(tilt: f64, swing: f64, rng: &mut Rng) -> Self {
        SimConfig {
            offsets: Joints::new(tilt, swing, rng.uniform(-PI / 6.0, PI / 6.0)),
            psi: rng.uniform(-PI, PI),
            seed: rng.next_u64(),
            ..SimConfig::default()
        }
    }

    /// Random offsets uniform within ±`half` on every joint and a random azimuth.
    pub fn random(seed: u64, half: f64) -> Self {
        let mut rng = Rng::new(seed);
        SimConfig {
            offsets: Joints::new(
                rng.uniform(-half, half),
                rng.uniform(-half, half),
                rng.uniform(-half, half),
            ),
            psi: rng.uniform(-PI, PI),
            seed: rng.next_u64(),
            ..SimConfig::default()
        }
    }
}

/// A simulated head at rest at some encoder displacement. Moves are instantaneous here;
/// the bridge's real-time link adds trajectories and settling.
#[derive(Clone, Debug)]
pub struct SimulatedHead {
    config: SimConfig,
    rng: Rng,
    encoders: Joints,
}

impl SimulatedHead {
    pub fn new(config: SimConfig) -> Self {
        SimulatedHead {
            rng: Rng::new(config.seed),
            config,
            encoders: Joints::ZERO,
        }
    }

    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The ground truth the calibration should find.
    pub fn true_offsets(&self) -> Joints {
        self.config.offsets
    }

    /// The true joint angles now.
    pub fn true_angles(&self) -> Joints {
        self.encoders + self.config.offsets
    }

    /// What the encoders read (quantised).
    pub fn encoders(&self) -> Joints {
        let res = self.config.encoder_resolution;
        if res > 0.0 {
            self.encoders.map(|v| (v / res).round() * res)
        } else {
            self.encoders
        }
    }

    /// Moves instantly to `target`, refused outside the limits.
    pub fn move_to(&mut self, target: Joints) -> Result<Joints, LimitError> {
        self.config.limits.check(target)?;
        self.encoders = target;
        Ok(self.encoders())
    }

    /// Places the head at an encoder displacement without limit checks (tests, faults).
    pub fn set_encoders(&mut self, encoders: Joints) {
        self.encoders = encoders;
    }

    /// Restarts the IMU noise from `seed`; nothing else changes. The timed head gives each
    /// rest its own noise stream this way ([`crate::timed_head`]).
    pub fn reseed(&mut self, seed: u64) {
        self.rng = Rng::new(seed);
    }

    /// The noiseless reading at the current pose.
    pub fn ideal_reading(&self) -> ImuReading {
        let m = self
            .config
            .head
            .sensor_rotation(self.true_angles(), self.config.psi);
        match self.config.imu {
            ImuKind::Orientation => ImuReading::from_matrix(&m),
            ImuKind::Accelerometer => {
                let f: Vector3<f64> = m.row(2).transpose() * self.config.noise.gravity;
                ImuReading::SpecificForce {
                    force: [f.x, f.y, f.z],
                }
            }
        }
    }

    /// One noisy IMU sample with the encoders.
    pub fn sample(&mut self) -> Observation {
        let imu = match self.ideal_reading() {
            ImuReading::Orientation { .. } => {
                let m = self
                    .config
                    .head
                    .sensor_rotation(self.true_angles(), self.config.psi);
                ImuReading::from_matrix(&self.config.noise.corrupt_matrix(&m, &mut self.rng))
            }
            ImuReading::SpecificForce { force } => {
                let f = self
                    .config
                    .noise
                    .corrupt_force(&Vector3::from(force), &mut self.rng);
                ImuReading::SpecificForce {
                    force: [f.x, f.y, f.z],
                }
            }
        };
        Observation {
            encoders: self.encoders(),
            imu,
        }
    }
}

/// Virtual robot time: how long moves, settling and samples take.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimTiming {
    /// Joint speed (rad/s), all joints together.
    pub speed: f64,
    /// Settling time after a move (s).
    pub settle: f64,
    /// IMU sample period (s): 100 Hz.
    pub sample_period: f64,
}

impl Default for SimTiming {
    fn default() -> Self {
        SimTiming {
            speed: 0.5,
            settle: 0.3,
            sample_period: 0.01,
        }
    }
}

/// The simulated head on virtual time.
struct Timed<'a> {
    head: &'a mut SimulatedHead,
    timing: &'a SimTiming,
}

impl VirtualRobot for Timed<'_> {
    fn move_to(&mut self, target: Joints) -> Result<(Joints, f64), String> {
        let from = self.head.encoders();
        // A refused target leaves the head where it is (the procedure then sees it).
        let reached = self.head.move_to(target).unwrap_or(from);
        Ok((
            reached,
            (reached - from).max_abs() / self.timing.speed + self.timing.settle,
        ))
    }

    fn sample(&mut self) -> Result<(Observation, f64), String> {
        Ok((self.head.sample(), self.timing.sample_period))
    }
}

/// Drives `calibration` against `head` on virtual time until it finishes, calling
/// `on_event` for every event. Returns the final report.
pub fn run_with(
    calibration: &mut Calibration,
    head: &mut SimulatedHead,
    timing: &SimTiming,
    on_event: impl FnMut(&Event),
) -> CalibrationReport {
    drive(calibration, &mut Timed { head, timing }, on_event).report
}

/// Drives `calibration` against `head` to the end with the default timing.
pub fn run(calibration: &mut Calibration, head: &mut SimulatedHead) -> CalibrationReport {
    run_with(calibration, head, &SimTiming::default(), |_| {})
}
