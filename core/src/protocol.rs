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

/// Largest text frame a peer accepts (bytes). A larger frame is answered with
/// [`ErrorCode::TooLarge`] and the connection kept, up to [`HARD_MAX_MESSAGE_BYTES`].
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024;

/// Frames larger than this are not read at all: the bridge closes the connection (WebSocket
/// close code 1009), because it cannot skip such a frame without reading it.
pub const HARD_MAX_MESSAGE_BYTES: usize = 1024 * 1024;

/// Largest `count` of one `sample` request. A calibration that averages more samples per pose
/// sends several requests; this keeps every `samples` reply well under a megabyte.
pub const MAX_SAMPLES_PER_REQUEST: usize = 100;

/// The limits a bridge applies to one connection, announced in its hello so that clients can
/// pace themselves (and feed the watchdog in time).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SessionLimits {
    /// Largest text frame answered normally (bytes).
    pub max_message_bytes: usize,
    /// Sustained client messages per second; bursts up to twice this are allowed.
    pub max_messages_per_s: f64,
    /// During a move, the controller must send something (a `ping` will do) at least this
    /// often (seconds of wall time), or the bridge stops the head.
    pub watchdog_s: f64,
    /// Largest `count` of one `sample` request.
    pub max_samples: usize,
}

impl Default for SessionLimits {
    fn default() -> Self {
        SessionLimits {
            max_message_bytes: MAX_MESSAGE_BYTES,
            max_messages_per_s: 200.0,
            watchdog_s: 1.0,
            max_samples: MAX_SAMPLES_PER_REQUEST,
        }
    }
}

/// A fault the simulated robot can be told to show (tests and demos only: the bridge refuses
/// `inject` unless it was started with `--allow-faults`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Fault {
    /// The IMU stream stops for `seconds` (robot time).
    ImuStall {
        /// How long the stream stays silent (seconds of robot time).
        seconds: f64,
    },
    /// The next move stops after `fraction` (0 to 1) of its way.
    StopShort {
        /// How far along its way the move stops: 0 at the start, 1 at the target.
        fraction: f64,
    },
    /// The robot link drops: every later poll fails until the bridge restarts.
    LinkDrop,
    /// Clears every pending fault (a dropped link stays dropped).
    Clear,
}

/// The robot as the bridge describes it in its hello.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotDescription {
    /// Human-readable name ("simulated iCub head", "icub").
    pub name: String,
    /// Which link drives it ("sim", "yarp").
    pub link: String,
    /// The kinematic chain: joint axes, the IMU's mount `3RS` and the base `0RB`.
    pub head: HeadModel,
    /// Limits on commanded encoder displacements (radians).
    pub limits: JointLimits,
    /// Largest joint speed (rad/s) per joint.
    pub speed_limit: Joints,
    /// What the IMU reports: a full orientation or only the accelerometer's specific force.
    pub imu: ImuKind,
    /// The IMU's sample rate (Hz); `imu` subscriptions are capped at it.
    pub imu_rate_hz: f64,
    /// Encoder tick (radians), 0 when unknown.
    pub encoder_resolution: f64,
    /// The IMU noise the bridge assumes (for the estimators and the bound).
    pub noise: NoiseModel,
    /// The robot's names of the tilt, swing and pan joints (iCub: neck_pitch, neck_roll,
    /// neck_yaw), for messages. Absent: tilt, swing, pan.
    #[serde(default = "default_joint_names")]
    pub joint_names: [String; 3],
    /// The largest start-up offset the robot's configuration expects on any joint
    /// (radians). Absent: 30 degrees, the paper's range.
    #[serde(default = "default_max_offset")]
    pub max_offset: f64,
    /// The 1-sigma the robot's owner wants on each offset (radians; robot.toml's
    /// `target_sigma_deg`): the default run's time-optimal design stops there. Absent: a
    /// third of the encoder tick ([`MethodConfig::for_robot`](crate::MethodConfig::for_robot)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_sigma: Option<f64>,
}

/// A `stopped` without `stop_confirmed` comes from a bridge that did not say: as before
/// the field, it claims the stop.
fn stop_confirmed_default() -> bool {
    true
}

fn default_joint_names() -> [String; 3] {
    Joints::NAMES.map(String::from)
}

