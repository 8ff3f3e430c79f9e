//! The values that cross the hub's boundary: what it asks a shell to send, to do on the
//! robot link and to record, and what the link reports back.

use crate::record::RecordLine;
use headcal_core::protocol::{Fault, ServerMessage};
use headcal_core::timed_head::FaultError;
use headcal_core::{Joints, Observation};

/// A connection's id, chosen by the shell (unique while the hub runs).
pub type SessionId = u64;

/// How a message must be delivered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Delivery {
    /// A reply or a broadcast that must not be lost: a client that cannot take it (its
    /// outbox is full) is not reading, and the shell drops it ([`crate::Hub::drop_client`]).
    Reply,
    /// Stream data: when a client's outbox is full the message is dropped (and counted),
    /// never the client.
    Stream,
}

/// One message for one or more clients (a broadcast is serialised once).
#[derive(Clone, Debug, PartialEq)]
pub struct Transmit {
    /// The sessions to send it to.
    pub to: Vec<SessionId>,
    /// The message.
    pub message: ServerMessage,
    /// Whether it may be dropped for a slow client.
    pub delivery: Delivery,
}

/// What the hub asks of the robot link. The shell executes them in order and answers those
/// that say so with their [`LinkEvent`]s, in the same order, at once or later: the bridge
/// runs the link on its own thread, so that a blocked call delays nothing but itself (the
/// hub takes a move that has not started yet, answers a stop unconfirmed at its deadline,
/// and a shell may skip a poll while the last one is unanswered).
#[derive(Clone, Debug, PartialEq)]
pub enum LinkCommand {
    /// Advance the link to now: answered by [`LinkEvent::State`], then one
    /// [`LinkEvent::Imu`] per sample received since the last poll (oldest first), then
    /// [`LinkEvent::Polled`]; or by [`LinkEvent::Lost`].
    Poll,
    /// Start a move to `target` (raw encoder values) at `speed` (rad/s per joint):
    /// answered by [`LinkEvent::MoveStarted`] or [`LinkEvent::MoveRefused`].
    Move {
        /// Where to go (raw encoder values, radians).
        target: Joints,
        /// The largest speed of each joint (rad/s): the robot's `speed_limit`.
        speed: Joints,
    },
    /// Stop all motion now: answered by [`LinkEvent::Stopped`] once the robot took it, or
    /// by [`LinkEvent::StopFailed`] when it could not be sent. Sent also while the link is
    /// lost: a link may reach the robot on a fresh connection for a stop.
    Stop,
    /// Make the simulated robot show a fault: answered by [`LinkEvent::FaultInjected`].
    Inject {
        /// The fault to show.
        fault: Fault,
    },
}

/// What the robot link reports.
#[derive(Clone, Debug, PartialEq)]
pub enum LinkEvent {
    /// The link after a poll: the latest encoders (raw) and whether a move is still in
    /// progress, settling included.
    State {
        /// The latest encoders (raw, radians).
        encoders: Joints,
        /// Whether a move is in progress, settling included.
        moving: bool,
    },
    /// One IMU sample with its time (the hub's clock) and the raw encoders read with it.
    Imu {
        /// When the sample was taken (the hub's clock, robot seconds).
        time: f64,
        /// The sample and the raw encoders read with it.
        observation: Observation,
    },
    /// The end of a poll's answer (after its [`LinkEvent::State`] and its samples): the hub
    /// judges the IMU stream's health only now, with every sample the poll brought in
    /// (judged at the tick, before the poll, a stream would look stalled whenever a tick
    /// spans more than the stall time, as at `--time-scale 50`).
    Polled,
    /// The link failed (a poll or a command): the robot cannot be trusted to move.
    Lost {
        /// Why, in words (for the operator and the `link_lost` status).
        reason: String,
    },
    /// The robot took the stop asked for ([`LinkCommand::Stop`]).
    Stopped,
    /// The stop asked for ([`LinkCommand::Stop`]) could not be carried out: its answer (the
    /// link is then lost, as with [`LinkEvent::Lost`]). Apart from `Lost`, so that the hub
    /// knows which stop failed: a poll's failure leaves the stops sent after it waiting for
    /// their own answers.
    StopFailed {
        /// Why, in words.
        reason: String,
    },
    /// The move asked for has started.
    MoveStarted,
    /// The robot refused the move (its own limits, a fault, a wrong control mode).
    MoveRefused {
        /// Why, in words (sent to the controller).
        reason: String,
    },
    /// The answer to [`LinkCommand::Inject`]: `Err` says why the fault was not taken.
    FaultInjected {
        /// `Ok` when the fault was taken; `Err` says why not (the controller is told).
        result: Result<(), InjectError>,
    },
}

/// Why a robot link did not take an injected fault (the controller asked for it; the hub
/// answers it with this text).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InjectError {
    /// The fault's parameters are out of range: the message says which and the range.
    #[error(transparent)]
    Invalid(#[from] FaultError),
    /// This link is a real robot's: only the simulated head (`headcal serve --robot sim`)
    /// takes injected faults.
    #[error("this robot link cannot inject faults: only the simulated robot (--robot sim) can")]
    Unsupported,
}

/// What the hub asks the shell to record: one file per controlling session.
#[derive(Clone, Debug, PartialEq)]
pub enum RecordAction {
    /// Open a new recording for session `session` (its name, e.g. `s3`). The shell may tell
    /// the hub the file's name ([`crate::Hub::recording_named`]).
    Open {
        /// The session's name (`s3`).
        session: String,
    },
    /// Append a line to the open recording.
    Line(Box<RecordLine>),
    /// Close the open recording.
    Close,
}

#[cfg(test)]
mod tests {
    use super::*;
    use headcal_core::timed_head::check_fault;

    #[test]
    fn an_inject_error_says_what_to_fix() {
        let invalid =
            InjectError::from(check_fault(&Fault::StopShort { fraction: 2.0 }).unwrap_err());
        assert!(matches!(invalid, InjectError::Invalid(_)));
        assert_eq!(
            invalid.to_string(),
            "invalid fault: fraction must be within [0, 1]"
        );
        assert!(InjectError::Unsupported.to_string().contains("--robot sim"));
    }
}
