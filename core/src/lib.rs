#![warn(missing_docs)]
#![doc = include_str!("../README.md")]
//!
//! Vestibular calibration of a three-joint robot neck (Santos & Bernardino, "Vestibular
//! Calibration of a Humanoid Robot's Head"): find the joints' unknown start-up offsets from
//! the inertial sensor on the head, and say how sure we are.
//!
//! The crate has no I/O, no clock, no threads and no OS randomness. Time and measurements
//! come in as arguments; randomness comes only from the simulator's seeded [`rng::Rng`]. The
//! same code runs natively, in wasm, against the simulator and against a real robot.
//!
//! ## Conventions (stated once, used everywhere)
//! - **Units**: angles in radians, time in seconds, specific force in m/s².
//! - **Joints**: in chain order `[tilt, swing, pan]` (iCub: neck pitch, roll, yaw), as a
//!   [`Joints`] value. The joint axes are configuration ([`HeadModel::axes`], any unit
//!   vectors, e.g. from a URDF); the default is the paper's `0R3 = ROTy(tilt) · ROTx(swing)
//!   · ROTz(pan)`.
//! - **Rotations**: `ROTa(θ)` is the right-handed (counter-clockwise seen from +a) rotation
//!   about axis a; matrices map vectors of the child frame into the parent frame, so
//!   `aRb · v_b = v_a`, and chains compose to the right.
//! - **Frames**: `{G}` earth (X north, Y west, Z up); `{0}` body (Z up, rotated about the
//!   vertical by the unknown azimuth `psi`: `GR0 = ROTz(psi)`); `{B}` the base link the
//!   neck sits on, `0RB` ([`HeadModel::base`], identity in the paper; a URDF's `chest`
//!   is turned so that its +y is up); `{3}` head, after the pan joint, equal to `{B}` at
//!   zero; `{S}` the IMU, mounted by `3RS` ([`HeadModel::mount`], paper's iCub `ROTz(pi)`).
//!   The IMU reports `GRS = GR0 · 0R3(q) · 3RS` (paper eq. 4), `0R3 = 0RB · ROT(a1, tilt)
//!   · ROT(a2, swing) · ROT(a3, pan)`.
//! - **Gravity**: row 3 of `GRS` is the *up* direction written in the sensor frame. An
//!   accelerometer at rest measures the specific force `+g·up`, so its normalised reading is
//!   the same row. The head is upright exactly when that row is what it is at zero,
//!   `3RSᵀ · 0RBᵀ · z` (row 3 of `3RS` for a level base).
//! - **Offsets**: encoders read the displacement `e` from the power-up pose. The true joint
//!   angle is `q = e + theta0`, where `theta0` (the power-up angle) is the unknown that
//!   calibration finds. The zero pose is therefore the encoder displacement `e = -theta0`.
//! - **Joint limits** ([`JointLimits`]) bound the *commanded encoder displacement*, the only
//!   thing known before calibration.
//! - **Noise**: the paper's model is zero-mean Gaussian noise of variance 0.0034 on every
//!   entry of the reported matrix, independent between samples ([`NoiseModel`]).
//!
//! ## Map of the crate
//! - [`kinematics`]: the chain, the IMU model and its analytic Jacobians.
//! - [`urdf`]: the chain read from a robot's URDF (base link, three joints, IMU link).
//! - [`imu`]: readings, their validation and averaging of K samples per pose.
//! - [`estimate`]: the model-based estimator (Levenberg-Marquardt), the Cramér-Rao bound,
//!   the paper's pan equations and pose design.
//! - [`extended`]: the error sources of a real head beyond the offsets (IMU misalignment,
//!   accelerometer bias and scale, the chest's tilt as an input), their estimate, the
//!   identifiability report, and pose design for the head's zero (time-optimal too).
//! - [`timing`]: robot time per pose (moves, settling, samples), the cost of a calibration.
//! - [`presets`]: real IMUs' noise, error-source spreads and rates, with their sources.
//! - [`methods`]: the four calibration methods as planners.
//! - [`procedure`]: the sans-IO state machine that every method runs in ([`Calibration`]).
//! - [`sim`]: the simulated head, also the test harness.
//! - [`servo`]: the simulated head at the level of its servos (sag, creep, ringing, "done"
//!   at the reference's end, an accelerometer that sees the motion, a gyroscope).
//! - [`timed_head`]: the simulated head on a clock (motion, settling, the IMU at its rate):
//!   the bridge's `sim` link and the console's offline robot.
//! - [`experiment`]: the paper's Monte Carlo experiment, basin maps, and the realistic
//!   experiment (an iCub head with a real IMU's error sources).
//! - [`protocol`]: the bridge's wire messages (plain serde types, no I/O).
//! - [`export`]: the result written into a robot's own configuration (the iCub's
//!   `head-calib.xml` `calibrationDelta`), text in, text out, with a diff.

pub mod estimate;
pub mod experiment;
pub mod export;
pub mod extended;
pub mod eyes;
pub mod imu;
pub mod joints;
pub mod kinematics;
pub mod methods;
pub mod presets;
pub mod procedure;
pub mod protocol;
pub mod rng;
pub mod servo;
pub mod sim;
pub mod timed_head;
pub mod timing;
pub mod urdf;

pub use estimate::{Estimate, EstimateError, NoiseModel};
pub use imu::{ImuError, ImuKind, ImuReading, PoseMeasurement, Validation};
pub use joints::{JointLimits, Joints, LimitError, ParseJointsError};
pub use kinematics::{Axis, ChainShapeError, HeadModel, JointAxis};
pub use methods::{Method, MethodConfig};
pub use procedure::{
    Calibration, CalibrationReport, ChainCheckConfig, ChainCheckReport, Command, Event,
    IterationEvent, Observation, ObservationError, Verdict,
};
pub use sim::{SimConfig, SimTiming, SimulatedHead};
pub use timed_head::{HeadTiming, TimedHead};
