//! The robot side: the tick (polls, the watchdog, the IMU's health), what the link reports
//! (its state, IMU samples, failures, the answers to commands), moves finishing, and the
//! shutdown.

use crate::record::RecordEvent;
use crate::{Hub, LINK_RETRY_S, LinkCommand, LinkEvent, REACHED_TOLERANCE, SAMPLE_GIVE_UP_S};
use headcal_core::Joints;
use headcal_core::Observation;
use headcal_core::protocol::{ErrorCode, ServerMessage, StatusState, StreamKind};

impl Hub {
    /// Time passes: asks for a link poll (once a second while the link is lost), and runs
    /// the watchdog and the IMU's stall check. A shell calls it at [`Hub::poll_timeout`] at
    /// the latest, and as often as it wants the link polled.
    pub fn tick(&mut self, now: f64) {
        self.advance_clock(now);
        match self.link.lost {
            None => self.link_commands.push_back(LinkCommand::Poll),
            // A link that came back is watched at every tick until it is known at rest.
            Some(_) if self.link.recovery.is_some() => {
                self.link_commands.push_back(LinkCommand::Poll)
            }
            Some(_) if self.now >= self.link.retry_at => {
                self.link.retry_at = self.now + LINK_RETRY_S;
                self.link_commands.push_back(LinkCommand::Poll);
            }
            Some(_) => {}
        }
        // The IMU's health is judged when the poll's answer is in (`LinkEvent::Polled`).
        self.watchdog();
        self.expire_lease();
        self.expire_stops();
    }

    /// What the robot link reports (see [`LinkEvent`]).
    pub fn handle_link(&mut self, now: f64, event: LinkEvent) {
        self.advance_clock(now);
        match event {
            LinkEvent::State { encoders, moving } => self.on_state(encoders, moving),
            LinkEvent::Imu { time, observation } => self.on_imu(time, observation),
            LinkEvent::Polled => self.check_imu(),
            LinkEvent::Lost { reason } => self.on_link_lost(reason),
            LinkEvent::Stopped => self.on_stopped(),
            LinkEvent::StopFailed { reason } => {
                self.on_stop_failed(&reason);
                self.on_link_lost(reason);
            }
            LinkEvent::MoveStarted => {
                if let Some(m) = self.motion.as_mut().filter(|m| !m.started) {
                    m.started = true;
                    self.link.moving = true;
                    let (session, id) = (m.session, m.id);
                    self.send(session, ServerMessage::Ack { id });
                }
            }
            LinkEvent::MoveRefused { reason } => {
                if let Some(m) = self.motion.take_if(|m| !m.started) {
                    self.error(
                        m.session,
                        Some(m.id),
                        ErrorCode::RobotError,
                        format!("the robot refused the move: {reason}"),
                    );
                }
            }
            LinkEvent::FaultInjected { result } => {
                if let Some((session, id)) = self.injects.pop_front() {
                    match result {
                        Ok(()) => self.send(session, ServerMessage::Ack { id }),
                        Err(e) => {
                            self.error(session, Some(id), ErrorCode::BadMessage, e.to_string())
                        }
                    }
                }
            }
        }
    }

    /// The link's state after a poll: a lost link is back, a move has ended, the head has
    /// come to rest; the encoder and motion streams.
    fn on_state(&mut self, encoders: Joints, moving: bool) {
        if self.link.lost.is_some() {
            // Answering again is not "at rest": stop the head first, then watch it.
            if self.link.recovery.is_none() {
                self.begin_recovery(encoders);
            } else {
                self.check_recovery(encoders, moving);
            }
        }
        self.link.encoders = encoders;
        self.link.moving = moving;
        if !moving && self.motion.as_ref().is_some_and(|m| m.started) {
            self.finish_move();
        }
        let resting = !moving && self.motion.is_none() && self.link.lost.is_none();
        if resting && !self.rest.at_rest {
            self.rest.at_rest = true;
            self.rest.since = self.now;
            self.rest.samples.clear();
        } else if !resting && self.rest.at_rest {
            self.leave_rest();
        }
        let now = self.now;
        let encoders = self.encoders();
        let target = self.motion.as_ref().map(|m| m.target + self.zero);
        let moving = moving || self.motion.is_some();
        self.stream(StreamKind::Encoders, now, || ServerMessage::Encoders {
            time: now,
            encoders,
        });
        self.stream(StreamKind::Motion, now, || ServerMessage::Motion {
            time: now,
            moving,
            target,
            encoders,
        });
    }

