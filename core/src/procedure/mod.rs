//! The calibration procedure as a sans-IO state machine, in the style of `quinn-proto`.
//!
//! A [`Calibration`] never touches a robot or a clock. Its driver (the bridge, the console,
//! a test on virtual time) loops:
//!
//! 1. `poll_command()` until `None`, carrying out each [`Command`]:
//!    - [`Command::MoveTo`]: move the joints to the encoder displacement, wait until settled,
//!      then call `handle_motion_done(now, encoders)` with the encoders actually reached;
//!    - [`Command::Sample`]: feed that many IMU samples to `handle_observation(now, obs)`
//!      (a refused sample is not counted: the procedure asks for it again in a later
//!      command, and says so once per pose); a pose that needs more than
//!      [`MAX_SAMPLES_PER_COMMAND`] gets another command once those are fed;
//!    - [`Command::Stop`]: stop all motion at once.
//!
//!    With [`StillnessConfig::enabled`], the samples after a move first show that the head
//!    is still (the stillness gate: gyroscope samples from `handle_gyro(now, rate)` help);
//!    the pose's samples follow.
//! 2. `poll_event()` until `None`, showing each [`Event`] (one [`IterationEvent`] per pose).
//! 3. While waiting, `poll_timeout()` says when to call `handle_timeout(now)`, which reports a
//!    stalled IMU stream or a move that never finishes.
//!
//! A move's end whose encoders are refused ends the run (a warning, then its stop and a
//! failed verdict). `now` is the robot's clock: [`LinkDriver`] is the one driver over a
//! link (the bridge's client and the console run it), stamping each input with the robot's
//! time from its reply, as a recording keeps it.
//!
//! With [`ChainCheckConfig::enabled`], the first poses are the chain check's (small moves
//! of each joint, see [`ChainCheckConfig`]): it ends with [`Event::ChainCheck`] and its
//! verdict; a mismatch finishes the run with [`Verdict::Failed`] before the method moves the
//! head, a pass moves back to the start pose, where the method's first pose is sampled.
//!
//! `abort()` may be called at any time: the next command is `Stop` and the procedure ends
//! with [`Verdict::Aborted`]. When [`Calibration::is_finished`], [`Calibration::report`]
//! holds the [`CalibrationReport`]. Stepping one iteration at a time is driving until the
//! next [`Event::Iteration`].

mod check;
mod determinacy;
mod drive;
mod link;
mod machine;
mod report;
mod stillness;

pub use check::{ChainCheckConfig, ChainCheckReport, Finding, JointFinding};
pub use determinacy::{
    Joint, UNDETERMINED_SIGMA, UndeterminedJoint, determined_part, uncertainty_withheld,
};
pub use drive::{DriveStop, Driven, VirtualRobot, drive};
pub use link::{LinkDriver, LinkReply, LinkRequest, LinkStop, STALLED_RETRIES};
pub use machine::{Calibration, MAX_SAMPLES_PER_COMMAND};
pub use report::{CalibrationReport, IterationEvent, SensorEntries};
pub use stillness::{StillnessConfig, still_from};

use crate::{ImuError, ImuReading, Joints};
use serde::{Deserialize, Serialize};

/// What the driver must do next.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Command {
    /// Move to this encoder displacement (radians), settle, then `handle_motion_done`.
    MoveTo {
        /// The encoder displacement to reach (radians), inside the configured limits.
        target: Joints,
    },
    /// Take `count` IMU samples at the current pose and feed each to `handle_observation`.
    Sample {
        /// How many samples (1 to [`MAX_SAMPLES_PER_COMMAND`]).
        count: usize,
    },
    /// Stop all motion now.
    Stop,
}

/// One IMU sample with the encoders read at the same time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// The encoders when the sample was taken (encoder displacement, radians).
    pub encoders: Joints,
    /// The IMU's sample.
    pub imu: ImuReading,
}

/// Why an input was not taken. The procedure's state is unchanged by a refused input.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ObservationError {
    /// The sample failed validation (bad data from the robot).
    #[error("sample refused: {0}")]
    Invalid(#[from] ImuError),
    /// No samples are wanted now (the driver's bug, or a late sample): it was dropped.
    #[error("no samples are wanted now")]
    NotSampling,
    /// No motion was commanded (the driver's bug).
    #[error("no motion is in progress")]
    NotMoving,
    /// The procedure has ended.
    #[error("the calibration has finished")]
    Finished,
}

/// How a calibration stands, with its reason in words.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Verdict {
    /// Still running.
    Running {
        /// What the procedure is doing, in words ("probe pose 3 of 10").
        reason: String,
    },
    /// Finished, and the data agree with the result (upright at the noise floor).
    Converged {
        /// Why the result is trusted, in words.
        reason: String,
    },
    /// Finished, but the model fitted cannot explain the head: the fit's residuals are far
    /// above the noise (an IMU error source it lacks, a servo that moved), or the robot's IMU
    /// preset needs the extended model and the method fitted the paper's three offsets only.
    /// The result cannot be trusted; the reason says why, and what model the IMU needs.
    Misfit {
        /// Why the result cannot be trusted, in words.
        reason: String,
        /// The fit's chi-square per degree of freedom (about 1 for a fit the model explains;
        /// NaN where the method has no fit).
        fit_ratio: f64,
        /// Whether the robot's IMU preset needs the extended model and the method fitted the
        /// paper's three offsets only.
        needs_extended: bool,
    },
    /// Finished, but the result cannot be trusted; the reason says why.
    NotConverged {
        /// Why the result cannot be trusted, in words.
        reason: String,
    },
    /// Stopped by `abort()`.
    Aborted,
    /// Stopped: no result could be produced; the reason says why.
    Failed {
        /// Why no result could be produced, in words.
        reason: String,
    },
}

impl Verdict {
    /// A running verdict with its reason.
    pub fn running(reason: impl Into<String>) -> Self {
        Verdict::Running {
            reason: reason.into(),
        }
    }

    /// Whether the calibration has finished (any verdict but [`Verdict::Running`]).
    pub fn is_final(&self) -> bool {
        !matches!(self, Verdict::Running { .. })
    }

    /// Whether it finished with a result the data agree with ([`Verdict::Converged`]).
    pub fn is_success(&self) -> bool {
        matches!(self, Verdict::Converged { .. })
    }

    /// The reason in words.
    pub fn reason(&self) -> &str {
        match self {
            Verdict::Running { reason }
            | Verdict::Converged { reason }
            | Verdict::NotConverged { reason }
            | Verdict::Misfit { reason, .. }
            | Verdict::Failed { reason } => reason,
            Verdict::Aborted => "aborted",
        }
    }
}

/// Something the driver should show.
// One event per pose: boxing the iteration would only add an allocation.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Event {
    /// A pose was measured and the method decided what to do next.
    Iteration(IterationEvent),
    /// Something noteworthy that does not stop the procedure (e.g. a motor stopped short).
    Warning {
        /// What happened, in words.
        message: String,
    },
    /// No progress: the IMU stream or a move has stalled since `since` (driver's clock).
    Stalled {
        /// What the procedure waits for, in words ("IMU samples (3 of 10 received at this
        /// pose)", "the move to … to finish").
        waiting_for: String,
        /// When it last made progress (seconds, the driver's clock).
        since: f64,
    },
    /// The chain check before the method: a probe move (`passed` none), or its verdict.
    ChainCheck {
        /// The probe move, or the verdict, in words.
        message: String,
        /// `None` for a probe move; the verdict: whether the chain matches the model.
        passed: Option<bool>,
    },
    /// The procedure ended.
    Finished(Box<CalibrationReport>),
}
