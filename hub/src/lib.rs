#![warn(missing_docs)]
#![doc = include_str!("../README.md")]
//!
//! ## Driving a hub
//!
//! A shell feeds the [`Hub`] what happens and carries out what it asks:
//!
//! - inputs, each with the time (seconds of robot time): [`Hub::join`], [`Hub::handle`] (a
//!   client's message), [`Hub::heard`], [`Hub::alive`], [`Hub::leave`], [`Hub::drop_client`],
//!   [`Hub::handle_link`] (what the robot link reports), [`Hub::tick`];
//! - outputs: [`Hub::poll_outgoing`] (messages for clients), [`Hub::poll_link_command`] (what
//!   to do on the robot link), [`Hub::poll_record`] (recording lines), [`Hub::poll_log`]
//!   (lines for the operator's log), and [`Hub::poll_timeout`] (when to call
//!   [`Hub::tick`] next).
//!
//! Encoder values inside the hub are raw (the link's); every value in the protocol is raw
//! plus the zero set by `apply_zero`.

mod commands;
mod io;
mod lease;
pub mod record;
mod robot;
pub mod session;
pub mod sim;
mod stop;
mod streams;

pub use io::{Delivery, InjectError, LinkCommand, LinkEvent, RecordAction, SessionId, Transmit};
pub use session::{Session, SessionConfig, token_matches};
pub use streams::STATE_STREAM_MAX_HZ;

use headcal_core::protocol::{
    ErrorCode, InterruptedRun, RobotDescription, Role, ServerMessage, SessionLimits, StatusState,
    StreamKind,
};
use headcal_core::{JointLimits, Joints, Observation};
use record::{RecordEvent, RecordLine};
use std::collections::{BTreeMap, VecDeque};
use streams::Subscriptions;

/// A pending `sample` is answered with `imu_stalled` after this long without a sample
/// (robot seconds).
pub const SAMPLE_GIVE_UP_S: f64 = 10.0;
/// A move that ends further than this (plus the encoder tick) from its target did not reach
/// it (radians).
pub const REACHED_TOLERANCE: f64 = 0.01;
/// Seconds of robot time between polls of a lost link.
pub const LINK_RETRY_S: f64 = 1.0;
/// A run whose controller leaves within this many wall seconds of its last move or sample
/// (and before its `report`) counts as interrupted.
pub const RUN_RECENT_S: f64 = 60.0;
/// How long (robot seconds) IMU samples taken at rest are kept for the next `sample`
/// request, which takes them oldest first.
pub const REST_KEPT_S: f64 = 10.0;

/// The control lease, in watchdog periods (`limits.watchdog_s`): a controller whose
/// connection shows no life (no message, no ping or pong, [`Hub::alive`]) for this long loses
/// control (its head stopped if it moves), so a half-open connection does not keep control
/// until a write to it fails. The bridge pings every connection well within it
/// ([`lease_ping_s`]), which a browser answers by itself, so a hidden tab keeps control.
pub const LEASE_WATCHDOGS: f64 = 10.0;
/// How often (wall seconds) a bridge should ping each connection so that a live one never
/// loses the lease: four times per lease, at most every 0.25 s and at least every 15 s.
pub fn lease_ping_s(limits: &SessionLimits) -> f64 {
    (LEASE_WATCHDOGS * limits.watchdog_s.max(0.05) / 4.0).clamp(0.25, 15.0)
}

/// How long (wall seconds) the robot has to confirm a stop before the `stopped` answer
/// goes out saying it is not confirmed (a STOP is answered within 100 ms, whatever the
/// robot does).
pub const STOP_CONFIRM_S: f64 = 0.05;
/// How long (robot seconds) the encoders of a link that came back must stay still, after
/// its stop was confirmed, before the head is called at rest.
pub const REST_CHECK_S: f64 = 0.5;
/// How far (radians, plus the encoder tick) the encoders may wander and still count as
/// still, for [`REST_CHECK_S`].
pub const REST_STILL_RAD: f64 = 0.001;