    fn finish_move(&mut self) {
        let Some(m) = self.motion.take() else { return };
        let raw = self.link.encoders;
        let reached = (raw - m.target).max_abs() <= REACHED_TOLERANCE + self.raw.encoder_resolution;
        let encoders = raw + self.zero;
        if self.controller == Some(m.session) {
            self.record(RecordEvent::MoveDone {
                id: m.id,
                encoders,
                reached,
            });
        }
        self.send(
            m.session,
            ServerMessage::MoveDone {
                id: m.id,
                encoders,
                reached,
                time: Some(self.now),
            },
        );
    }

    fn on_imu(&mut self, t: f64, raw: Observation) {
        self.imu.last = self.imu.last.max(t);
        if self.imu.stalled {
            self.imu.stalled = false;
            self.status(StatusState::ImuOk, "the IMU stream is back".into());
        }
        let mut obs = raw;
        obs.encoders = obs.encoders + self.zero;
        self.stream(StreamKind::Imu, t, || ServerMessage::Imu {
            time: t,
            observation: obs,
        });
        if self.rest.at_rest && t >= self.rest.since {
            self.rest_sample(t, raw);
        }
    }

    fn check_imu(&mut self) {
        if self.link.lost.is_some() {
            return;
        }
        let silent = self.now - self.imu.last;
        // Compared as `poll_timeout` computes the deadline, so a tick at it always acts.
        if !self.imu.stalled && self.now >= self.imu.last + self.imu.after {
            self.imu.stalled = true;
            let pending = if self.sampling.is_some() {
                "; sampling paused"
            } else {
                ""
            };
            self.status(
                StatusState::ImuStalled,
                format!("no IMU sample for {silent:.2} s{pending}"),
            );
        }
        if self.imu.stalled
            && self.now >= self.imu.last + SAMPLE_GIVE_UP_S
            && let Some(s) = self.sampling.take()
        {
            self.error(
                s.session,
                Some(s.id),
                ErrorCode::ImuStalled,
                format!(
                    "no IMU sample for {silent:.1} s: sampling abandoned ({} of {} taken)",
                    s.got.len(),
                    s.count
                ),
            );
        }
    }

    /// The watchdog's silence limit in robot seconds.
    pub(crate) fn watchdog_s(&self) -> f64 {
        self.config.limits.watchdog_s.max(0.05) * self.config.scale()
    }

    /// When the watchdog stops the head, if a move it guards is in progress.
    pub(crate) fn watchdog_deadline(&self) -> Option<f64> {
        let m = self.motion.as_ref().filter(|m| m.started && !m.stopped)?;
        let heard = self
            .controller
            .filter(|c| *c == m.session)
            .and_then(|c| self.clients.get(&c))
            .map_or(f64::NEG_INFINITY, |c| c.last_heard);
        Some(heard + self.watchdog_s())
    }

    /// Stops the head when the controller has been silent for too long during a move.
    fn watchdog(&mut self) {
        let Some(deadline) = self.watchdog_deadline() else {
            return;
        };
        if self.now < deadline {
            return;
        }
        let why = format!(
            "the controller was silent for over {:.1} s during a move",
            self.config.limits.watchdog_s.max(0.05)
        );
        if let Some(c) = self.controller {
            self.remember_interrupted(c, format!("watchdog: {why}"));
        }
        self.say(format!("watchdog: {why}: the head was stopped"));
        self.stop_head(None, format!("watchdog: {why}"));
        self.status(
            StatusState::Watchdog,
            format!("{why}: the head was stopped"),
        );
    }

    fn on_link_lost(&mut self, why: String) {
        self.stops_failed(&why);
        if self.link.lost.is_some() {
            // Lost again while it was being checked: polled once a second again.
            if self.link.recovery.take().is_some() {
                self.link.retry_at = self.now + LINK_RETRY_S;
                self.say(format!("robot link lost again: {why}"));
            }
            return;
        }
        self.say(format!("robot link lost: {why}"));
        self.link.lost = Some(why.clone());
        self.link.moving = false;
        self.link.retry_at = self.now + LINK_RETRY_S;
        self.leave_rest();
        self.status(StatusState::LinkLost, format!("robot link lost: {why}"));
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

    /// The bridge is stopping: the head is stopped, control released, everyone told. The
    /// shell then lets the head come to rest and closes the connections.
    pub fn shutdown(&mut self, now: f64) {
        self.advance_clock(now);
        self.stop_quietly();
        if let Some(c) = self.controller {
            self.release(c, "the bridge shut down", crate::lease::Release::Asked);
        }
        self.status(
            StatusState::Shutdown,
            "the bridge is stopping; the head is stopped".into(),
        );
    }
}
