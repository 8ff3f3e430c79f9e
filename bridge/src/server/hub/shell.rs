//! The robot thread's loop: inputs from the connections and the clock into the hub, the
//! hub's outputs to the outboxes, the robot link and the recording's file.

use super::{HubOptions, Outgoing, ToHub};
use crate::link::HeadLink;
use crate::link::sim::FaultHandle;
use crate::server::recorder::Recorder;
use headcal_core::protocol::{ErrorCode, ServerMessage};
use headcal_hub::{
    Delivery, Hub, HubConfig, InjectError, LinkCommand, LinkEvent, RecordAction, SessionId,
    Transmit,
};
use std::collections::BTreeMap;
use std::net::{Shutdown, TcpStream};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender};
use std::time::{Duration, Instant};

/// How often the link is polled (wall time).
const TICK: Duration = Duration::from_millis(5);
/// How long the shutdown waits at most for the head to come to rest.
const SHUTDOWN_REST: Duration = Duration::from_secs(2);

/// The bridge clock: robot seconds since start.
struct Clock {
    start: Instant,
    scale: f64,
}

impl Clock {
    fn now(&self) -> f64 {
        self.now_at(Instant::now())
    }

    /// Robot time at the wall instant `wall`.
    fn now_at(&self, wall: Instant) -> f64 {
        wall.saturating_duration_since(self.start).as_secs_f64() * self.scale
    }

    /// The wall instant of robot time `t`, however long after the start; `None` when it
    /// lies beyond what an `Instant` can hold (never, in effect). A time before the start
    /// is the start.
    fn instant_of(&self, t: f64) -> Option<Instant> {
        let wall = Duration::try_from_secs_f64((t / self.scale).max(0.0)).ok()?;
        self.start.checked_add(wall)
    }
}

/// A client's end of its connection.
struct Conn {
    out: SyncSender<Outgoing>,
    socket: TcpStream,
}

struct Shell {
    hub: Hub,
    link: Box<dyn HeadLink>,
    faults: Option<FaultHandle>,
    clock: Clock,
    conns: BTreeMap<SessionId, Conn>,
    data_dir: Option<std::path::PathBuf>,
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
    let scale = if opts.time_scale.is_finite() && opts.time_scale > 0.0 {
        opts.time_scale
    } else {
        1.0
    };
    let config = HubConfig {
        limits: opts.limits,
        record: opts.data_dir.is_some(),
        allow_faults: opts.allow_faults && faults.is_some(),
        time_scale: scale,
        imu_preset: opts.imu_preset,
    };
    let clock = Clock {
        start: Instant::now(),
        scale,
    };
    let mut shell = Shell {
        hub: Hub::new(config, link.description(), clock.now()),
        link,
        faults,
        clock,
        conns: BTreeMap::new(),
        data_dir: opts.data_dir,
        recorder: None,
        dropped: 0,
    };
    let mut next_tick = Instant::now();
    loop {
        let wake = match shell.hub.poll_timeout() {
            Some(t) => shell
                .clock
                .instant_of(t)
                .map_or(next_tick, |w| next_tick.min(w)),
            None => next_tick,
        };
        match rx.recv_timeout(wake.saturating_duration_since(Instant::now())) {
            Ok(ToHub::Shutdown) | Err(RecvTimeoutError::Disconnected) => break,
            Ok(msg) => shell.input_guarded(msg),
            Err(RecvTimeoutError::Timeout) => {}
        }
        if Instant::now() >= wake {
            shell.tick_guarded();
            if Instant::now() >= next_tick {
                next_tick = Instant::now() + TICK;
            }
        }
    }
    shell.shutdown();
}

impl Shell {
    fn now(&self) -> f64 {
        self.clock.now()
    }

