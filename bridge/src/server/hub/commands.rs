//! The client messages after the hello: what any client may do (ping, streams, ask for
//! control) and the controller's commands, each checked against the bridge's own rules
//! before anything reaches the robot.

use super::super::limits::token_matches;
use super::{Hub, PendingMove, PendingSample, status};
use headcal_core::imu::PoseAccumulator;
use headcal_core::protocol::{ClientMessage, ErrorCode, Role, ServerMessage};
use headcal_core::{ImuReading, JointLimits, Joints, Observation};
use serde_json::json;
use std::f64::consts::PI;

/// How far past a joint limit a target may lie and still be taken, clamped (radians).
const LIMIT_SLACK: f64 = 1e-9;

impl Hub {
    pub(super) fn command(&mut self, session: u64, message: ClientMessage) {
        let id = message.id();
        let is_controller = self.controller == Some(session);
        let controller_only = matches!(
            message,
            ClientMessage::Move { .. }
                | ClientMessage::Stop { .. }
                | ClientMessage::Sample { .. }
                | ClientMessage::ApplyZero { .. }
                | ClientMessage::Report { .. }
                | ClientMessage::Inject { .. }
        );
        if controller_only {
            if !is_controller {
                return self.error(
                    session,
                    id,
                    ErrorCode::NotController,
                    "only the controlling client may command the robot".into(),
                );
            }
            let now = self.now();
            if let Some(r) = self.recorder.as_mut() {
                r.write(now, "command", json!({ "message": &message }));
            }
        }
        match message {
            ClientMessage::Hello { .. } => self.error(
                session,
                None,
                ErrorCode::NoHello,
                "hello was already accepted".into(),
            ),
            ClientMessage::Ping { id } => {
                let time = self.now();
                self.send(session, &ServerMessage::Pong { id, time });
            }
            ClientMessage::Subscribe { id, streams } => {
                let (rate, now) = (self.raw.imu_rate_hz, self.now());
                let Some(c) = self.clients.get_mut(&session) else {
                    return;
                };
                match c.subs.subscribe(&streams, rate, now) {
                    Ok(()) => self.send(session, &ServerMessage::Ack { id }),
                    Err(e) => self.error(session, Some(id), ErrorCode::BadMessage, e.to_string()),
                }
            }
            ClientMessage::Unsubscribe { id, streams } => {
                if let Some(c) = self.clients.get_mut(&session) {
                    c.subs.unsubscribe(&streams);
                }
                self.send(session, &ServerMessage::Ack { id });
            }
            ClientMessage::RequestControl { id, token } => {
                self.request_control(session, id, &token)
            }
            ClientMessage::ReleaseControl { id } => {
                self.release(session, "the controller released control");
                self.send(
                    session,
                    &ServerMessage::Role {
                        id: Some(id),
                        role: Role::Observe,
                    },
                );
            }
            ClientMessage::Move { id, target } => self.start_move(session, id, target),
            ClientMessage::Stop { id } => self.stop_head(Some(id), "stop requested"),
            ClientMessage::Sample { id, count } => self.start_sample(session, id, count),
            ClientMessage::ApplyZero { id, offsets } => {
                if !(offsets.is_finite() && offsets.max_abs() <= PI) {
                    return self.error(
                        session,
                        Some(id),
                        ErrorCode::LimitExceeded,
                        "offsets must be finite and within ±pi".into(),
                    );
                }
                if self.link.is_moving() || self.motion.is_some() || self.sampling.is_some() {
                    return self.error(
                        session,
                        Some(id),
                        ErrorCode::Busy,
                        "apply_zero needs the head at rest".into(),
                    );
                }
                self.zero = offsets;
                let msg = ServerMessage::ZeroApplied { id, offsets };
                self.record_reply(&msg);
                self.send(session, &msg);
                self.broadcast(&status(
                    "zero_applied",
                    format!("encoders now read raw + ({offsets:.4}) rad"),
                ));
            }
            ClientMessage::Report { id, .. } => self.send(session, &ServerMessage::Ack { id }),
            ClientMessage::Inject { id, fault } => {
                let now = self.now();
                let result = match (&self.faults, self.opts.allow_faults) {
                    (Some(f), true) => f
                        .inject(fault, now)
                        .map_err(|e| (ErrorCode::BadMessage, e.to_string())),
                    _ => Err((
                        ErrorCode::Unsupported,
                        "fault injection needs a simulated robot and --allow-faults".to_string(),
                    )),
                };
                match result {
                    Ok(()) => self.send(session, &ServerMessage::Ack { id }),
                    Err((code, text)) => self.error(session, Some(id), code, text),
                }
            }
        }
    }

    fn request_control(&mut self, session: u64, id: u64, token: &str) {
        if !token_matches(Some(token), &self.opts.token) {
            return self.error(
                session,
                Some(id),
                ErrorCode::Unauthorized,
                "wrong token".into(),
            );
        }
        match self.controller {
            Some(c) if c == session => {}
            Some(_) => {
                return self.error(
                    session,
                    Some(id),
                    ErrorCode::ControlTaken,
                    "another client holds control".into(),
                );
            }
            None => self.grant(session),
        }
        self.send(
            session,
            &ServerMessage::Role {
                id: Some(id),
                role: Role::Control,
            },
        );
    }

    /// Why the robot cannot take a move or a sample now (link lost, moving, sampling), with
    /// the words for each busy case; `None` when it can.
    fn not_ready(&self, moving: &str, sampling: &str) -> Option<(ErrorCode, String)> {
        if let Some(why) = &self.link_lost {
            return Some((ErrorCode::RobotError, format!("robot link lost: {why}")));
        }
        if self.motion.is_some() || self.link.is_moving() {
            return Some((ErrorCode::Busy, moving.to_string()));
        }
        if self.sampling.is_some() {
            return Some((ErrorCode::Busy, sampling.to_string()));
        }
        None
    }

    fn start_move(&mut self, session: u64, id: u64, target: Joints) {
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
        if let Err(e) = self.link.start_move(raw, self.raw.speed_limit) {
            return self.error(
                session,
                Some(id),
                ErrorCode::RobotError,
                format!("the robot refused the move: {e}"),
            );
        }
        self.motion = Some(PendingMove {
            id,
            session,
            target: raw,
            stopped: false,
        });
        self.send(session, &ServerMessage::Ack { id });
    }

    fn start_sample(&mut self, session: u64, id: u64, count: usize) {
        let max = self.opts.limits.max_samples;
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
        self.sampling = Some(PendingSample {
            id,
            session,
            count,
            got: Vec::with_capacity(count),
            since: self.now(),
        });
        if self.imu.stalled {
            let silent = self.now() - self.imu.last;
            self.send(
                session,
                &status(
                    "imu_stalled",
                    format!(
                        "no IMU sample for {silent:.2} s; sampling paused until the stream is back"
                    ),
                ),
            );
        }
    }

    /// Answers the pending `sample` with its samples, their mean and spread.
    pub(super) fn finish_sample(&mut self) {
        let Some(s) = self.sampling.take() else {
            return;
        };
        let Some(first) = s.got.first() else { return };
        let mut acc = PoseAccumulator::new(first.imu.kind());
        for o in &s.got {
            acc.push(o.encoders, &o.imu, 0.0);
        }
        let spread = acc.finish().map_or(0.0, |p| p.spread);
        let msg = ServerMessage::Samples {
            id: s.id,
            mean: mean_reading(&s.got),
            spread,
            samples: s.got,
        };
        if self.controller == Some(s.session) {
            self.record_reply(&msg);
        }
        self.send(s.session, &msg);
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
