//! The client messages after the hello: what any client may do (ping, streams, ask for
//! control, stop the head) and the controller's commands, each checked against the rules
//! before anything reaches the robot.

use crate::lease::Release;
use crate::record::RecordEvent;
use crate::{Hub, LinkCommand, PendingMove, PendingSample, REST_KEPT_S, RunActivity, SessionId};
use headcal_core::imu::PoseAccumulator;
use headcal_core::protocol::{ClientMessage, ErrorCode, Role, ServerMessage, StatusState};
use headcal_core::{ImuReading, JointLimits, Joints, Observation};
use std::f64::consts::PI;

/// How far past a joint limit a target may lie and still be taken, clamped (radians).
const LIMIT_SLACK: f64 = 1e-9;

impl Hub {
    /// A message arrived from `session` (valid or not): it feeds the watchdog and the
    /// control lease.
    pub fn heard(&mut self, now: f64, session: SessionId) {
        self.advance_clock(now);
        if let Some(c) = self.clients.get_mut(&session) {
            c.last_heard = self.now;
            c.last_alive = self.now;
        }
    }

    /// A ping or pong arrived from `session`: its connection is alive (a browser answers
    /// the bridge's pings by itself, even in a hidden tab whose timers are held back). It
    /// keeps the control lease, not the watchdog: during a move the controller's own code
    /// must speak.
    pub fn alive(&mut self, now: f64, session: SessionId) {
        self.advance_clock(now);
        if let Some(c) = self.clients.get_mut(&session) {
            c.last_alive = self.now;
        }
    }

    /// A message from a client that has joined (a hello goes to [`Hub::join`]).
    pub fn handle(&mut self, now: f64, session: SessionId, message: ClientMessage) {
        self.heard(now, session);
        if !self.clients.contains_key(&session) {
            if let ClientMessage::Stop { .. } = message {
                // A STOP on its way when its client was cut (it did not read) or left: still
                // carried out, and everyone told; there is nobody to answer.
                let who = format!("s{session}");
                self.say(format!("stop from {who}, whose connection had just ended"));
                self.stop_head_by(
                    None,
                    format!("stopped by {who}, whose connection had just ended"),
                    Some(who),
                );
            }
            return;
        }
        let id = message.id();
        let is_controller = self.controller == Some(session);
        let controller_only = matches!(
            message,
            ClientMessage::Move { .. }
                | ClientMessage::Sample { .. }
                | ClientMessage::ApplyZero { .. }
                | ClientMessage::Report { .. }
                | ClientMessage::Inject { .. }
        );
        if controller_only && !is_controller {
            return self.error(
                session,
                id,
                ErrorCode::NotController,
                "only the controlling client may command the robot".into(),
            );
        }
        if is_controller && (controller_only || matches!(message, ClientMessage::Stop { .. })) {
            self.record(RecordEvent::Command {
                message: message.clone(),
            });
        }
        match message {
            ClientMessage::Hello { .. } => self.error(
                session,
                None,
                ErrorCode::NoHello,
                "hello was already accepted".into(),
            ),
            ClientMessage::Ping { id } => {
                let time = self.now;
                self.send(session, ServerMessage::Pong { id, time });
            }
            ClientMessage::Subscribe { id, streams } => {
                let (rate, now) = (self.raw.imu_rate_hz, self.now);
                let Some(c) = self.clients.get_mut(&session) else {
                    return;
                };
                match c.subs.subscribe(&streams, rate, now) {
                    Ok(()) => self.send(session, ServerMessage::Ack { id }),
                    Err(e) => self.error(session, Some(id), ErrorCode::BadMessage, e.to_string()),
                }
            }
            ClientMessage::Unsubscribe { id, streams } => {
                if let Some(c) = self.clients.get_mut(&session) {
                    c.subs.unsubscribe(&streams);
                }
                self.send(session, ServerMessage::Ack { id });
            }
            // The token was checked by the connection's session machine.
            ClientMessage::RequestControl { id, .. } => self.request_control(session, id),
            ClientMessage::ReleaseControl { id } => {
                self.release(session, "the controller released control", Release::Asked);
                self.send(
                    session,
                    ServerMessage::Role {
                        id: Some(id),
                        role: Role::Observe,
                    },
                );
            }
            ClientMessage::Move { id, target } => self.start_move(session, id, target),
            ClientMessage::Stop { id } => self.stop_from(session, id),
            ClientMessage::Sample { id, count } => self.start_sample(session, id, count),
            ClientMessage::ApplyZero { id, offsets } => self.apply_zero(session, id, offsets),
            ClientMessage::Report { id, .. } => {
                // The run is finished: leaving now interrupts nothing.
                self.run = None;
                self.send(session, ServerMessage::Ack { id });
            }
            ClientMessage::Inject { id, fault } => {
                if !self.config.allow_faults {
                    return self.error(
                        session,
                        Some(id),
                        ErrorCode::Unsupported,
                        "fault injection needs a simulated robot and --allow-faults".into(),
                    );
                }
                self.injects.push_back((session, id));
                self.link_commands.push_back(LinkCommand::Inject { fault });
            }
        }
    }

