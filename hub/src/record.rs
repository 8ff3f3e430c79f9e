//! Session recordings as values: one [`RecordLine`] per JSONL line, the same type for writing
//! (the hub makes them, the bridge writes them) and for reading back (`headcal replay`).
//! Documented in `docs/protocol.md`, "Recordings".

use headcal_core::protocol::{ClientMessage, ErrorCode, RobotDescription};
use headcal_core::{ImuReading, Joints, Observation};
use serde::{Deserialize, Serialize};

/// The recording format this build writes and reads. Lines without a `version` are
/// version 1 (what bridges wrote before the field existed).
pub const RECORDING_VERSION: u32 = 1;

fn first_version() -> u32 {
    1
}

/// One line of a recording: the format's version, the bridge clock `t` and what happened.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordLine {
    #[serde(default = "first_version")]
    /// The recording format's version ([`RECORDING_VERSION`]; 1 when absent).
    pub version: u32,
    /// Bridge clock (seconds, robot time).
    pub t: f64,
    #[serde(flatten)]
    /// What happened (the line's `kind` and its fields).
    pub event: RecordEvent,
}

/// What a recording line holds (its `kind`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[allow(
    clippy::large_enum_variant,
    reason = "lines are made, written and dropped one at a time"
)]
pub enum RecordEvent {
    /// A client took control: the session's first line.
    Start {
        /// The session's name (`s3`).
        session: String,
        #[serde(default)]
        /// The client's free text from its hello (empty in older recordings).
        client: String,
        /// The protocol version the bridge spoke.
        protocol: u32,
        /// The robot as the session's hello described it (limits in its encoder frame).
        robot: RobotDescription,
        /// The zero in force when the session began.
        zero: Joints,
    },
    /// A command from the controller, as received.
    Command {
        /// The message as received (protocol frame: raw encoders plus the zero).
        message: ClientMessage,
    },
    /// A move ended (as the `move_done` reply).
    MoveDone {
        /// The `move`'s id.
        id: u64,
        /// Where the head came to rest (protocol frame, radians).
        encoders: Joints,
        /// Whether it ended within the tolerance of the target.
        reached: bool,
    },
    /// A `sample` request's answer (every observation, as the `samples` reply).
    Samples {
        /// The `sample`'s id.
        id: u64,
        /// Every observation returned, oldest first (protocol frame).
        samples: Vec<Observation>,
        /// The robot's clock when each was taken (as the `samples` reply; empty in
        /// recordings from before it existed: the line's `t` stands for all).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        times: Vec<f64>,
        /// Their entry-by-entry mean.
        mean: ImuReading,
        /// The RMS over the entries of the samples' standard deviation (0 for one sample).
        spread: f64,
    },
    /// The head was stopped: by a `stop` (from `by`, when not the controller), by the
    /// watchdog, by a release.
    Stopped {
        /// The `stop`'s id, when a `stop` request caused it.
        id: Option<u64>,
        /// Where the head came to rest (protocol frame, radians).
        encoders: Joints,
        /// Why, in words.
        reason: String,
        /// The session and client that sent the `stop`, when it was not the controller.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        by: Option<String>,
        /// Whether the robot took the stop (written only when it did not; absent: it did).
        #[serde(default = "confirmed", skip_serializing_if = "is_confirmed")]
        confirmed: bool,
    },
    /// An error the hub sent the controller.
    Error {
        /// The id of the request it answers, when known.
        id: Option<u64>,
        /// The stable code.
        code: ErrorCode,
        /// What went wrong, in words.
        message: String,
    },
    /// The encoder frame changed: what follows is in another frame.
    ZeroApplied {
        /// The `apply_zero`'s id.
        id: u64,
        /// The offsets now applied (radians): protocol encoders = raw + offsets.
        offsets: Joints,
    },
    /// Control ended: the session's last line.
    End {
        /// Why control ended, in words ("the controller disconnected").
        reason: String,
    },
}

/// Why a line is not a recording line this build can read.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// Written by another version of the format.
    #[error(
        "recording format version {found}; this headcal reads version {RECORDING_VERSION} only (read it with the headcal that wrote it)"
    )]
    Version {
        /// The version the line says.
        found: u32,
    },
    /// Not JSON, or not a known line.
    #[error("not a recording line: {0}")]
    Json(#[from] serde_json::Error),
}

impl RecordLine {
    /// A line of the current version.
    pub fn new(t: f64, event: RecordEvent) -> Self {
        RecordLine {
            version: RECORDING_VERSION,
            t,
            event,
        }
    }

    /// Reads one JSONL line, refusing another format version before anything else.
    pub fn parse(text: &str) -> Result<RecordLine, RecordError> {
        #[derive(Deserialize)]
        struct Version {
            #[serde(default = "first_version")]
            version: u32,
        }
        let v: Version = serde_json::from_str(text)?;
        if v.version != RECORDING_VERSION {
            return Err(RecordError::Version { found: v.version });
        }
        Ok(serde_json::from_str(text)?)
    }

    /// The line as JSON (no newline).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }
}

fn confirmed() -> bool {
    true
}

#[expect(
    clippy::trivially_copy_pass_by_ref,
    reason = "serde's skip_serializing_if passes a reference"
)]
fn is_confirmed(c: &bool) -> bool {
    *c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_round_trip_and_have_their_documented_shape() {
        let line = RecordLine::new(
            2.5,
            RecordEvent::MoveDone {
                id: 3,
                encoders: Joints::new(0.1, 0.0, 0.0),
                reached: true,
            },
        );
        let text = line.to_json();
        assert!(
            text.starts_with(r#"{"version":1,"t":2.5,"kind":"move_done","id":3,"encoders":"#),
            "{text}"
        );
        assert_eq!(RecordLine::parse(&text).unwrap(), line);
        // A line from before the version field (bridges up to now wrote these).
        let old = r#"{"t":1.0,"kind":"end","reason":"the controller disconnected"}"#;
        let line = RecordLine::parse(old).unwrap();
        assert_eq!(line.version, 1);
        assert!(matches!(line.event, RecordEvent::End { .. }));
        let stop = r#"{"t":1.0,"kind":"stopped","id":null,"encoders":{"tilt":0,"swing":0,"pan":0},"reason":"x"}"#;
        assert!(matches!(
            RecordLine::parse(stop).unwrap().event,
            RecordEvent::Stopped { by: None, .. }
        ));
    }

    #[test]
    fn another_version_is_refused_by_name() {
        let e = RecordLine::parse(r#"{"version":2,"t":0,"kind":"teleport"}"#).unwrap_err();
        assert!(matches!(e, RecordError::Version { found: 2 }), "{e}");
        assert!(e.to_string().contains("version 2"), "{e}");
        let e = RecordLine::parse(r#"{"t":0,"kind":"teleport"}"#).unwrap_err();
        assert!(matches!(e, RecordError::Json(_)), "{e}");
        assert!(RecordLine::parse("not json").is_err());
    }
}
