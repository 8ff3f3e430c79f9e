//! The simulated head: true offsets, the body's azimuth, the paper's noise (or an
//! accelerometer's), joint limits and encoder quantisation, on a seeded RNG; and a real
//! head's error sources: the IMU's misalignment on the head, the accelerometer's bias and
//! scale, the chest's tilt, and the wobble after a move that biases readings taken before the
//! head settles. It is the offline demo's robot, the bridge's `sim` link and the test
//! harness, and [`run`] drives a [`Calibration`] against it on virtual time.

use crate::extended::{ChestTilt, ErrorSources};
use crate::kinematics::{Axis, rot};
use crate::procedure::{VirtualRobot, drive};
use crate::rng::Rng;
use crate::timing::MotionTiming;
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
    /// The chain: the joint axes, the IMU's mount `3RS` and the base `0RB`.
    pub head: HeadModel,
    /// The true start-up offsets: true angle = encoder + offset.
    pub offsets: Joints,
    /// The body's azimuth (`GR0 = ROTz(psi)`).
    pub psi: f64,
    /// What the simulated IMU reports.
    pub imu: ImuKind,
    /// The IMU noise drawn on every sample.
    pub noise: NoiseModel,
    /// Encoder tick (radians); 0 for ideal encoders. iCub neck: about 0.087 degrees.
    pub encoder_resolution: f64,
    /// Limits on encoder displacement the simulated controller enforces.
    pub limits: JointLimits,
    /// The seed of the head's noise (the same seed, the same samples).
    pub seed: u64,
    /// The IMU's error sources: misalignment after the nominal mount, and (accelerometer
    /// only) bias and scale. None by default.
    pub sources: ErrorSources,
    /// The chest's tilt from level. Level by default.
    pub chest: ChestTilt,
    /// The head's wobble after a move. None by default (readings are exact once moved).
    pub settling: Settling,
}

/// The head's wobble after a move: the joints overshoot by `overshoot` times the move and
/// the oscillation dies out over `duration_s`. Readings taken before then are biased, so a
/// driver must wait at least `duration_s` after each move (the settle time has a cost and a
/// reason).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settling {
    /// Peak overshoot as a fraction of the move (the bridge's `sim` link uses 0.02).
    pub overshoot: f64,
    /// Time until the head is at rest (s).
    pub duration_s: f64,
}

impl Settling {
    /// The joints' deviation `u` seconds after a move of `delta` ended: a decaying
    /// oscillation of three periods, exactly zero from `duration_s` on.
    pub fn deviation(&self, delta: Joints, u: f64) -> Joints {
        if self.overshoot == 0.0 || self.duration_s <= 0.0 || !(0.0..self.duration_s).contains(&u) {
            return Joints::ZERO;
        }
        let t = u / self.duration_s;
        let decay = (-5.0 * t).exp() * (1.0 - t);
        let wobble = (t * 3.0 * std::f64::consts::TAU).cos();
        delta * (self.overshoot * decay * wobble)
    }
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
            sources: ErrorSources::NONE,
            chest: ChestTilt::LEVEL,
            settling: Settling::default(),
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

/// The IMU's misalignment after the nominal mount, `M = ROTz(z) · ROTx(x) · ROTy(y)`.
pub(crate) fn misalignment_matrix(sources: &ErrorSources) -> nalgebra::Matrix3<f64> {
    let [mx, my, mz] = sources.mount;
    rot(Axis::Z, mz) * rot(Axis::X, mx) * rot(Axis::Y, my)
}

/// The chest's tilt from level, `C = ROTx(roll) · ROTy(pitch)`.
pub(crate) fn chest_matrix(chest: &ChestTilt) -> nalgebra::Matrix3<f64> {
    rot(Axis::X, chest.roll) * rot(Axis::Y, chest.pitch)
}

/// A simulated head at rest at some encoder displacement. Moves are instantaneous here;
/// the bridge's real-time link adds trajectories and settling.
#[derive(Clone, Debug)]
pub struct SimulatedHead {
    config: SimConfig,
    rng: Rng,
    encoders: Joints,
    /// The last move, and the time since it ended (for the settling wobble).
    last_move: Joints,
    since_move: f64,
}

impl SimulatedHead {
    /// A head at the encoder zero (the power-up pose: true angles = the offsets), at rest.
    pub fn new(config: SimConfig) -> Self {
        SimulatedHead {
            rng: Rng::new(config.seed),
            config,
            encoders: Joints::ZERO,
            last_move: Joints::ZERO,
            since_move: f64::INFINITY,
        }
    }

    /// What the head is.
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

    /// Moves instantly to `target`, refused outside the limits. The head then wobbles as
    /// [`SimConfig::settling`] says until [`SimulatedHead::advance`] has passed its duration.
    pub fn move_to(&mut self, target: Joints) -> Result<Joints, LimitError> {
        self.config.limits.check(target)?;
        self.last_move = target - self.encoders;
        self.since_move = 0.0;
        self.encoders = target;
        Ok(self.encoders())
    }

    /// Places the head at an encoder displacement without limit checks (tests, faults); it
    /// is at rest there.
    pub fn set_encoders(&mut self, encoders: Joints) {
        self.encoders = encoders;
        self.since_move = f64::INFINITY;
    }

    /// Restarts the IMU noise from `seed`; nothing else changes. The timed head gives each
    /// rest its own noise stream this way ([`crate::timed_head`]).
    pub fn reseed(&mut self, seed: u64) {
        self.rng = Rng::new(seed);
    }

