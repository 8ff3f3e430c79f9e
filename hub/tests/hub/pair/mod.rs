//! The harness of the hub's rule tests, in the style of quinn's `Pair`: the hub and the timed
//! simulated head ([`SimRobot`]) with clients as mailboxes, all on a virtual clock. Nothing
//! sleeps and nothing opens a socket: each test runs the robot from one event to the next
//! until what it waits for has happened, and knows the robot time of every message.

pub mod bench;
pub mod calibrate;

use headcal_core::protocol::{
    ClientMessage, ErrorCode, RobotDescription, Role, ServerMessage, StatusState,
};
use headcal_core::{HeadTiming, JointLimits, Joints, SimConfig, TimedHead};
use headcal_hub::sim::{SimRobot, sim_description};
use headcal_hub::{Delivery, HubConfig, RecordAction, SessionId};
use std::collections::BTreeMap;

pub const TOKEN: &str = "test-token-123";
/// The iCub's encoder tick.
pub const TICK: f64 = 0.087 * std::f64::consts::PI / 180.0;

/// The iCub head the bridge simulates by default: ±1 rad, 0.5 rad/s, 0.3 s settling, a
/// 100 Hz IMU with the paper's noise, the 0.087° encoder tick.
pub fn icub_sim(seed: u64) -> (SimConfig, RobotDescription, HeadTiming) {
    let sim = SimConfig {
        encoder_resolution: TICK,
        limits: JointLimits::paper(),
        ..SimConfig::random(seed, 30f64.to_radians())
    };
    let description = sim_description("simulated iCub head", &sim, Joints::splat(0.5), 100.0);
    (sim, description, HeadTiming::default())
}

/// A message as a client got it, with the robot time it was sent.
#[derive(Clone, Debug)]
pub struct Got {
    pub t: f64,
    pub message: ServerMessage,
}

pub struct Pair {
    pub robot: SimRobot,
    pub inbox: BTreeMap<SessionId, Vec<Got>>,
    /// Every recording action, in order.
    pub records: Vec<RecordAction>,
    /// The hub's log lines.
    pub log: Vec<String>,
    next_id: u64,
}

impl Pair {
    pub fn new(config: HubConfig, seed: u64) -> Pair {
        let (sim, description, timing) = icub_sim(seed);
        Pair::with(config, description, TimedHead::new(sim, timing))
    }

    /// The defaults: the token, recording on, faults allowed, real-time scale.
    pub fn default_config() -> HubConfig {
        HubConfig {
            record: true,
            allow_faults: true,
            ..HubConfig::new()
        }
    }

    pub fn icub() -> Pair {
        Pair::new(Pair::default_config(), 7)
    }

    pub fn with(config: HubConfig, description: RobotDescription, head: TimedHead) -> Pair {
        let mut p = Pair {
            robot: SimRobot::new(config, description, head),
            inbox: BTreeMap::new(),
            records: Vec::new(),
            log: Vec::new(),
            next_id: 100,
        };
        p.collect();
        p
    }

    pub fn now(&self) -> f64 {
        self.robot.now()
    }

    /// Moves everything the hub produced into the mailboxes.
    fn collect(&mut self) {
        let t = self.robot.now();
        while let Some(tx) = self.robot.poll_outgoing() {
            assert!(matches!(tx.delivery, Delivery::Reply | Delivery::Stream));
            for s in tx.to {
                self.inbox.entry(s).or_default().push(Got {
                    t,
                    message: tx.message.clone(),
                });
            }
        }
        while let Some(r) = self.robot.hub_mut().poll_record() {
            self.records.push(r);
        }
        while let Some(l) = self.robot.hub_mut().poll_log() {
            self.log.push(l);
        }
    }

    /// A client joins now and gets its hello.
    pub fn join(&mut self, session: SessionId, want_control: bool) -> ServerMessage {
        let t = self.now();
        self.robot.join(t, session, "test-client", want_control);
        self.collect();
        self.take(session, |m| matches!(m, ServerMessage::Hello { .. }))
            .expect("a hello")
            .message
    }

    /// A controller, session `session`.
    pub fn controller(&mut self, session: SessionId) {
        let hello = self.join(session, true);
        assert!(
            matches!(
                hello,
                ServerMessage::Hello {
                    role: Role::Control,
                    ..
                }
            ),
            "{hello:?}"
        );
    }

