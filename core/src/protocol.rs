//! The bridge's wire protocol: JSON text frames, each an object with a `"type"`. Plain serde
//! types with no I/O, shared by the bridge (native) and the console (wasm). Every message is
//! documented in `docs/protocol.md`.
//!
//! Units: radians, seconds, m/s². Joint values are encoder displacements from power-up.

use crate::{
    CalibrationReport, HeadModel, ImuKind, ImuReading, JointLimits, Joints, NoiseModel, Observation,
};
use serde::{Deserialize, Serialize};

/// The protocol version this build speaks. A hello with another major version is refused.
pub const PROTOCOL_VERSION: u32 = 1;

/// Largest text frame a peer accepts (bytes).
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024;

/// The robot as the bridge describes it in its hello.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotDescription {
    /// Human-readable name ("simulated iCub head", "icub").
    pub name: String,
    /// Which link drives it ("sim", "yarp").
    pub link: String,
    pub head: HeadModel,
    /// Limits on commanded encoder displacements (radians).
    pub limits: JointLimits,
    /// Largest joint speed (rad/s) per joint.
    pub speed_limit: Joints,
    pub imu: ImuKind,
    pub imu_rate_hz: f64,
    /// Encoder tick (radians), 0 when unknown.
    pub encoder_resolution: f64,
    /// The IMU noise the bridge assumes (for the estimators and the bound).
    pub noise: NoiseModel,
}

/// A stream a client can subscribe to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StreamKind {
    /// IMU samples with the encoders read with them.
    Imu,
    /// Encoder readings.
    Encoders,
    /// Motion state: moving or not, the target, the encoders.
    Motion,
}

/// One subscription request.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Subscription {
    pub stream: StreamKind,
    /// Wanted rate; the bridge caps it at the source's rate.
    pub rate_hz: f64,
}

/// The role a client asks for or is given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// May command the robot (one client at a time; needs the token).
    Control,
    /// Streams only.
    Observe,
}

/// Messages from a client to the bridge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ClientMessage {
    /// Must be the first message.
    Hello {
        version: u32,
        /// Free text ("headcal-web 0.1.0").
        client: String,
        role: Role,
        /// The control token printed by `headcal serve`; needed for `Control`.
        #[serde(default)]
        token: Option<String>,
    },
    Subscribe {
        id: u64,
        streams: Vec<Subscription>,
    },
    Unsubscribe {
        id: u64,
        streams: Vec<StreamKind>,
    },
    /// Move to an absolute encoder displacement (radians). Answered by `ack`, then `move_done`.
    Move {
        id: u64,
        target: Joints,
    },
    /// Stop all motion now. Allowed for the controller; always answered.
    Stop {
        id: u64,
    },
    /// Take `count` IMU samples at rest. Answered by `samples`.
    Sample {
        id: u64,
        count: usize,
    },
    /// Set the encoder offsets from a calibration, so that the encoders read true angles.
    ApplyZero {
        id: u64,
        offsets: Joints,
    },
    /// Records a finished calibration's report in the session's recording.
    Report {
        id: u64,
        report: Box<CalibrationReport>,
    },
    /// Liveness (also keeps the watchdog fed during long moves).
    Ping {
        id: u64,
    },
}

impl ClientMessage {
    /// The request id, if the message has one.
    pub fn id(&self) -> Option<u64> {
        match self {
            ClientMessage::Hello { .. } => None,
            ClientMessage::Subscribe { id, .. }
            | ClientMessage::Unsubscribe { id, .. }
            | ClientMessage::Move { id, .. }
            | ClientMessage::Stop { id }
            | ClientMessage::Sample { id, .. }
            | ClientMessage::ApplyZero { id, .. }
            | ClientMessage::Report { id, .. }
            | ClientMessage::Ping { id } => Some(*id),
        }
    }
}

/// Error codes, stable across versions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// Not JSON, not an object, unknown type, wrong field types.
    BadMessage,
    /// The frame is larger than [`MAX_MESSAGE_BYTES`] or binary.
    TooLarge,
    /// The hello's version is not supported.
    UnsupportedVersion,
    /// A message before the hello, or a second hello.
    NoHello,
    /// Wrong or missing token.
    Unauthorized,
    /// A command from a client that does not hold control.
    NotController,
    /// Another client holds control.
    ControlTaken,
    /// A target outside the joint limits, or not finite.
    LimitExceeded,
    /// A command that needs the head at rest while it moves, or vice versa.
    Busy,
    /// The IMU stream stopped.
    ImuStalled,
    /// The robot link failed (connection lost, motor fault).
    RobotError,
    /// Too many messages too fast.
    RateLimited,
    /// A bug in the bridge; the connection stays open.
    Internal,
}

/// Messages from the bridge to a client.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServerMessage {
    Hello {
        version: u32,
        /// Unique per connection.
        session: String,
        /// Feature names: "imu", "encoders", "motion", "sample", "apply_zero", "record".
        capabilities: Vec<String>,
        robot: RobotDescription,
        role: Role,
    },
    /// A command was accepted (a move has started, a subscription is active).
    Ack {
        id: u64,
    },
    /// A move ended: at rest at `encoders`; `reached` is false when it stopped short.
    MoveDone {
        id: u64,
        encoders: Joints,
        reached: bool,
    },
    /// The answer to `sample`: the samples, their mean and RMS spread per entry.
    Samples {
        id: u64,
        samples: Vec<Observation>,
        mean: ImuReading,
        spread: f64,
    },
    /// Motion stopped (answer to `stop`, or the watchdog).
    Stopped {
        id: Option<u64>,
        encoders: Joints,
        reason: String,
    },
    ZeroApplied {
        id: u64,
        offsets: Joints,
    },
    Pong {
        id: u64,
        time: f64,
    },
    /// Stream data.
    Imu {
        time: f64,
        observation: Observation,
    },
    Encoders {
        time: f64,
        encoders: Joints,
    },
    Motion {
        time: f64,
        moving: bool,
        target: Option<Joints>,
        encoders: Joints,
    },
    /// Something the operator must know: an IMU stall, control taken or released.
    Status {
        state: String,
        message: String,
    },
    Error {
        /// The id of the request it answers, when known.
        id: Option<u64>,
        code: ErrorCode,
        message: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    #[test]
    fn messages_have_their_documented_shape() {
        let m: ClientMessage = serde_json::from_str(
            r#"{"type":"move","id":7,"target":{"tilt":0.1,"swing":-0.2,"pan":0.0}}"#,
        )
        .unwrap();
        assert_eq!(
            m,
            ClientMessage::Move {
                id: 7,
                target: Joints::new(0.1, -0.2, 0.0)
            }
        );
        let hello: ClientMessage =
            serde_json::from_str(r#"{"type":"hello","version":1,"client":"t","role":"observe"}"#)
                .unwrap();
        assert!(matches!(hello, ClientMessage::Hello { token: None, .. }));
        let e = ServerMessage::Error {
            id: Some(3),
            code: ErrorCode::LimitExceeded,
            message: "x".into(),
        };
        let s = serde_json::to_string(&e).unwrap();
        assert_eq!(
            s,
            r#"{"type":"error","id":3,"code":"limit_exceeded","message":"x"}"#
        );
        assert!(serde_json::from_str::<ClientMessage>(r#"{"type":"move","id":1}"#).is_err());
    }
}