    /// A `stop` from any client: the controller's own, or an observer's (its console's STOP
    /// button must stop the head too); the controller is told who stopped it.
    fn stop_from(&mut self, session: SessionId, id: u64) {
        if self.controller == Some(session) {
            return self.stop_head(Some((session, id)), "stop requested".into());
        }
        let who = self.who(session);
        let reason = format!("stopped by observer {who}");
        self.say(format!("stop from observer {who}"));
        // Recorded by the `stopped` line's `by`.
        self.stop_head_by(Some((session, id)), reason, Some(who));
    }

    /// Why the robot cannot take a move or a sample now (link lost, moving, sampling), with
    /// the words for each busy case; `None` when it can.
    fn not_ready(&self, moving: &str, sampling: &str) -> Option<(ErrorCode, String)> {
        if self.link.recovery.is_some() {
            return Some((
                ErrorCode::RobotError,
                "the robot link is back; the head was stopped and is being checked for rest \
                 before it moves"
                    .into(),
            ));
        }
        if let Some(why) = &self.link.lost {
            return Some((ErrorCode::RobotError, format!("robot link lost: {why}")));
        }
        if self.motion.is_some() || self.link.moving {
            return Some((ErrorCode::Busy, moving.to_string()));
        }
        if self.sampling.is_some() {
            return Some((ErrorCode::Busy, sampling.to_string()));
        }
        None
    }

    /// Notes the controller's activity in its run (a move or a sample request).
    fn run_activity(&mut self, session: SessionId, moved: bool) {
        let now = self.now;
        let client = self
            .clients
            .get(&session)
            .map(|c| c.name.clone())
            .unwrap_or_default();
        if self.run.as_ref().is_none_or(|r| r.session != session) {
            self.run = Some(RunActivity {
                session,
                client,
                last: now,
                moves: 0,
                samples: 0,
            });
        }
        if let Some(run) = self.run.as_mut() {
            run.last = now;
            if moved {
                run.moves += 1;
            } else {
                run.samples += 1;
            }
        }
        // A controller is working the robot again: the old interruption is history.
        if self.interrupted.is_some() {
            self.interrupted = None;
        }
    }

    fn start_move(&mut self, session: SessionId, id: u64, target: Joints) {
        if let Some((code, message)) = self.not_ready(
            "the head is moving: wait for move_done or stop",
            "a sample request is in progress",
        ) {
            return self.error(session, Some(id), code, message);
        }
        // Limits go to clients as JSON and come back in their targets; a decimal round trip
        // may move a value by an ulp, so a target on the limit may sit a hair outside it.
        // Such targets are taken and clamped (below): a nanoradian is no safety margin.
        let limits = self.limits();
        let slack = Joints::splat(LIMIT_SLACK);
        let widened = JointLimits {
            min: limits.min - slack,
            max: limits.max + slack,
        };
        if let Err(e) = widened.check(target) {
            return self.error(
                session,
                Some(id),
                ErrorCode::LimitExceeded,
                format!("move refused: {e}"),
            );
        }
        let raw = self.raw.limits.clamp(target - self.zero);
        self.run_activity(session, true);
        self.motion = Some(PendingMove {
            id,
            session,
            target: raw,
            started: false,
            stopped: false,
        });
        self.leave_rest();
        self.link_commands.push_back(LinkCommand::Move {
            target: raw,
            speed: self.raw.speed_limit,
        });
    }