    /// One input; a panic in handling it (a bug) stops the head, answers `internal` and
    /// keeps the bridge running.
    fn input_guarded(&mut self, msg: ToHub) {
        let asked = match &msg {
            ToHub::Message { session, message } => Some((*session, message.id())),
            _ => None,
        };
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.input(msg)));
        if outcome.is_err() {
            let _ = self.link.stop();
            if let Some((session, id)) = asked {
                let reply = ServerMessage::Error {
                    id,
                    code: ErrorCode::Internal,
                    message: "the bridge hit a bug handling this message; the head was stopped"
                        .into(),
                };
                self.deliver(Transmit {
                    to: vec![session],
                    message: reply,
                    delivery: Delivery::Reply,
                });
            }
        }
    }

    /// One tick; a panic in it (a bug) stops the head and reports the link as lost, so that
    /// nothing moves on a robot thread in an unknown state.
    fn tick_guarded(&mut self) {
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let now = self.now();
            self.hub.tick(now);
            self.flush();
        }));
        if outcome.is_err() {
            let _ = self.link.stop();
            let now = self.now();
            self.hub.handle_link(
                now,
                LinkEvent::Lost {
                    reason: "internal error in the robot thread (a bridge bug)".into(),
                },
            );
            self.flush();
        }
    }

    fn input(&mut self, msg: ToHub) {
        let now = self.now();
        match msg {
            ToHub::Join {
                session,
                client,
                want_control,
                out,
                socket,
            } => {
                self.conns.insert(session, Conn { out, socket });
                self.hub.join(now, session, client, want_control);
            }
            ToHub::Message { session, message } => {
                if self.conns.contains_key(&session) {
                    self.hub.handle(now, session, message);
                }
            }
            ToHub::Heard { session } => self.hub.heard(now, session),
            ToHub::Leave { session } => {
                self.conns.remove(&session);
                self.hub.leave(now, session);
            }
            ToHub::Shutdown => {}
        }
        self.flush();
    }

    /// Carries out everything the hub asked, until it asks nothing more.
    fn flush(&mut self) {
        loop {
            let mut any = false;
            while let Some(c) = self.hub.poll_link_command() {
                any = true;
                self.link_command(c);
            }
            while let Some(t) = self.hub.poll_outgoing() {
                any = true;
                self.deliver(t);
            }
            while let Some(r) = self.hub.poll_record() {
                any = true;
                self.record(r);
            }
            while let Some(line) = self.hub.poll_log() {
                eprintln!("headcal: {line}");
            }
            if !any {
                break;
            }
        }
    }

    fn link_command(&mut self, command: LinkCommand) {
        let now = self.now();
        let event = match command {
            LinkCommand::Poll => match self.link.poll(now) {
                Ok(()) => {
                    let state = LinkEvent::State {
                        encoders: self.link.encoders(),
                        moving: self.link.is_moving(),
                    };
                    self.hub.handle_link(now, state);
                    for (time, observation) in self.link.take_imu() {
                        self.hub
                            .handle_link(now, LinkEvent::Imu { time, observation });
                    }
                    self.hub.handle_link(now, LinkEvent::Polled);
                    return;
                }
                Err(e) => LinkEvent::Lost {
                    reason: e.to_string(),
                },
            },
            LinkCommand::Move { target, speed } => match self.link.start_move(target, speed) {
                Ok(()) => LinkEvent::MoveStarted,
                Err(e) => LinkEvent::MoveRefused {
                    reason: e.to_string(),
                },
            },
            LinkCommand::Stop => match self.link.stop() {
                Ok(()) => LinkEvent::Stopped,
                Err(e) => LinkEvent::Lost {
                    reason: e.to_string(),
                },
            },
            LinkCommand::Inject { fault } => LinkEvent::FaultInjected {
                result: match &self.faults {
                    Some(f) => f.inject(fault, now).map_err(InjectError::from),
                    None => Err(InjectError::Unsupported),
                },
            },
        };
        self.hub.handle_link(now, event);
    }

    /// Serialises a message once and queues it for each of its clients. A client whose
    /// outbox cannot take a reply is not reading: its connection is cut and the hub told.
    fn deliver(&mut self, t: Transmit) {
        let Ok(text) = serde_json::to_string(&t.message) else {
            return;
        };
        let text: Arc<str> = text.into();
        for session in t.to {
            let Some(c) = self.conns.get(&session) else {
                continue;
            };
            if c.out.try_send(Outgoing::Text(text.clone())).is_ok() {
                continue;
            }
            match t.delivery {
                Delivery::Stream => self.dropped += 1,
                Delivery::Reply => {
                    if let Some(c) = self.conns.remove(&session) {
                        let _ = c.socket.shutdown(Shutdown::Both);
                    }
                    let now = self.now();
                    self.hub.drop_client(now, session);
                }
            }
        }
    }

    fn record(&mut self, action: RecordAction) {
        match action {
            RecordAction::Open { session } => {
                self.recorder = None;
                let Some(dir) = &self.data_dir else { return };
                match Recorder::create(dir, &session) {
                    Ok(r) => {
                        eprintln!(
                            "headcal: recording session {session} to {}",
                            r.path().display()
                        );
                        if let Some(name) = r.path().file_name() {
                            self.hub
                                .recording_named(name.to_string_lossy().into_owned());
                        }
                        self.recorder = Some(r);
                    }
                    Err(e) => eprintln!("headcal: cannot record session {session}: {e}"),
                }
            }
            RecordAction::Line(line) => {
                if let Some(r) = self.recorder.as_mut() {
                    r.write(&line);
                }
            }
            RecordAction::Close => self.recorder = None,
        }
    }

    fn shutdown(&mut self) {
        if self.hub.link_lost().is_none() && self.link.stop().is_ok() {
            // Let the head come to rest before the clients are told and the process ends.
            let deadline = Instant::now() + SHUTDOWN_REST;
            while self.link.is_moving() && Instant::now() < deadline {
                std::thread::sleep(TICK);
                let now = self.now();
                if self.link.poll(now).is_err() {
                    break;
                }
            }
        }
        let now = self.now();
        self.hub.shutdown(now);
        self.flush();
        for c in self.conns.values() {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Robot times no `Instant` can hold are no wake-up (the tick's own then), not a panic.
    #[test]
    fn times_past_any_instant_are_no_wake_up() {
        let clock = Clock {
            start: Instant::now(),
            scale: 1.0,
        };
        assert_eq!(clock.instant_of(f64::INFINITY), None);
        assert_eq!(clock.instant_of(f64::MAX), None);
        assert_eq!(clock.instant_of(-5.0), Some(clock.start));
    }

    /// A robot's PC runs for weeks: thirty days after the clock started, a deadline half a
    /// second ahead is half a second ahead (the conversion used to stop at a day after the
    /// start, so every wake-up after 24 h was in the past and the robot thread spun).
    #[test]
    fn a_clock_started_30_days_ago_wakes_at_its_deadlines() {
        for scale in [1.0, 50.0] {
            let start = Instant::now();
            let clock = Clock { start, scale };
            let wall = start + Duration::from_secs(30 * 86_400);
            let deadline = clock.now_at(wall) + 0.5 * scale;
            let wake = clock.instant_of(deadline).expect("a wake-up");
            let ahead = wake.saturating_duration_since(wall).as_secs_f64();
            assert!((ahead - 0.5).abs() < 1e-6, "scale {scale}: {ahead} s ahead");
        }
    }
}