    /// Lets `seconds` of robot time pass (the settling wobble dies out).
    pub fn advance(&mut self, seconds: f64) {
        self.since_move += seconds.max(0.0);
    }

    /// The true joint angles now, the settling wobble included.
    fn current_angles(&self) -> Joints {
        self.true_angles()
            + self
                .config
                .settling
                .deviation(self.last_move, self.since_move)
    }

    /// `GRS` as the IMU would report it without noise: `ROTz(psi) · C · 0R3 · 3RS · M`,
    /// with the chest's tilt `C = ROTx(roll) · ROTy(pitch)` and the misalignment
    /// `M = ROTz(z) · ROTx(x) · ROTy(y)`.
    fn true_sensor_rotation(&self) -> nalgebra::Matrix3<f64> {
        let c = &self.config;
        rot(Axis::Z, c.psi)
            * chest_matrix(&c.chest)
            * c.head.body_sensor_rotation(self.current_angles())
            * misalignment_matrix(&c.sources)
    }

    /// The noiseless reading at the current pose (for an accelerometer: bias and scale
    /// applied, `(1 + scale) · g · up + bias` per axis).
    pub fn ideal_reading(&self) -> ImuReading {
        let m = self.true_sensor_rotation();
        match self.config.imu {
            ImuKind::Orientation => ImuReading::from_matrix(&m),
            ImuKind::Accelerometer => {
                let s = &self.config.sources;
                let up: Vector3<f64> = m.row(2).transpose();
                let f = Vector3::from_fn(|k, _| {
                    (1.0 + s.scale[k]) * self.config.noise.gravity * up[k] + s.bias[k]
                });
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
                let m = self.true_sensor_rotation();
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
    /// Joint acceleration (rad/s²) of a trapezoidal speed profile; 0: the speed is reached
    /// at once.
    #[serde(default)]
    pub acceleration: f64,
}

impl Default for SimTiming {
    fn default() -> Self {
        SimTiming {
            speed: 0.5,
            settle: 0.3,
            sample_period: 0.01,
            acceleration: 0.0,
        }
    }
}

impl SimTiming {
    /// The same timing as a cost model for pose design.
    pub fn motion(&self) -> MotionTiming {
        MotionTiming {
            speed: Joints::splat(self.speed),
            acceleration: (self.acceleration > 0.0).then(|| Joints::splat(self.acceleration)),
            settle_s: self.settle,
            sample_rate_hz: 1.0 / self.sample_period,
        }
    }

    /// The timing a cost model describes (its slowest joint's speed and acceleration).
    pub fn from_motion(m: &MotionTiming) -> Self {
        let min = |j: Joints| j.to_array().into_iter().fold(f64::INFINITY, f64::min);
        SimTiming {
            speed: min(m.speed),
            settle: m.settle_s,
            sample_period: 1.0 / m.sample_rate_hz,
            acceleration: m.acceleration.map_or(0.0, min),
        }
    }
}

/// The simulated head on virtual time.
struct Timed<'a> {
    head: &'a mut SimulatedHead,
    timing: &'a SimTiming,
}

impl VirtualRobot for Timed<'_> {
    /// The simulated head always goes on.
    type Error = std::convert::Infallible;

    fn move_to(&mut self, target: Joints) -> Result<(Joints, f64), Self::Error> {
        let from = self.head.encoders();
        // A refused target leaves the head where it is (the procedure then sees it).
        let reached = self.head.move_to(target).unwrap_or(from);
        // The driver waits the settle time before it samples: the wobble dies out meanwhile.
        self.head.advance(self.timing.settle);
        let motion = self.timing.motion();
        Ok((
            reached,
            motion.move_seconds(from, reached) + self.timing.settle,
        ))
    }

    fn sample(&mut self) -> Result<(Observation, f64), Self::Error> {
        let obs = self.head.sample();
        self.head.advance(self.timing.sample_period);
        Ok((obs, self.timing.sample_period))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Method, MethodConfig};
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    fn settling_head() -> SimulatedHead {
        SimulatedHead::new(SimConfig {
            imu: ImuKind::Accelerometer,
            noise: NoiseModel::none(),
            settling: Settling {
                overshoot: 0.02,
                duration_s: 0.4,
            },
            ..SimConfig::default()
        })
    }

    #[test]
    fn readings_before_the_head_settles_are_biased_and_exact_after() {
        let mut head = settling_head();
        head.move_to(Joints::new(0.5, 0.0, 0.0)).unwrap();
        let early = head.ideal_reading().up();
        head.advance(0.4);
        let settled = head.ideal_reading().up();
        let truth = head.config().head.up_in_sensor(head.true_angles());
        assert!((settled - truth).norm() < 1e-15);
        // 2% of a 0.5 rad move: about 0.01 rad off right after the move.
        assert!((early - truth).norm() > 0.005, "{}", (early - truth).norm());
    }

    #[test]
    fn skipping_the_settle_time_biases_a_calibration() {
        let run_with_settle = |settle: f64| {
            let mut head = settling_head();
            let truth = head.true_offsets();
            let config = MethodConfig {
                imu: ImuKind::Accelerometer,
                ..MethodConfig::default()
            };
            let mut cal = Calibration::new(Method::Designed, config);
            let timing = SimTiming {
                settle,
                ..SimTiming::default()
            };
            let report = run_with(&mut cal, &mut head, &timing, |_| {});
            (report.offsets.unwrap() - truth).max_abs()
        };
        let settled = run_with_settle(0.4);
        let hurried = run_with_settle(0.0);
        assert!(settled < 1e-9, "{settled}");
        assert!(hurried > 1e-3, "{hurried}");
    }
}
