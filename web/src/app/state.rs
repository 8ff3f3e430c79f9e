//! The console's states, in the words the page shows.

use headcal_core::Joints;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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
pub(super) enum Waiting {
    Nothing,
    Move,
    Samples { count: usize },
}

/// The check after calibration: at the estimated zero pose the head must read upright.
#[derive(Clone, Debug, PartialEq)]
pub enum Verify {
    Moving { target: Joints },
    Sampling { count: usize },
    Done(VerifyResult),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VerifyResult {
    pub r33: f64,
    pub residual: f64,
    /// The residual norm a correct calibration stays under here (`upright_threshold`: 3.5
    /// sigma of the samples' noise and the estimate's uncertainty).
    pub floor: f64,
    pub samples: usize,
    pub pass: bool,
}

impl VerifyResult {
    /// The numbers, for the log and the results panel.
    pub fn summary(&self) -> String {
        format!(
            "r33 {:.4} · residual {:.4} / floor {:.4}",
            self.r33, self.residual, self.floor
        )
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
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
