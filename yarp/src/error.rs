//! What can go wrong talking to a YARP robot, said so that an operator can act on it.

use std::time::Duration;

/// A YARP failure. The link maps each to a [`LinkError`] kind; the text
/// always names the port involved.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum YarpError {
    /// Nothing listens where the robot should be (connection refused, no route).
    #[error("cannot reach {what}: {reason}")]
    Unreachable {
        /// The port or server.
        what: String,
        /// The system's reason.
        reason: String,
    },
    /// No name server where the configuration says (or the address is not one).
    #[error(
        "no YARP name server at {addr} (is `yarpserver` running? `--yarp-name-server` sets \
         the address): {reason}"
    )]
    NoNameServer {
        /// The configured address.
        addr: String,
        /// The system's reason.
        reason: String,
    },
    /// The name server does not know this port: the robot (or that part of it) is not
    /// running, or the robot prefix is wrong.
    #[error("the YARP name server does not know {0}")]
    NotRegistered(String),
    /// The connection closed or was reset.
    #[error("{0} closed the connection")]
    Closed(String),
    /// No answer within the time allowed.
    #[error("{what} did not answer within {after:?}")]
    Timeout {
        /// The port or server.
        what: String,
        /// How long it was given.
        after: Duration,
    },
    /// The peer sent bytes that are not the YARP binary protocol (the peer's fault).
    #[error("{what} sent malformed data: {detail}")]
    Protocol {
        /// The port or server.
        what: String,
        /// What was wrong with it.
        detail: String,
    },
    /// The robot answered, but refused (`[fail]`, `[nak]`, a non-ok return value); `what`
    /// names the port and the call, `reply` is the answer in YARP's text form.
    #[error("{what} answered {reply}")]
    Refused {
        /// The port and the call.
        what: String,
        /// The answer, in YARP's text form.
        reply: String,
    },
    /// The board answered the call with the carrier's acknowledgement alone (`YA 0 RP`,
    /// `59 41 00 00 00 00 52 50`) and no reply: YARP's reader could not read the call and
    /// logged `read() Command failed` (YARP 4.0.0's `ControlBoard_nws_yarp::read`), as a
    /// 4.x board does with a `list<i32>` written as a mixed list. The exchange is over (the
    /// ack ends it), so the connection stays in step; nothing of the command was carried
    /// out.
    #[error(
        "{what}: the board did not answer the command (only the carrier's acknowledgement          came back: the board could not read the call; YARP logs `read() Command failed`)"
    )]
    NoAnswer {
        /// The port and the call.
        what: String,
    },
    /// A move the board answered for but that did not end in time.
    #[error(transparent)]
    Unfinished(#[from] super::motion::Unfinished),
}

/// What [`crate::YarpLink`] reports, by kind, so that a driver can tell a lost robot from a
/// refusal. Each says what happened on the robot side, whole: the bridge reports the
/// `Disconnected` and `Timeout` ones as "robot link lost: ...", so they carry no prefix of
/// their own.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinkError {
    /// The robot (or a port of it) is gone: connection refused, reset or closed.
    #[error("{0}")]
    Disconnected(String),
    /// The robot did not answer, or did not finish a move, in time.
    #[error("{0}")]
    Timeout(String),
    /// The robot refused a command (fault, wrong control mode, out of range), or the link
    /// refused it before sending (outside the limits, no fresh encoder reading).
    #[error("robot refused the command: {0}")]
    Refused(String),
    /// The robot sent something this link does not understand.
    #[error("robot protocol error: {0}")]
    Protocol(String),
    /// The link was not started: its configuration or the head's spec is unsafe or
    /// unusable (the operator's to fix, before anything is sent).
    #[error("invalid YARP configuration: {0}")]
    Invalid(#[from] crate::config::ConfigError),
}

impl From<YarpError> for LinkError {
    fn from(e: YarpError) -> LinkError {
        let text = e.to_string();
        match e {
            YarpError::Unreachable { .. }
            | YarpError::NoNameServer { .. }
            | YarpError::NotRegistered(_)
            | YarpError::Closed(_) => LinkError::Disconnected(text),
            YarpError::Timeout { .. } | YarpError::Unfinished(_) => LinkError::Timeout(text),
            YarpError::Protocol { .. } => LinkError::Protocol(text),
            // The robot is there and in step, and did not do it: a refusal.
            YarpError::Refused { .. } | YarpError::NoAnswer { .. } => LinkError::Refused(text),
        }
    }
}

impl YarpError {
    /// A [`YarpError::Protocol`] from `what` sent `detail`.
    pub fn protocol(what: &str, detail: impl std::fmt::Display) -> Self {
        YarpError::Protocol {
            what: what.to_string(),
            detail: detail.to_string(),
        }
    }

    /// Maps an I/O error on `what` to the matching variant.
    pub fn io(what: &str, e: &std::io::Error, timeout: Duration) -> Self {
        use std::io::ErrorKind::*;
        match e.kind() {
            WouldBlock | TimedOut => YarpError::Timeout {
                what: what.to_string(),
                after: timeout,
            },
            UnexpectedEof | ConnectionReset | ConnectionAborted | BrokenPipe => {
                YarpError::Closed(what.to_string())
            }
            _ => YarpError::Unreachable {
                what: what.to_string(),
                reason: e.to_string(),
            },
        }
    }
}