/// The hub's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct HubConfig {
    /// The limits every connection is held to (announced in the hello).
    pub limits: SessionLimits,
    /// Whether controlling sessions are recorded (the "record" capability).
    pub record: bool,
    /// Whether `inject` is honoured (a simulated robot whose shell can inject faults).
    pub allow_faults: bool,
    /// Robot seconds per wall second: the watchdog's `watchdog_s` is wall time.
    pub time_scale: f64,
    /// The IMU preset the robot's configuration names, announced in the hello.
    pub imu_preset: Option<headcal_core::presets::ImuPreset>,
}

impl Default for HubConfig {
    fn default() -> Self {
        HubConfig::new()
    }
}

impl HubConfig {
    /// A configuration with the default limits, no recording and no faults. (The control
    /// token is not the hub's: each connection's [`Session`] checks it.)
    pub fn new() -> Self {
        HubConfig {
            limits: SessionLimits::default(),
            record: false,
            allow_faults: false,
            time_scale: 1.0,
            imu_preset: None,
        }
    }

    fn scale(&self) -> f64 {
        if self.time_scale.is_finite() && self.time_scale > 0.0 {
            self.time_scale
        } else {
            1.0
        }
    }
}

struct Client {
    name: String,
    role: Role,
    subs: Subscriptions,
    /// When the client last sent a message (robot clock): the watchdog's.
    last_heard: f64,
    /// When the client's connection last showed life, a message or a ping or pong (robot
    /// clock): the control lease's.
    last_alive: f64,
}

/// A move asked of the link, in raw encoder values.
struct PendingMove {
    id: u64,
    session: SessionId,
    target: Joints,
    /// The link has taken it ([`LinkEvent::MoveStarted`]).
    started: bool,
    /// A stop was sent (by `stop`, the watchdog or a release): do not stop it again.
    stopped: bool,
}

/// A `sample` request being filled (observations already in the protocol's frame).
struct PendingSample {
    id: u64,
    session: SessionId,
    count: usize,
    got: Vec<Observation>,
    /// The robot's clock when each of `got` was taken.
    times: Vec<f64>,
}

/// The head at rest: since when, and the samples taken since (at most [`REST_KEPT_S`] of
/// them) that no request has used, with their times (raw encoders).
#[derive(Default)]
struct Rest {
    at_rest: bool,
    since: f64,
    samples: VecDeque<(f64, Observation)>,
}

/// Who is told of a stop, once the link has answered it.
struct StopNotice {
    /// The `stop` request's sender and id, when a request caused it.
    by: Option<(SessionId, u64)>,
    reason: String,
    /// The observer that sent it (for the recording).
    who: Option<String>,
    /// When it was sent to the link.
    sent: f64,
}

/// A stop sent to the link, waiting for its answer ([`LinkEvent::Stopped`]), oldest first:
/// the link answers its commands in order.
enum StopWaiter {
    /// Clients are told when the link answers, or unconfirmed at the deadline.
    Answer(StopNotice),
    /// Already told, unconfirmed, at its deadline (sent at this time): a late confirmation
    /// is told too.
    Late(f64),
    /// A stop sent while the link is lost (sent at this time), already told unconfirmed: the
    /// link may still reach the robot on a fresh connection (YARP's does), which is told.
    WhileLost(f64),
    /// The stop sent to a link that came back ([`Recovery`]).
    Recovery,
    /// The shutdown's: nobody waits for it.
    Quiet,
}

/// A link that answers again after it was lost: it was sent a stop, and the head is called
/// at rest only once that stop is confirmed and the encoders have been still for
/// [`REST_CHECK_S`]. (A link that reconnected knows nothing of what the board was doing:
/// YARP's starts a fresh motion tracker, which says "not moving" whatever the board does.)
struct Recovery {
    /// The stop was confirmed.
    stopped: bool,
    /// The encoders the stillness is measured from, and since when.
    anchor: Joints,
    since: f64,
}

/// What the hub knows of the robot link.
struct LinkState {
    /// The latest raw encoders.
    encoders: Joints,
    /// Whether the link said a move is in progress at its last poll.
    moving: bool,
    /// Why the link was lost, while it is (until a link that came back is known at rest).
    lost: Option<String>,
    /// A lost link that answers again, while it is checked.
    recovery: Option<Recovery>,
    /// When to poll a lost link next.
    retry_at: f64,
}