    fn start_sample(&mut self, session: SessionId, id: u64, count: usize) {
        let max = self.config.limits.max_samples;
        if count == 0 || count > max {
            return self.error(
                session,
                Some(id),
                ErrorCode::BadMessage,
                format!("count must be within 1 to {max}"),
            );
        }
        if let Some((code, message)) = self.not_ready(
            "samples are taken at rest: wait for move_done",
            "a sample request is already in progress",
        ) {
            return self.error(session, Some(id), code, message);
        }
        self.run_activity(session, false);
        // The samples taken at rest that no request has used come first.
        let take = count.min(self.rest.samples.len());
        let zero = self.zero;
        let (times, got): (Vec<f64>, Vec<Observation>) = self
            .rest
            .samples
            .drain(..take)
            .map(|(t, mut o)| {
                o.encoders = o.encoders + zero;
                (t, o)
            })
            .unzip();
        self.sampling = Some(PendingSample {
            id,
            session,
            count,
            got,
            times,
        });
        if take == count {
            return self.finish_sample();
        }
        if self.imu.stalled {
            let silent = self.now - self.imu.last;
            self.send(
                session,
                ServerMessage::Status {
                    state: StatusState::ImuStalled,
                    message: format!(
                        "no IMU sample for {silent:.2} s; sampling paused until the stream is back"
                    ),
                },
            );
        }
    }

    fn apply_zero(&mut self, session: SessionId, id: u64, offsets: Joints) {
        if !(offsets.is_finite() && offsets.max_abs() <= PI) {
            return self.error(
                session,
                Some(id),
                ErrorCode::LimitExceeded,
                "offsets must be finite and within ±pi".into(),
            );
        }
        if self.link.moving || self.motion.is_some() || self.sampling.is_some() {
            return self.error(
                session,
                Some(id),
                ErrorCode::Busy,
                "apply_zero needs the head at rest".into(),
            );
        }
        self.zero = offsets;
        // Applying a zero ends a calibration: nothing to call interrupted after it.
        self.run = None;
        self.record(RecordEvent::ZeroApplied { id, offsets });
        self.send(session, ServerMessage::ZeroApplied { id, offsets });
        self.status(
            StatusState::ZeroApplied,
            format!("encoders now read raw + ({offsets:.4}) rad"),
        );
    }

    /// Answers the pending `sample` with its samples, their mean and spread.
    pub(crate) fn finish_sample(&mut self) {
        let Some(s) = self.sampling.take() else {
            return;
        };
        let Some(first) = s.got.first() else { return };
        let mut acc = PoseAccumulator::new(first.imu.kind());
        for o in &s.got {
            acc.push(o.encoders, &o.imu, 0.0);
        }
        let spread = acc.finish().map_or(0.0, |p| p.spread);
        let mean = mean_reading(&s.got);
        if self.controller == Some(s.session) {
            self.record(RecordEvent::Samples {
                id: s.id,
                samples: s.got.clone(),
                times: s.times.clone(),
                mean,
                spread,
            });
        }
        self.send(
            s.session,
            ServerMessage::Samples {
                id: s.id,
                mean,
                spread,
                samples: s.got,
                times: s.times,
            },
        );
    }

    /// A sample at rest, taken at `t`: to the pending request, else kept for the next one.
    pub(crate) fn rest_sample(&mut self, t: f64, raw: Observation) {
        if let Some(s) = self.sampling.as_mut() {
            let mut o = raw;
            o.encoders = o.encoders + self.zero;
            s.got.push(o);
            s.times.push(t);
            if s.got.len() >= s.count {
                self.finish_sample();
            }
            return;
        }
        while self
            .rest
            .samples
            .front()
            .is_some_and(|(old, _)| *old < t - REST_KEPT_S)
        {
            self.rest.samples.pop_front();
        }
        self.rest.samples.push_back((t, raw));
    }

    /// The head leaves its rest (a move): the samples kept there are no longer of this pose.
    pub(crate) fn leave_rest(&mut self) {
        self.rest.at_rest = false;
        self.rest.samples.clear();
    }
}

/// The entry-by-entry mean of readings of one kind (the first sample's).
fn mean_reading(samples: &[Observation]) -> ImuReading {
    let n = samples.len().max(1) as f64;
    match samples.first().map(|o| o.imu) {
        Some(ImuReading::SpecificForce { .. }) => {
            let mut f = [0.0; 3];
            for o in samples {
                if let ImuReading::SpecificForce { force } = o.imu {
                    for i in 0..3 {
                        f[i] += force[i] / n;
                    }
                }
            }
            ImuReading::SpecificForce { force: f }
        }
        _ => {
            let mut m = [[0.0; 3]; 3];
            for o in samples {
                if let ImuReading::Orientation { matrix } = o.imu {
                    for r in 0..3 {
                        for c in 0..3 {
                            m[r][c] += matrix[r][c] / n;
                        }
                    }
                }
            }
            ImuReading::Orientation { matrix: m }
        }
    }
}