fn default_max_offset() -> f64 {
    30f64.to_radians()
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
    /// Which stream.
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
        /// The protocol version the client speaks ([`PROTOCOL_VERSION`]); any other
        /// version is answered with [`ErrorCode::UnsupportedVersion`].
        version: u32,
        /// Free text ("headcal-web 0.1.0").
        client: String,
        /// The role asked for.
        role: Role,
        /// The control token printed by `headcal serve`; needed for `Control`.
        #[serde(default)]
        token: Option<String>,
    },
    /// Starts streams (or changes their rates). Answered by `ack`.
    Subscribe {
        /// The request id, echoed by the reply.
        id: u64,
        /// The streams wanted, each with its rate.
        streams: Vec<Subscription>,
    },
    /// Stops streams. Answered by `ack`.
    Unsubscribe {
        /// The request id, echoed by the reply.
        id: u64,
        /// The streams to stop.
        streams: Vec<StreamKind>,
    },
    /// Move to an absolute encoder displacement (radians). Answered by `ack`, then `move_done`.
    Move {
        /// The request id, echoed by `ack` and `move_done`.
        id: u64,
        /// The target: encoder displacement plus the applied zero (radians), inside the limits.
        target: Joints,
    },
    /// Stop all motion now. Allowed for every client (an observer's console may stop the
    /// head it watches); always answered.
    Stop {
        /// The request id, echoed by `stopped`.
        id: u64,
    },
    /// Take `count` IMU samples at rest (1 to [`MAX_SAMPLES_PER_REQUEST`]). Answered by
    /// `samples`.
    Sample {
        /// The request id, echoed by `samples`.
        id: u64,
        /// How many samples to take.
        count: usize,
    },
    /// Set the encoder offsets from a calibration, so that the encoders read true angles.
    ApplyZero {
        /// The request id, echoed by `zero_applied`.
        id: u64,
        /// The offsets (radians, each finite and within ±π); they replace the previous zero.
        offsets: Joints,
    },
    /// Records a finished calibration's report in the session's recording.
    Report {
        /// The request id, echoed by `ack`.
        id: u64,
        /// The finished calibration's report.
        report: Box<CalibrationReport>,
    },
    /// Liveness (also keeps the watchdog fed during long moves).
    Ping {
        /// The request id, echoed by `pong`.
        id: u64,
    },
    /// Asks for control after the hello (e.g. an observer taking over once the controller
    /// left). Answered by `role`, or an error (`unauthorized`, `control_taken`).
    RequestControl {
        /// The request id, echoed by `role`.
        id: u64,
        /// The control token printed by `headcal serve`.
        token: String,
    },
    /// Gives control back; the head is stopped first. Answered by `role`.
    ReleaseControl {
        /// The request id, echoed by `role`.
        id: u64,
    },
    /// Test and demo only: makes the simulated robot show a fault. Answered by `ack`, or
    /// `unsupported` when the bridge was not started with `--allow-faults`.
    Inject {
        /// The request id, echoed by `ack`.
        id: u64,
        /// The fault to show.
        fault: Fault,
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
            | ClientMessage::Ping { id }
            | ClientMessage::RequestControl { id, .. }
            | ClientMessage::ReleaseControl { id }
            | ClientMessage::Inject { id, .. } => Some(*id),
        }
    }
}

/// Error codes, stable across versions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// Not JSON, not an object, unknown type, wrong field types, a binary frame, or a value
    /// out of its range (a `count` of 0, a rate that is not positive).
    BadMessage,
    /// The frame is larger than [`MAX_MESSAGE_BYTES`].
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
    /// The bridge does not offer this (fault injection on a bridge started without
    /// `--allow-faults`, or on a real robot).
    Unsupported,
    /// A bug in the bridge; the connection stays open.
    Internal,
    /// The bridge serves as many observers (or token holders) as it may: the hello is
    /// refused and the connection closed (close code 1013, try again later).
    TooManyClients,
}