/// The IMU stream's health.
struct ImuHealth {
    last: f64,
    stalled: bool,
    /// Silence this long (robot seconds) is a stall.
    after: f64,
}

/// The controller's run so far, for [`InterruptedRun`].
struct RunActivity {
    session: SessionId,
    /// The client's name (kept: the client may be gone when the run is judged).
    client: String,
    last: f64,
    moves: usize,
    samples: usize,
}

/// The robot's rules (see the crate docs).
pub struct Hub {
    config: HubConfig,
    /// The link's description, in raw encoder values.
    raw: RobotDescription,
    /// Offsets set by `apply_zero`: protocol encoders = raw + zero.
    zero: Joints,
    now: f64,
    clients: BTreeMap<SessionId, Client>,
    controller: Option<SessionId>,
    motion: Option<PendingMove>,
    sampling: Option<PendingSample>,
    rest: Rest,
    link: LinkState,
    imu: ImuHealth,
    /// The controlling session being recorded, and its file's name once the shell said it.
    recording: Option<(SessionId, Option<String>)>,
    run: Option<RunActivity>,
    interrupted: Option<InterruptedRun>,
    /// Stops sent to the link, waiting for their answers.
    stops: VecDeque<StopWaiter>,
    /// `inject` requests waiting for their [`LinkEvent::FaultInjected`].
    injects: VecDeque<(SessionId, u64)>,
    transmits: VecDeque<Transmit>,
    link_commands: VecDeque<LinkCommand>,
    records: VecDeque<RecordAction>,
    log: VecDeque<String>,
}

impl Hub {
    /// A hub for the robot `robot` describes (raw encoder values), at time `now`.
    pub fn new(config: HubConfig, robot: RobotDescription, now: f64) -> Self {
        let rate = if robot.imu_rate_hz.is_finite() && robot.imu_rate_hz > 0.0 {
            robot.imu_rate_hz
        } else {
            100.0
        };
        Hub {
            config,
            raw: robot,
            zero: Joints::ZERO,
            now,
            clients: BTreeMap::new(),
            controller: None,
            motion: None,
            sampling: None,
            rest: Rest::default(),
            link: LinkState {
                encoders: Joints::ZERO,
                moving: false,
                lost: None,
                recovery: None,
                retry_at: now,
            },
            imu: ImuHealth {
                last: now,
                stalled: false,
                after: (5.0 / rate).max(0.2),
            },
            recording: None,
            run: None,
            interrupted: None,
            stops: VecDeque::new(),
            injects: VecDeque::new(),
            transmits: VecDeque::new(),
            link_commands: VecDeque::new(),
            records: VecDeque::new(),
            log: VecDeque::new(),
        }
    }

    /// The next message for clients.
    #[must_use]
    pub fn poll_outgoing(&mut self) -> Option<Transmit> {
        self.transmits.pop_front()
    }

    /// The next thing to do on the robot link.
    #[must_use]
    pub fn poll_link_command(&mut self) -> Option<LinkCommand> {
        self.link_commands.pop_front()
    }

    /// The next recording action.
    #[must_use]
    pub fn poll_record(&mut self) -> Option<RecordAction> {
        self.records.pop_front()
    }

    /// The next line for the operator's log (the bridge prints it on stderr).
    #[must_use]
    pub fn poll_log(&mut self) -> Option<String> {
        self.log.pop_front()
    }

    /// When [`Hub::tick`] must be called next at the latest (robot clock): the watchdog's
    /// deadline, the control lease's end, the IMU's stall deadline, a lost link's next poll,
    /// a stop's confirmation deadline. A shell that also polls
    /// the link ticks more often than this.
    pub fn poll_timeout(&self) -> Option<f64> {
        let mut t = f64::INFINITY;
        if self.link.lost.is_some() {
            t = t.min(self.link.retry_at);
        } else if !self.imu.stalled {
            t = t.min(self.imu.last + self.imu.after);
        }
        if self.imu.stalled && self.sampling.is_some() {
            t = t.min(self.imu.last + SAMPLE_GIVE_UP_S);
        }
        if let Some(deadline) = self.watchdog_deadline() {
            t = t.min(deadline);
        }
        if let Some(deadline) = self.lease_deadline() {
            t = t.min(deadline);
        }
        if let Some(deadline) = self.stop_deadline() {
            t = t.min(deadline);
        }
        if let Some(r) = &self.link.recovery {
            t = t.min(r.since + REST_CHECK_S);
        }
        t.is_finite().then_some(t)
    }

