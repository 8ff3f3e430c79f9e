//! The console's states, in the words the page shows.

use headcal_core::Joints;
use headcal_core::protocol::InterruptedRun;
use serde::Serialize;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The simulated head inside the page.
    Offline,
    /// A robot behind `headcal serve`.
    Live,
}

/// Where the link to the robot stands; always on screen.
#[derive(Clone, Debug, PartialEq)]
pub enum Connection {
    Disconnected,
    Connecting {
        attempt: u32,
    },
    Connected {
        session: String,
        controller: bool,
    },
    /// The socket is open; the bridge's hello has not come yet.
    Greeting {
        attempt: u32,
    },
    /// The link dropped; the client tries again at `retry_at` (page clock, seconds).
    Reconnecting {
        attempt: u32,
        retry_at: f64,
        reason: String,
    },
    /// Given up, or refused (bad token, wrong version): needs the technician.
    Failed {
        reason: String,
    },
}

impl Connection {
    pub fn is_connected(&self) -> bool {
        matches!(self, Connection::Connected { .. })
    }

    pub fn label(&self) -> String {
        match self {
            Connection::Disconnected => "not connected".into(),
            Connection::Connecting { attempt: 0 } => "connecting…".into(),
            Connection::Connecting { attempt } => format!("connecting (attempt {})…", attempt + 1),
            Connection::Greeting { .. } => "connected; waiting for the bridge's hello…".into(),
            Connection::Connected {
                session,
                controller: true,
            } => format!("connected · {session} · in control"),
            Connection::Connected {
                session,
                controller: false,
            } => format!("connected · {session} · observing only"),
            Connection::Reconnecting { reason, .. } => {
                format!("link lost ({reason}); reconnecting")
            }
            Connection::Failed { reason } => format!("failed: {reason}"),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunState {
    /// No calibration yet (or a new one may start).
    Idle,
    Running,
    /// Driving until the next iteration, then pausing.
    Stepping,
    Paused,
    Finished,
}

/// What the robot owes the console for the request in flight.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Waiting {
    Nothing,
    Move,
    Samples { count: usize },
}

/// The check after calibration: at the estimated zero pose the IMU must read what the
/// fitted model predicts at the encoders the head reached.
#[derive(Clone, Debug, PartialEq)]
pub enum Verify {
    /// Moving to the estimated zero pose.
    Moving { target: Joints },
    /// Arrived (page time `since`): waiting, at most [`VERIFY_SETTLE_S`], for the head to be
    /// still before sampling (a servo head creeps for seconds after a move).
    Settling { since: f64 },
    /// Sampling at the zero pose.
    Sampling { count: usize },
    /// The check's result.
    Done(VerifyResult),
}

impl Verify {
    /// Whether the check is under way (moving, settling or sampling).
    pub fn in_progress(&self) -> bool {
        !matches!(self, Verify::Done(_))
    }
}

/// How long Verify waits at the zero pose for the head to be still before it gives up
/// (page seconds).
pub const VERIFY_SETTLE_S: f64 = 30.0;

#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct VerifyResult {
    /// Norm of the difference between the up direction read and the fitted model's
    /// prediction at the reached encoders (the core's `final_check`).
    pub residual: f64,
    /// The residual norm a correct calibration stays under here (`upright_threshold`: 3.5
    /// sigma of the samples' noise and the estimate's uncertainty).
    pub floor: f64,
    /// How far the reached encoders were from the estimated zero (degrees, largest joint).
    pub off_zero_deg: f64,
    /// Whether the prediction was the extended model's (misalignment, bias, scale).
    pub extended: bool,
    /// Samples averaged.
    pub samples: usize,
    /// Whether the residual is within the floor.
    pub pass: bool,
}

impl VerifyResult {
    /// The numbers, for the log and the results panel, with what the check can see: a
    /// residual under its floor says the head is upright to about the floor's angle, no
    /// better.
    pub fn summary(&self) -> String {
        format!(
            "{} (this check resolves about {:.1}°)",
            self.short(),
            self.resolution_deg()
        )
    }

    /// The residual against its floor and what it was compared with, in one line.
    pub fn short(&self) -> String {
        format!(
            "residual {:.4} {} floor {:.4} against the {} at the encoders reached ({:.2}° from the zero)",
            self.residual,
            if self.residual <= self.floor {
                "≤"
            } else {
                ">"
            },
            self.floor,
            if self.extended {
                "fitted extended model"
            } else {
                "fitted model"
            },
            self.off_zero_deg
        )
    }

    /// The smallest tilt the check can tell from noise: the floor as an angle (degrees).
    pub fn resolution_deg(&self) -> f64 {
        self.floor.min(1.0).asin().to_degrees()
    }
}

/// How much a log line matters. Debug lines (the view's resolution, socket details) are
/// hidden unless the technician asks for details.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Debug,
    Info,
    Warn,
    Error,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LogLine {
    pub time: f64,
    pub level: Level,
    pub text: String,
}

/// Samples taken at the zero pose to verify.
pub const VERIFY_SAMPLES: usize = 40;

/// What the bridge said to this page's last STOP.
#[derive(Clone, Debug, PartialEq)]
pub enum StopAnswer {
    /// The head was stopped (the bridge's `stopped` answering it).
    Stopped,
    /// The bridge answered, but the robot did not take the stop (its link is lost, or it
    /// did not confirm in time): the head's state is unknown. The bridge's words.
    Unconfirmed(String),
    /// The bridge refused it, with its words.
    Refused(String),
    /// It never left this page (no robot, no link to the bridge): why, with what to do.
    NotSent(String),
}

/// What a bridge's hello says beyond the robot (passed by the live link).
#[derive(Clone, Debug, PartialEq)]
pub struct HelloInfo {
    /// The robot's zero now: encoders = raw + this.
    pub zero: Joints,
    /// The controller's keep-alive deadline during moves (seconds).
    pub watchdog_s: f64,
    pub interrupted: Option<InterruptedRun>,
    /// The IMU preset the bridge's robot names, if any.
    pub imu_preset: Option<headcal_core::presets::ImuPreset>,
}