/// What a `status` message reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StatusState {
    /// A client took control.
    ControlTaken,
    /// Nobody holds control now.
    ControlFree,
    /// No IMU sample for longer than five IMU periods (at least 0.2 s); a pending `sample`
    /// waits for the stream.
    ImuStalled,
    /// The IMU stream is back; a pending `sample` goes on.
    ImuOk,
    /// The robot link failed: commands are answered with `robot_error` while the bridge
    /// polls the link once a second.
    LinkLost,
    /// The lost link is back (idle): the head is at rest and nothing moves until a client
    /// commands it.
    LinkOk,
    /// The controller went silent or disconnected during a move: the head was stopped.
    Watchdog,
    /// `apply_zero` changed the encoder frame (new clients see it in the hello's `zero`).
    ZeroApplied,
    /// The bridge is stopping: the head has been stopped.
    Shutdown,
    /// A state this build does not know (sent by a newer bridge): show its message.
    #[serde(other)]
    Other,
}

impl StatusState {
    /// Whether the state means the head was stopped or cannot be trusted to move now: a
    /// run in progress has ended.
    pub fn ends_a_run(self) -> bool {
        matches!(
            self,
            StatusState::Watchdog | StatusState::LinkLost | StatusState::Shutdown
        )
    }

    /// The state's name on the wire (`"imu_stalled"`).
    pub fn as_str(self) -> &'static str {
        match self {
            StatusState::ControlTaken => "control_taken",
            StatusState::ControlFree => "control_free",
            StatusState::ImuStalled => "imu_stalled",
            StatusState::ImuOk => "imu_ok",
            StatusState::LinkLost => "link_lost",
            StatusState::LinkOk => "link_ok",
            StatusState::Watchdog => "watchdog",
            StatusState::ZeroApplied => "zero_applied",
            StatusState::Shutdown => "shutdown",
            StatusState::Other => "other",
        }
    }
}

impl std::fmt::Display for StatusState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A calibration run that ended before it finished: its controller disconnected (a page
/// reloaded, a network cut) or went silent and was stopped by the watchdog, while it was
/// moving or sampling the head or had done so within the last minute without sending its
/// `report`. The bridge tells it to every later client in its hello, so a reloaded console
/// can say what happened and offer the recording (`headcal replay FILE` re-estimates it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InterruptedRun {
    /// The session that ran it (`"s3"`).
    pub session: String,
    /// Its client's free text from the hello (`"headcal-web"`).
    pub client: String,
    /// Why it ended, in words ("the controller disconnected during a move").
    pub reason: String,
    /// When it ended (bridge clock, seconds; compare with the hello's `time`).
    pub time: f64,
    /// The recording's file name in the bridge's data folder, when the session was
    /// recorded.
    pub recording: Option<String>,
    /// The moves the run had made.
    pub moves: usize,
    /// The `sample` requests the run had made.
    pub samples: usize,
    /// Seconds (bridge clock) from the run's last move or `sample` request to its end: 0
    /// when one was in progress, more when the run was between steps (a paused console, a
    /// finished run whose client sent no `report`).
    #[serde(default)]
    pub idle_s: f64,
}

