//! The robot thread: the only owner of the robot link, the control lease, the watchdog and
//! every limit. Connections send it [`ToHub`] messages; it answers through each client's
//! bounded outbox. It ticks every few milliseconds to advance the link, stream data, finish
//! moves and samples, and watch for a silent controller or a stalled IMU.

mod commands;
mod lease;
mod streams;
mod tick;

use super::recorder::Recorder;
use crate::link::HeadLink;
use crate::link::sim::FaultHandle;
use headcal_core::protocol::{
    ErrorCode, RobotDescription, Role, ServerMessage, SessionLimits, StreamKind,
};
use headcal_core::{JointLimits, Joints, Observation};
use std::collections::BTreeMap;
use std::net::{Shutdown, TcpStream};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::time::{Duration, Instant};
use streams::Subscriptions;

/// The robot thread's tick (wall time).
const TICK: Duration = Duration::from_millis(5);
/// A pending `sample` is answered with `imu_stalled` after this long without a sample
/// (robot seconds).
const SAMPLE_GIVE_UP_S: f64 = 10.0;
/// A move that ends further than this from its target did not reach it (radians).
const REACHED_TOLERANCE: f64 = 0.01;

/// What a connection tells the robot thread.
pub enum ToHub {
    /// A hello was accepted: the client joins, as controller if it asked (token checked) and
    /// control is free.
    Join {
        session: u64,
        client: String,
        want_control: bool,
        out: SyncSender<Outgoing>,
        /// The connection's socket, to cut it when the client must be dropped.
        socket: TcpStream,
    },
    /// A parsed message after the hello.
    Message {
        session: u64,
        message: headcal_core::protocol::ClientMessage,
    },
    /// Some frame arrived (feeds the watchdog, valid or not).
    Heard { session: u64 },
    /// The connection ended.
    Leave { session: u64 },
    /// Stop the head and end (Ctrl-C).
    Shutdown,
}

/// What the robot thread sends a connection.
pub enum Outgoing {
    /// A serialised [`ServerMessage`] (shared between clients of a broadcast).
    Text(Arc<str>),
    /// Close the connection with this reason.
    Close(&'static str),
    /// Write out what the connection's own reading thread queued on its WebSocket (replies,
    /// pongs, close frames). Only the connection sends this to itself.
    Flush,
}

/// The robot thread's settings.
#[derive(Clone, Debug)]
pub struct HubOptions {
    pub token: String,
    pub data_dir: Option<PathBuf>,
    pub time_scale: f64,
    pub allow_faults: bool,
    pub limits: SessionLimits,
}

/// The bridge clock: robot seconds since start.
struct Clock {
    start: Instant,
    scale: f64,
}

impl Clock {
    fn now(&self) -> f64 {
        self.start.elapsed().as_secs_f64() * self.scale
    }
}

struct Client {
    out: SyncSender<Outgoing>,
    socket: TcpStream,
    name: String,
    role: Role,
    subs: Subscriptions,
    last_heard: Instant,
}

/// A move in progress, in raw encoder values.
struct PendingMove {
    id: u64,
    session: u64,
    target: Joints,
    /// A stop was sent (by `stop`, the watchdog or a release): do not stop it again.
    stopped: bool,
}

/// A `sample` request being filled (observations already in the protocol's frame).
struct PendingSample {
    id: u64,
    session: u64,
    count: usize,
    got: Vec<Observation>,
    /// The request's time: only samples taken from then on count.
    since: f64,
}

/// The IMU stream's health.
struct ImuHealth {
    last: f64,
    stalled: bool,
    /// Silence longer than this (robot seconds) is a stall.
    after: f64,
}

pub struct Hub {
    link: Box<dyn HeadLink>,
    faults: Option<FaultHandle>,
    opts: HubOptions,
    /// The link's description, in raw encoder values.
    raw: RobotDescription,
    /// Offsets set by `apply_zero`: protocol encoders = raw + zero.
    zero: Joints,
    clock: Clock,
    clients: BTreeMap<u64, Client>,
    controller: Option<u64>,
    motion: Option<PendingMove>,
    sampling: Option<PendingSample>,
    imu: ImuHealth,
    link_lost: Option<String>,
    /// When the link was last polled to see whether it came back (robot clock).
    link_retry_at: f64,
    recorder: Option<Recorder>,
    /// Stream messages dropped because a client's outbox was full.
    dropped: u64,
}

/// Runs the robot thread until shutdown (or until every sender is gone).
pub fn run(
    link: Box<dyn HeadLink>,
    faults: Option<FaultHandle>,
    opts: HubOptions,
    rx: Receiver<ToHub>,
) {
    let raw = link.description();
    let rate = if raw.imu_rate_hz > 0.0 {
        raw.imu_rate_hz
    } else {
        100.0
    };
    let scale = if opts.time_scale.is_finite() && opts.time_scale > 0.0 {
        opts.time_scale
    } else {
        1.0
    };
    let mut hub = Hub {
        link,
        faults,
        opts,
        raw,
        zero: Joints::ZERO,
        clock: Clock {
            start: Instant::now(),
            scale,
        },
        clients: BTreeMap::new(),
        controller: None,
        motion: None,
        sampling: None,
        imu: ImuHealth {
            last: 0.0,
            stalled: false,
            after: (5.0 / rate).max(0.2),
        },
        link_lost: None,
        link_retry_at: 0.0,
        recorder: None,
        dropped: 0,
    };
    let mut next_tick = Instant::now();
    loop {
        let wait = next_tick.saturating_duration_since(Instant::now());
        match rx.recv_timeout(wait) {
            Ok(ToHub::Shutdown) | Err(RecvTimeoutError::Disconnected) => break,
            Ok(msg) => hub.handle_guarded(msg),
            Err(RecvTimeoutError::Timeout) => {}
        }
        if Instant::now() >= next_tick {
            hub.step_guarded();
            next_tick = Instant::now() + TICK;
        }
    }
    hub.shutdown();
}

impl Hub {
    fn now(&self) -> f64 {
        self.clock.now()
    }

