//! The robot thread's loop: inputs from the connections and the clock into the hub, the
//! hub's outputs to the outboxes, the robot link and the recording's file.

use super::clock::Clock;
use super::link_thread::{Job, LinkHandle};
use super::{HubOptions, Outbox, Outgoing, ToHub};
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
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender};
use std::time::{Duration, Instant};

/// How often the link is polled (wall time).
const TICK: Duration = Duration::from_millis(5);
/// A poll unanswered for this long (wall time) is a lost link: the board is frozen or the
/// network gone. (When it answers again, the hub stops the head and watches it before it
/// calls it at rest.) Longer than the YARP link's own worst case for a failure (a reply's
/// 1 s timeout, then a halt on a fresh connection, up to 3 s), whose error says more.
const LINK_STUCK: Duration = Duration::from_secs(5);
/// Places of each client's outbox that stream data leaves free, for replies and statuses.
const REPLY_RESERVE: usize = 256;
/// How long the shutdown waits at most for the head to come to rest.
const SHUTDOWN_REST: Duration = Duration::from_secs(2);

/// A client's end of its connection.
struct Conn {
    out: Outbox,
    socket: TcpStream,
}

struct Shell {
    hub: Hub,
    link: LinkHandle,
    faults: Option<FaultHandle>,
    clock: Clock,
    conns: BTreeMap<SessionId, Conn>,
    data_dir: Option<std::path::PathBuf>,
    recorder: Option<Recorder>,
    /// Stream messages dropped because a client's outbox was full.
    dropped: u64,
}

/// How the robot thread left the head when it shut down.
#[derive(Clone, Debug, PartialEq)]
pub enum Parting {
    /// The link confirmed the stop, and the head came to rest.
    AtRest,
    /// The stop was not confirmed (it failed, or the head still moved after it): why.
    Unconfirmed(String),
}

/// Runs the robot thread until shutdown (or until every sender is gone); says how it left
/// the head.
pub fn run(
    link: Box<dyn HeadLink>,
    faults: Option<FaultHandle>,
    opts: HubOptions,
    rx: Receiver<ToHub>,
    tx: Sender<ToHub>,
) -> Parting {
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
    let clock = Clock::new(Instant::now(), scale);
    let hub = Hub::new(config, link.description(), clock.now());
    let link = match LinkHandle::start(link, clock, tx) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("headcal: cannot start the robot link's thread: {e}");
            return Parting::Unconfirmed(format!(
                "the robot link's thread could not start ({e}): nothing was sent to the robot"
            ));
        }
    };
    let mut shell = Shell {
        hub,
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
    shell.shutdown()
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
            self.link.send(Job::StopUnasked);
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
            if let Some(since) = self.link.polling
                && !self.link.told_stuck
                && since.elapsed() >= LINK_STUCK
            {
                self.link.told_stuck = true;
                let reason = format!(
                    "the robot link has not answered for {} s (a frozen board?)",
                    LINK_STUCK.as_secs_f64()
                );
                self.hub.handle_link(now, LinkEvent::Lost { reason });
            }
            self.hub.tick(now);
            self.flush();
        }));
        if outcome.is_err() {
            self.link.send(Job::StopUnasked);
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
                // A STOP is carried out even from a connection just cut (it was on its way).
                if self.conns.contains_key(&session)
                    || matches!(message, headcal_core::protocol::ClientMessage::Stop { .. })
                {
                    self.hub.handle(now, session, message);
                }
            }
            ToHub::Heard { session } => self.hub.heard(now, session),
            ToHub::Alive { session } => self.hub.alive(now, session),
            ToHub::Link { at, poll, events } => {
                if poll {
                    self.link.polling = None;
                    self.link.told_stuck = false;
                }
                for event in events {
                    self.hub.handle_link(at, event);
                }
            }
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

    /// Hands a command to the link's thread (its answer comes back as [`ToHub::Link`]);
    /// an injected fault is armed here, at once.
    fn link_command(&mut self, command: LinkCommand) {
        match command {
            LinkCommand::Poll if self.link.polling.is_some() => {}
            LinkCommand::Inject { fault } => {
                let now = self.now();
                let result = match &self.faults {
                    Some(f) => f.inject(fault, now).map_err(InjectError::from),
                    None => Err(InjectError::Unsupported),
                };
                self.hub
                    .handle_link(now, LinkEvent::FaultInjected { result });
            }
            command => {
                if command == LinkCommand::Poll {
                    self.link.polling = Some(Instant::now());
                }
                self.link.send(Job::Command(command));
            }
        }
    }

    /// Serialises a message once and queues it for each of its clients. Stream data never
    /// takes the last [`REPLY_RESERVE`] places of an outbox: a client that reads too slowly
    /// loses stream data first, and still gets its replies and the statuses (a `stop`'s
    /// answer). A client whose outbox cannot take a reply is not reading: its connection is
    /// cut and the hub told.
    fn deliver(&mut self, t: Transmit) {
        let Ok(text) = serde_json::to_string(&t.message) else {
            return;
        };
        let text: Arc<str> = text.into();
        for session in t.to {
            let Some(c) = self.conns.get(&session) else {
                continue;
            };
            if t.delivery == Delivery::Stream && c.out.capacity() <= REPLY_RESERVE {
                self.dropped += 1;
                continue;
            }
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

    fn shutdown(&mut self) -> Parting {
        // A lost link is asked too: its stop may reach the robot on a fresh connection
        // (the YARP link's does). Only a stop the link confirms counts. The link's thread
        // stops the head and lets it come to rest; a frozen board is given up on.
        let lost = self.hub.link_lost().map(str::to_string);
        let (done, wait) = std::sync::mpsc::sync_channel(1);
        self.link.send(Job::Halt {
            rest: SHUTDOWN_REST,
            lost,
            done,
        });
        let parting = wait
            .recv_timeout(SHUTDOWN_REST + Duration::from_secs(1))
            .unwrap_or_else(|_| {
                Parting::Unconfirmed(format!(
                    "the robot link did not answer the stop within {} s (a frozen board?)",
                    (SHUTDOWN_REST + Duration::from_secs(1)).as_secs_f64()
                ))
            });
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
        parting
    }
}

#[cfg(test)]
#[path = "shell_tests.rs"]
mod tests;
