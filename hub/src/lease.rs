//! Sessions and the control lease: clients joining (the hello), control granted, requested,
//! released and lost with a disconnect, the recording that goes with a controlling session,
//! and the run a departing controller leaves unfinished.

use crate::record::RecordEvent;
use crate::streams::Subscriptions;
use crate::{Client, Hub, RUN_RECENT_S, RecordAction, SessionId};
use headcal_core::protocol::{
    ErrorCode, InterruptedRun, PROTOCOL_VERSION, Role, ServerMessage, StatusState,
};

/// Why a controller let go of control.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Release {
    /// It asked (`release_control`), or the bridge is shutting down: not an interruption.
    Asked,
    /// It disconnected or stopped reading: a run in progress was interrupted.
    Lost,
}

impl Hub {
    /// A client whose hello was accepted joins, as the controller if it asked for control
    /// (its session machine, [`crate::Session`], checked its token: the one place the
    /// token is checked) and control is free, else as an observer.
    /// Answered by the hello.
    pub fn join(&mut self, now: f64, session: SessionId, client: String, want_control: bool) {
        self.advance_clock(now);
        let taken = want_control && self.controller.is_some();
        let role = if want_control && !taken {
            Role::Control
        } else {
            Role::Observe
        };
        self.clients.insert(
            session,
            Client {
                name: client,
                role: Role::Observe,
                subs: Subscriptions::default(),
                last_heard: self.now,
                last_alive: self.now,
            },
        );
        let mut capabilities: Vec<String> = ["imu", "encoders", "motion", "sample", "apply_zero"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        if self.config.record {
            capabilities.push("record".into());
        }
        if self.config.allow_faults {
            capabilities.push("faults".into());
        }
        let hello = ServerMessage::Hello {
            version: PROTOCOL_VERSION,
            session: Hub::session_name(session),
            capabilities,
            robot: self.description(),
            role,
            limits: self.config.limits,
            zero: self.zero,
            time: self.now,
            interrupted: self.interrupted.clone(),
            imu_preset: self.config.imu_preset,
        };
        self.send(session, hello);
        if role == Role::Control {
            self.grant(session);
        } else if taken {
            self.error(
                session,
                None,
                ErrorCode::ControlTaken,
                "another client holds control: you are an observer (request_control later)".into(),
            );
        }
        if let Some(why) = self.link.lost.clone() {
            let message = format!("robot link lost: {why}");
            self.send(
                session,
                ServerMessage::Status {
                    state: StatusState::LinkLost,
                    message,
                },
            );
        } else if self.imu.stalled {
            self.send(
                session,
                ServerMessage::Status {
                    state: StatusState::ImuStalled,
                    message: "the IMU stream has stopped".into(),
                },
            );
        }
    }

    /// The client's connection ended: control is released (the head is stopped if it was
    /// moving) and a run in progress is remembered as interrupted.
    pub fn leave(&mut self, now: f64, session: SessionId) {
        self.advance_clock(now);
        self.clients.remove(&session);
        self.release(session, "the controller disconnected", Release::Lost);
    }

    /// The shell could not deliver a reply to `session` (its outbox is full: it is not
    /// reading) and has cut its connection: as [`Hub::leave`].
    pub fn drop_client(&mut self, now: f64, session: SessionId) {
        self.advance_clock(now);
        self.clients.remove(&session);
        self.release(session, "the controller stopped reading", Release::Lost);
    }

    /// Gives control to `session` and starts its recording.
    pub(crate) fn grant(&mut self, session: SessionId) {
        let Some(c) = self.clients.get_mut(&session) else {
            return;
        };
        c.role = Role::Control;
        c.last_heard = self.now;
        c.last_alive = self.now;
        let client = c.name.clone();
        self.controller = Some(session);
        if self.config.record {
            self.records.push_back(RecordAction::Open {
                session: Hub::session_name(session),
            });
            self.recording = Some((session, None));
            self.record(RecordEvent::Start {
                session: Hub::session_name(session),
                client,
                protocol: PROTOCOL_VERSION,
                robot: self.description(),
                zero: self.zero,
            });
        }
        let who = self.who(session);
        self.status(StatusState::ControlTaken, format!("{who} has control"));
    }

    /// A `request_control` whose token the session machine ([`crate::Session`]) checked.
    pub(crate) fn request_control(&mut self, session: SessionId, id: u64) {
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
            ServerMessage::Role {
                id: Some(id),
                role: Role::Control,
            },
        );
    }

    /// Takes control from `session` (stopping the head if it moves) and ends its recording.
    pub(crate) fn release(&mut self, session: SessionId, reason: &str, how: Release) {
        if self.controller != Some(session) {
            return;
        }
        let moving = self.link.moving || self.motion.as_ref().is_some_and(|m| !m.stopped);
        if how == Release::Lost {
            let during = if moving { " during a move" } else { "" };
            self.remember_interrupted(session, format!("{reason}{during}"));
        }
        if moving {
            self.stop_head(None, format!("watchdog: {reason} during a move"));
            self.status(
                StatusState::Watchdog,
                format!("{reason} during a move: the head was stopped"),
            );
        }
        if self.sampling.as_ref().is_some_and(|s| s.session == session) {
            self.sampling = None;
        }
        self.controller = None;
        if let Some(c) = self.clients.get_mut(&session) {
            c.role = Role::Observe;
        }
        self.record(RecordEvent::End {
            reason: reason.to_string(),
        });
        if self.recording.take().is_some() {
            self.records.push_back(RecordAction::Close);
        }
        self.run = None;
        self.status(
            StatusState::ControlFree,
            format!("control released ({reason})"),
        );
    }

    /// When the controller's lease ends unless it is heard from.
    pub(crate) fn lease_deadline(&self) -> Option<f64> {
        let c = self.clients.get(&self.controller?)?;
        Some(c.last_alive.max(c.last_heard) + crate::LEASE_WATCHDOGS * self.watchdog_s())
    }

    /// Takes control from a controller silent past its lease: the head is stopped if it
    /// moves, everyone is told why, and the controller is told it observes now.
    pub(crate) fn expire_lease(&mut self) {
        let (Some(deadline), Some(session)) = (self.lease_deadline(), self.controller) else {
            return;
        };
        if self.now < deadline {
            return;
        }
        let reason = format!(
            "the controller's connection showed no life for {:.1} s: its lease ({} watchdog periods) expired",
            crate::LEASE_WATCHDOGS * self.config.limits.watchdog_s.max(0.05),
            crate::LEASE_WATCHDOGS
        );
        self.say(format!("{}: {reason}", self.who(session)));
        self.release(session, &reason, Release::Lost);
        self.send(
            session,
            ServerMessage::Role {
                id: None,
                role: Role::Observe,
            },
        );
    }

    /// Notes that the controller's run (if it has one going) ended with `reason`.
    pub(crate) fn remember_interrupted(&mut self, session: SessionId, reason: String) {
        let Some(run) = self.run.as_ref().filter(|r| r.session == session) else {
            return;
        };
        let busy = self.motion.is_some() || self.sampling.is_some();
        let recent = self.now - run.last <= RUN_RECENT_S * self.config.scale();
        if !(busy || recent) {
            return;
        }
        self.interrupted = Some(InterruptedRun {
            session: Hub::session_name(session),
            client: run.client.clone(),
            reason,
            time: self.now,
            recording: self.recording.as_ref().and_then(|(_, n)| n.clone()),
            moves: run.moves,
            samples: run.samples,
            idle_s: if busy { 0.0 } else { self.now - run.last },
        });
        self.run = None;
    }
}