    /// Handles one message; a panic in doing so (a bug) stops the head, answers `internal`
    /// and keeps the bridge running.
    fn handle_guarded(&mut self, msg: ToHub) {
        let session = match &msg {
            ToHub::Message { session, message } => Some((*session, message.id())),
            _ => None,
        };
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.handle(msg)));
        if outcome.is_err() {
            let _ = self.link.stop();
            if let Some((s, id)) = session {
                self.error(
                    s,
                    id,
                    ErrorCode::Internal,
                    "the bridge hit a bug handling this message; the head was stopped".into(),
                );
            }
        }
    }

    /// One tick; a panic in it (a bug) stops the head and reports the link as lost, so that
    /// nothing moves on a robot thread in an unknown state.
    fn step_guarded(&mut self) {
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.step()));
        if outcome.is_err() {
            let _ = self.link.stop();
            self.on_link_lost("internal error in the robot thread (a bridge bug)".into());
        }
    }

    fn handle(&mut self, msg: ToHub) {
        match msg {
            ToHub::Join {
                session,
                client,
                want_control,
                out,
                socket,
            } => self.join(session, client, want_control, out, socket),
            ToHub::Message { session, message } => {
                if let Some(c) = self.clients.get_mut(&session) {
                    c.last_heard = Instant::now();
                    self.command(session, message);
                }
            }
            ToHub::Heard { session } => {
                if let Some(c) = self.clients.get_mut(&session) {
                    c.last_heard = Instant::now();
                }
            }
            ToHub::Leave { session } => self.leave(session),
            ToHub::Shutdown => {}
        }
    }

    /// Limits in the protocol's frame (shifted by the zero).
    fn limits(&self) -> JointLimits {
        JointLimits {
            min: self.raw.limits.min + self.zero,
            max: self.raw.limits.max + self.zero,
        }
    }

    fn description(&self) -> RobotDescription {
        RobotDescription {
            limits: self.limits(),
            ..self.raw.clone()
        }
    }

    fn encoders(&self) -> Joints {
        self.link.encoders() + self.zero
    }

    /// Stops the head and tells everyone; `id` is the `stop` request's, if any.
    fn stop_head(&mut self, id: Option<u64>, reason: &str) {
        if let Some(m) = self.motion.as_mut() {
            m.stopped = true;
        }
        if self.link_lost.is_none()
            && let Err(e) = self.link.stop()
        {
            self.on_link_lost(e.to_string());
        }
        let msg = ServerMessage::Stopped {
            id,
            encoders: self.encoders(),
            reason: reason.to_string(),
        };
        self.record_reply(&msg);
        self.broadcast(&msg);
    }

    /// Serialises and queues a reply for one client. A client whose outbox is full is
    /// dropped: it is not reading, and replies must not be lost silently.
    fn send(&mut self, session: u64, msg: &ServerMessage) {
        let Ok(text) = serde_json::to_string(msg) else {
            return;
        };
        let Some(c) = self.clients.get(&session) else {
            return;
        };
        match c.out.try_send(Outgoing::Text(text.into())) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                // Removed first, so that what `release` broadcasts cannot come back here.
                if let Some(c) = self.clients.remove(&session) {
                    let _ = c.socket.shutdown(Shutdown::Both);
                }
                self.release(session, "the controller stopped reading");
            }
        }
    }

    /// Queues a message for every client (replies: a full outbox drops the client).
    fn broadcast(&mut self, msg: &ServerMessage) {
        let ids: Vec<u64> = self.clients.keys().copied().collect();
        for id in ids {
            self.send(id, msg);
        }
    }

    /// Sends stream data to every client for which it is due; a full outbox drops the
    /// message (counted), never the client.
    fn stream(&mut self, kind: StreamKind, t: f64, make: impl Fn() -> ServerMessage) {
        let mut text: Option<Arc<str>> = None;
        for c in self.clients.values_mut() {
            if !c.subs.due(kind, t) {
                continue;
            }
            let text = text
                .get_or_insert_with(|| serde_json::to_string(&make()).unwrap_or_default().into());
            if c.out.try_send(Outgoing::Text(text.clone())).is_err() {
                self.dropped += 1;
            }
        }
    }

    fn error(&mut self, session: u64, id: Option<u64>, code: ErrorCode, message: String) {
        let msg = ServerMessage::Error { id, code, message };
        if self.controller == Some(session) {
            self.record_reply(&msg);
        }
        self.send(session, &msg);
    }

    /// Records a reply to the controller (or a broadcast stop) in the session's recording.
    fn record_reply(&mut self, msg: &ServerMessage) {
        let now = self.now();
        let Some(r) = self.recorder.as_mut() else {
            return;
        };
        let (kind, fields) = match msg {
            ServerMessage::MoveDone { .. } => ("move_done", msg),
            ServerMessage::Samples { .. } => ("samples", msg),
            ServerMessage::Stopped { .. } => ("stopped", msg),
            ServerMessage::ZeroApplied { .. } => ("zero_applied", msg),
            ServerMessage::Error { .. } => ("error", msg),
            _ => return,
        };
        let mut v = serde_json::to_value(fields).unwrap_or_default();
        if let Some(o) = v.as_object_mut() {
            o.remove("type");
        }
        r.write(now, kind, v);
    }

    fn on_link_lost(&mut self, why: String) {
        if self.link_lost.is_some() {
            return;
        }
        eprintln!("headcal: robot link lost: {why}");
        self.link_lost = Some(why.clone());
        self.broadcast(&status("link_lost", format!("robot link lost: {why}")));
        if let Some(m) = self.motion.take() {
            self.error(
                m.session,
                Some(m.id),
                ErrorCode::RobotError,
                format!("robot link lost during the move: {why}"),
            );
        }
        if let Some(s) = self.sampling.take() {
            self.error(
                s.session,
                Some(s.id),
                ErrorCode::RobotError,
                format!("robot link lost while sampling: {why}"),
            );
        }
    }

    fn shutdown(&mut self) {
        if self.link_lost.is_none() {
            let _ = self.link.stop();
            // Let the head come to rest before the process ends (at most two seconds).
            let deadline = Instant::now() + Duration::from_secs(2);
            while self.link.is_moving() && Instant::now() < deadline {
                std::thread::sleep(TICK);
                let now = self.now();
                if self.link.poll(now).is_err() {
                    break;
                }
            }
        }
        if let Some(c) = self.controller {
            self.release(c, "the bridge shut down");
        }
        self.broadcast(&status(
            "shutdown",
            "the bridge is stopping; the head is stopped".into(),
        ));
        for c in self.clients.values() {
            if c.out
                .try_send(Outgoing::Close("the bridge is stopping"))
                .is_err()
            {
                let _ = c.socket.shutdown(Shutdown::Both);
            }
        }
        if self.dropped > 0 {
            eprintln!(
                "headcal: {} stream messages dropped for slow clients",
                self.dropped
            );
        }
    }
}

fn session_name(id: u64) -> String {
    format!("s{id}")
}

fn status(state: &str, message: String) -> ServerMessage {
    ServerMessage::Status {
        state: state.to_string(),
        message,
    }
}