/// Messages from the bridge to a client.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
#[allow(
    clippy::large_enum_variant,
    reason = "messages are built, serialised and dropped one at a time; boxing the hello would only complicate every client's patterns"
)]
pub enum ServerMessage {
    /// The bridge's answer to the client's hello: the session, the robot, the limits, the
    /// zero and the clock.
    Hello {
        /// The protocol version the bridge speaks ([`PROTOCOL_VERSION`]).
        version: u32,
        /// Unique per connection.
        session: String,
        /// Feature names: "imu", "encoders", "motion", "sample", "apply_zero", "record".
        capabilities: Vec<String>,
        /// The robot, its limits already shifted by `zero`.
        robot: RobotDescription,
        /// The role the client got (an observer when control was asked for but taken).
        role: Role,
        /// The limits this connection is held to.
        limits: SessionLimits,
        /// The offsets set by the last `apply_zero` (zero when none): every encoder value in
        /// this protocol, limits included, is the raw displacement plus this.
        zero: Joints,
        /// The bridge's clock now (seconds, robot time), the clock of every `time` field.
        time: f64,
        /// The last calibration run that ended before it finished (its controller left or
        /// went silent mid-run), until a controller starts another run. Absent from older
        /// bridges.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        interrupted: Option<InterruptedRun>,
        /// The IMU preset the robot's configuration names (`[imu] preset`), if any: a client
        /// takes the extended model that IMU needs ([`crate::MethodConfig::with_preset`]).
        /// Absent from older bridges and for robots without one.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        imu_preset: Option<crate::presets::ImuPreset>,
    },
    /// Your role changed: the answer to `request_control` / `release_control` (with its
    /// id), or control taken away (no id).
    Role {
        /// The id of the request it answers; none when control was taken away.
        id: Option<u64>,
        /// The client's role now.
        role: Role,
    },
    /// A command was accepted (a move has started, a subscription is active).
    Ack {
        /// The id of the request accepted.
        id: u64,
    },
    /// A move ended: at rest at `encoders`; `reached` is false when it stopped short.
    MoveDone {
        /// The id of the `move`.
        id: u64,
        /// The encoders at rest (protocol frame: raw plus zero, radians).
        encoders: Joints,
        /// Whether the head ended within 0.01 rad (plus the encoder tick) of the target.
        reached: bool,
        /// The robot's clock when the move ended (seconds, the bridge's robot time, the
        /// recording's `t`): the calibration's clock ([`crate::procedure::LinkDriver`]).
        /// Absent from bridges before it existed.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        time: Option<f64>,
    },
    /// The answer to `sample`: the samples, their mean and RMS spread per entry.
    Samples {
        /// The id of the `sample`.
        id: u64,
        /// The samples, each with the encoders read with it, oldest first.
        samples: Vec<Observation>,
        /// The robot's clock when each sample was taken (seconds, the bridge's robot time),
        /// one per sample: the calibration's clock. Empty from bridges before it existed.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        times: Vec<f64>,
        /// The entry-by-entry mean of the samples (not re-orthonormalised).
        mean: ImuReading,
        /// The RMS over the entries of the samples' standard deviation (0 for one sample).
        spread: f64,
    },
    /// Motion stopped (answer to `stop`, or the watchdog).
    Stopped {
        /// The `stop`'s id, only in the copy to the client that sent it; none for the other
        /// clients and for the watchdog's and a release's stops.
        id: Option<u64>,
        /// Where the head came to rest (protocol frame, radians).
        encoders: Joints,
        /// Why, in words (`"stop requested"`, `"stopped by observer headcal-web (s4)"`).
        reason: String,
        /// Whether the robot took the stop: `false` when it could not be delivered (the
        /// robot link is lost) or the robot did not confirm it in time. Then the head's
        /// state is unknown: `encoders` are the last known, and the head may still move.
        /// Absent (a bridge older than this field): `true`.
        #[serde(default = "stop_confirmed_default")]
        stop_confirmed: bool,
    },
    /// The answer to `apply_zero`: the encoder frame changed.
    ZeroApplied {
        /// The id of the `apply_zero`.
        id: u64,
        /// The offsets now applied (radians): protocol encoders = raw + offsets.
        offsets: Joints,
    },
    /// The answer to `ping`.
    Pong {
        /// The id of the `ping`.
        id: u64,
        /// The bridge's clock when it answered (seconds, robot time).
        time: f64,
    },
    /// IMU stream data.
    Imu {
        /// When the sample was taken (bridge clock, seconds).
        time: f64,
        /// The sample and the encoders read with it.
        observation: Observation,
    },
    /// Encoder stream data.
    Encoders {
        /// When the encoders were read (bridge clock, seconds).
        time: f64,
        /// The encoders (protocol frame, radians).
        encoders: Joints,
    },
    /// Motion stream data.
    Motion {
        /// When the state was read (bridge clock, seconds).
        time: f64,
        /// Whether a move is in progress.
        moving: bool,
        /// The move's target, while one is in progress (protocol frame, radians).
        target: Option<Joints>,
        /// The encoders (protocol frame, radians).
        encoders: Joints,
    },
    /// Something the operator must know, broadcast to every client.
    Status {
        /// What happened.
        state: StatusState,
        /// The same in words, for the operator.
        message: String,
    },
    /// A request refused (or a failure while carrying it out); the connection stays open.
    Error {
        /// The id of the request it answers, when known.
        id: Option<u64>,
        /// The stable code.
        code: ErrorCode,
        /// What went wrong, in words.
        message: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    /// `stop_confirmed` is always sent, and a `stopped` from a bridge older than the field
    /// reads as confirmed (what such a bridge claimed).
    #[test]
    fn stop_confirmed_is_sent_and_defaults_to_true() {
        let old = r#"{"type":"stopped","id":4,"encoders":{"tilt":0,"swing":0,"pan":0},"reason":"stop requested"}"#;
        let m: ServerMessage = serde_json::from_str(old).unwrap();
        assert!(matches!(
            m,
            ServerMessage::Stopped {
                stop_confirmed: true,
                ..
            }
        ));
        let lost = ServerMessage::Stopped {
            id: None,
            encoders: Joints::ZERO,
            reason: "x".into(),
            stop_confirmed: false,
        };
        let v = serde_json::to_value(&lost).unwrap();
        assert_eq!(v["stop_confirmed"], false);
        let back: ServerMessage = serde_json::from_value(v).unwrap();
        assert_eq!(back, lost);
    }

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

    #[test]
    fn control_and_fault_messages_round_trip() {
        let m: ClientMessage = serde_json::from_str(
            r#"{"type":"inject","id":4,"fault":{"kind":"imu_stall","seconds":2.5}}"#,
        )
        .unwrap();
        assert_eq!(
            m,
            ClientMessage::Inject {
                id: 4,
                fault: Fault::ImuStall { seconds: 2.5 }
            }
        );
        let m: ClientMessage =
            serde_json::from_str(r#"{"type":"request_control","id":5,"token":"abc"}"#).unwrap();
        assert_eq!(m.id(), Some(5));
        let r = ServerMessage::Role {
            id: None,
            role: Role::Observe,
        };
        assert_eq!(
            serde_json::to_string(&r).unwrap(),
            r#"{"type":"role","id":null,"role":"observe"}"#
        );
        let limits = SessionLimits::default();
        let back: SessionLimits =
            serde_json::from_str(&serde_json::to_string(&limits).unwrap()).unwrap();
        assert_eq!(back, limits);
    }

    #[test]
    fn status_states_have_their_documented_names() {
        let s: ServerMessage =
            serde_json::from_str(r#"{"type":"status","state":"link_ok","message":"back"}"#)
                .unwrap();
        assert_eq!(
            s,
            ServerMessage::Status {
                state: StatusState::LinkOk,
                message: "back".into()
            }
        );
        for state in [
            StatusState::ControlTaken,
            StatusState::ControlFree,
            StatusState::ImuStalled,
            StatusState::ImuOk,
            StatusState::LinkLost,
            StatusState::LinkOk,
            StatusState::Watchdog,
            StatusState::ZeroApplied,
            StatusState::Shutdown,
        ] {
            let text = serde_json::to_string(&state).unwrap();
            assert_eq!(text, format!("\"{}\"", state.as_str()));
            assert_eq!(serde_json::from_str::<StatusState>(&text).unwrap(), state);
        }
        // A newer bridge's state still parses, as one this build does not know.
        let s: StatusState = serde_json::from_str(r#""battery_low""#).unwrap();
        assert_eq!(s, StatusState::Other);
        assert!(StatusState::Watchdog.ends_a_run() && !StatusState::ImuOk.ends_a_run());
    }

    #[test]
    fn a_hello_without_interrupted_still_parses() {
        let robot = serde_json::json!({
            "name": "x", "link": "sim", "head": crate::HeadModel::icub(),
            "limits": JointLimits::paper(), "speed_limit": Joints::splat(0.5),
            "imu": "orientation", "imu_rate_hz": 100.0, "encoder_resolution": 0.0,
            "noise": NoiseModel::paper(),
        });
        let old = serde_json::json!({
            "type": "hello", "version": 1, "session": "s1", "capabilities": [],
            "robot": robot, "role": "observe", "limits": SessionLimits::default(),
            "zero": Joints::ZERO, "time": 1.5,
        });
        let m: ServerMessage = serde_json::from_value(old).unwrap();
        assert!(matches!(
            m,
            ServerMessage::Hello {
                interrupted: None,
                imu_preset: None,
                ..
            }
        ));
        let run = InterruptedRun {
            session: "s3".into(),
            client: "headcal-web".into(),
            reason: "the controller disconnected during a move".into(),
            time: 12.5,
            recording: Some("session-1-s3.jsonl".into()),
            moves: 4,
            samples: 5,
            idle_s: 0.0,
        };
        let text = serde_json::to_string(&run).unwrap();
        assert_eq!(serde_json::from_str::<InterruptedRun>(&text).unwrap(), run);
    }
}