    pub fn id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id
    }

    /// Sends `make(id)` from `session` now; returns the id.
    pub fn send(&mut self, session: SessionId, make: impl FnOnce(u64) -> ClientMessage) -> u64 {
        let id = self.id();
        let t = self.now();
        self.robot.handle(t, session, make(id));
        self.collect();
        id
    }

    pub fn leave(&mut self, session: SessionId) {
        let t = self.now();
        self.robot.leave(t, session);
        self.collect();
    }

    /// Runs the robot to `t`.
    pub fn run_to(&mut self, t: f64) {
        while self.robot.next_time() <= t {
            let next = self.robot.next_time();
            self.robot.advance(next);
            self.collect();
        }
        self.robot.advance(t);
        self.collect();
    }

    /// Removes and returns the first message of `session` that `pick` accepts.
    pub fn take(
        &mut self,
        session: SessionId,
        pick: impl Fn(&ServerMessage) -> bool,
    ) -> Option<Got> {
        let inbox = self.inbox.entry(session).or_default();
        let k = inbox.iter().position(|g| pick(&g.message))?;
        Some(inbox.remove(k))
    }

    /// Runs the robot event by event until `session` has a message `pick` accepts (at most
    /// `within` robot seconds); removes and returns it.
    pub fn wait(
        &mut self,
        session: SessionId,
        within: f64,
        what: &str,
        pick: impl Fn(&ServerMessage) -> bool,
    ) -> Got {
        let deadline = self.now() + within;
        loop {
            if let Some(g) = self.take(session, &pick) {
                return g;
            }
            let next = self.robot.next_time();
            assert!(
                next <= deadline,
                "no {what} for s{session} within {within} s (now {}); inbox: {:?}",
                self.now(),
                self.inbox
                    .get(&session)
                    .map(|v| v.iter().map(|g| &g.message).collect::<Vec<_>>())
            );
            self.robot.advance(next);
            self.collect();
        }
    }

    /// [`Pair::wait`] with `session` pinging every half second meanwhile, as a real client
    /// keeps its lease (the lease is ten watchdog periods).
    pub fn wait_talking(
        &mut self,
        session: SessionId,
        within: f64,
        what: &str,
        pick: impl Fn(&ServerMessage) -> bool,
    ) -> Got {
        let deadline = self.now() + within;
        loop {
            if let Some(g) = self.take(session, &pick) {
                return g;
            }
            assert!(
                self.now() < deadline,
                "no {what} for s{session} within {within} s"
            );
            let t = (self.now() + 0.5).min(deadline);
            while self.robot.next_time() <= t {
                let next = self.robot.next_time();
                self.robot.advance(next);
                self.collect();
                if self.take_peek(session, &pick) {
                    break;
                }
            }
            if !self.take_peek(session, &pick) {
                self.robot.advance(t);
                self.collect();
            }
            self.send(session, |id| ClientMessage::Ping { id });
        }
    }

    fn take_peek(&self, session: SessionId, pick: &impl Fn(&ServerMessage) -> bool) -> bool {
        self.inbox
            .get(&session)
            .is_some_and(|v| v.iter().any(|g| pick(&g.message)))
    }

    /// Runs the robot to `t` with `session` pinging every half second (it keeps its lease).
    pub fn run_talking(&mut self, session: SessionId, t: f64) {
        while self.now() < t {
            let next = (self.now() + 0.5).min(t);
            self.run_to(next);
            self.send(session, |id| ClientMessage::Ping { id });
        }
    }

    /// Sends a request and waits for the reply with its id (an error included).
    pub fn request(&mut self, session: SessionId, make: impl FnOnce(u64) -> ClientMessage) -> Got {
        let id = self.send(session, make);
        self.wait(session, 30.0, "reply", move |m| reply_id(m) == Some(id))
    }

    /// A status of `state` for `session`, waiting for it.
    pub fn status(&mut self, session: SessionId, state: StatusState, within: f64) -> Got {
        self.wait(
            session,
            within,
            state.as_str(),
            move |m| matches!(m, ServerMessage::Status { state: s, .. } if *s == state),
        )
    }

    /// Every message `session` got so far that `pick` accepts (not removed).
    pub fn seen(&self, session: SessionId, pick: impl Fn(&ServerMessage) -> bool) -> Vec<Got> {
        self.inbox
            .get(&session)
            .map(|v| v.iter().filter(|g| pick(&g.message)).cloned().collect())
            .unwrap_or_default()
    }

    /// Moves and waits for `move_done`: the encoders and `reached`, with the time.
    pub fn move_to(&mut self, session: SessionId, target: Joints) -> (f64, Joints, bool) {
        let id = self.send(session, |id| ClientMessage::Move { id, target });
        let ack = self.wait(session, 1.0, "ack", move |m| reply_id(m) == Some(id));
        assert!(
            matches!(ack.message, ServerMessage::Ack { .. }),
            "{:?}",
            ack.message
        );
        // Keep the watchdog fed on the way.
        loop {
            if let Some(g) = self.take(
                session,
                move |m| matches!(m, ServerMessage::MoveDone { id: d, .. } if *d == id),
            ) {
                let ServerMessage::MoveDone {
                    encoders, reached, ..
                } = g.message
                else {
                    unreachable!()
                };
                return (g.t, encoders, reached);
            }
            let t = self.now() + 0.25;
            self.run_to(t);
            self.send(session, |id| ClientMessage::Ping { id });
            assert!(self.now() < 120.0, "the move never ended");
        }
    }
}

/// The request id a reply answers.
pub fn reply_id(m: &ServerMessage) -> Option<u64> {
    match m {
        ServerMessage::Ack { id }
        | ServerMessage::MoveDone { id, .. }
        | ServerMessage::Samples { id, .. }
        | ServerMessage::ZeroApplied { id, .. }
        | ServerMessage::Pong { id, .. } => Some(*id),
        ServerMessage::Role { id, .. }
        | ServerMessage::Stopped { id, .. }
        | ServerMessage::Error { id, .. } => *id,
        _ => None,
    }
}

/// The code of an error reply.
pub fn code(m: &ServerMessage) -> Option<ErrorCode> {
    match m {
        ServerMessage::Error { code, .. } => Some(*code),
        _ => None,
    }
}

pub fn is_stopped(m: &ServerMessage) -> bool {
    matches!(m, ServerMessage::Stopped { .. })
}