    /// The session in control, if any.
    pub fn controller(&self) -> Option<SessionId> {
        self.controller
    }

    /// The offsets set by `apply_zero`.
    pub fn zero(&self) -> Joints {
        self.zero
    }

    /// The run the next hello will report as interrupted.
    pub fn interrupted(&self) -> Option<&InterruptedRun> {
        self.interrupted.as_ref()
    }

    /// Whether the link is lost now.
    pub fn link_lost(&self) -> Option<&str> {
        self.link.lost.as_deref()
    }

    /// The robot's description in the protocol's frame (limits shifted by the zero).
    pub fn description(&self) -> RobotDescription {
        RobotDescription {
            limits: self.limits(),
            ..self.raw.clone()
        }
    }

    /// The shell opened the recording the hub asked for, as `name` (a file name).
    pub fn recording_named(&mut self, name: String) {
        if let Some((_, n)) = self.recording.as_mut() {
            *n = Some(name);
        }
    }

    fn advance_clock(&mut self, now: f64) {
        if now > self.now {
            self.now = now;
        }
    }

    /// Limits in the protocol's frame.
    fn limits(&self) -> JointLimits {
        JointLimits {
            min: self.raw.limits.min + self.zero,
            max: self.raw.limits.max + self.zero,
        }
    }

    /// The encoders in the protocol's frame.
    fn encoders(&self) -> Joints {
        self.link.encoders + self.zero
    }

    fn session_name(session: SessionId) -> String {
        format!("s{session}")
    }

    /// "name (s3)" for logs and reasons.
    fn who(&self, session: SessionId) -> String {
        let name = self.clients.get(&session).map_or("?", |c| c.name.as_str());
        format!("{name} ({})", Hub::session_name(session))
    }

    /// Queues a reply for one client.
    fn send(&mut self, session: SessionId, message: ServerMessage) {
        if self.clients.contains_key(&session) {
            self.transmits.push_back(Transmit {
                to: vec![session],
                message,
                delivery: Delivery::Reply,
            });
        }
    }

    /// Queues a message for every client.
    fn broadcast(&mut self, message: ServerMessage) {
        if self.clients.is_empty() {
            return;
        }
        self.transmits.push_back(Transmit {
            to: self.clients.keys().copied().collect(),
            message,
            delivery: Delivery::Reply,
        });
    }

    fn status(&mut self, state: StatusState, message: String) {
        self.broadcast(ServerMessage::Status { state, message });
    }

    /// Queues stream data for every client for which it is due.
    fn stream(&mut self, kind: StreamKind, t: f64, make: impl FnOnce() -> ServerMessage) {
        let to: Vec<SessionId> = self
            .clients
            .iter_mut()
            .filter_map(|(id, c)| c.subs.due(kind, t).then_some(*id))
            .collect();
        if !to.is_empty() {
            self.transmits.push_back(Transmit {
                to,
                message: make(),
                delivery: Delivery::Stream,
            });
        }
    }

    /// An error for one client (recorded when it is the controller's).
    fn error(&mut self, session: SessionId, id: Option<u64>, code: ErrorCode, message: String) {
        if self.controller == Some(session) {
            self.record(RecordEvent::Error {
                id,
                code,
                message: message.clone(),
            });
        }
        self.send(session, ServerMessage::Error { id, code, message });
    }

    /// Appends a line to the open recording, if any.
    fn record(&mut self, event: RecordEvent) {
        if self.recording.is_some() {
            self.records
                .push_back(RecordAction::Line(Box::new(RecordLine::new(
                    self.now, event,
                ))));
        }
    }

    fn say(&mut self, line: String) {
        self.log.push_back(line);
    }
}
