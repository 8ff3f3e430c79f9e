//! The control lease: clients joining (the hello), control granted, released and lost with
//! a disconnect, and the recording that goes with a controlling session.

use super::streams::Subscriptions;
use super::{Client, Hub, Outgoing, session_name, status};
use crate::server::recorder::Recorder;
use headcal_core::protocol::{ErrorCode, PROTOCOL_VERSION, Role, ServerMessage};
use serde_json::json;
use std::net::TcpStream;
use std::sync::mpsc::SyncSender;
use std::time::Instant;

impl Hub {
    pub(super) fn join(
        &mut self,
        session: u64,
        name: String,
        want_control: bool,
        out: SyncSender<Outgoing>,
        socket: TcpStream,
    ) {
        let taken = want_control && self.controller.is_some();
        let role = if want_control && !taken {
            Role::Control
        } else {
            Role::Observe
        };
        self.clients.insert(
            session,
            Client {
                out,
                socket,
                name,
                role: Role::Observe,
                subs: Subscriptions::default(),
                last_heard: Instant::now(),
            },
        );
        let mut capabilities: Vec<String> = ["imu", "encoders", "motion", "sample", "apply_zero"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        if self.opts.data_dir.is_some() {
            capabilities.push("record".into());
        }
        if self.opts.allow_faults {
            capabilities.push("faults".into());
        }
        let hello = ServerMessage::Hello {
            version: PROTOCOL_VERSION,
            session: session_name(session),
            capabilities,
            robot: self.description(),
            role,
            limits: self.opts.limits,
            zero: self.zero,
            time: self.now(),
            interrupted: None,
        };
        self.send(session, &hello);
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
        if self.link_lost.is_some() {
            let message = self.link_lost.clone().unwrap_or_default();
            self.send(session, &status("link_lost", message));
        } else if self.imu.stalled {
            self.send(
                session,
                &status("imu_stalled", "the IMU stream has stopped".into()),
            );
        }
    }

    /// Gives control to `session` and starts its recording.
    pub(super) fn grant(&mut self, session: u64) {
        self.controller = Some(session);
        let name = match self.clients.get_mut(&session) {
            Some(c) => {
                c.role = Role::Control;
                c.name.clone()
            }
            None => return,
        };
        if let Some(dir) = &self.opts.data_dir {
            match Recorder::create(dir, &session_name(session)) {
                Ok(mut r) => {
                    r.write(
                        self.clock.now(),
                        "start",
                        json!({
                            "session": session_name(session),
                            "client": name,
                            "protocol": PROTOCOL_VERSION,
                            "robot": self.description(),
                            "zero": self.zero,
                        }),
                    );
                    eprintln!(
                        "headcal: recording session {} to {}",
                        session_name(session),
                        r.path().display()
                    );
                    self.recorder = Some(r);
                }
                Err(e) => eprintln!("headcal: cannot record session: {e}"),
            }
        }
        self.broadcast(&status(
            "control_taken",
            format!("{name} ({}) has control", session_name(session)),
        ));
    }

    /// Takes control from `session` (stopping the head if it moves) and ends its recording.
    pub(super) fn release(&mut self, session: u64, reason: &str) {
        if self.controller != Some(session) {
            return;
        }
        if self.link.is_moving() {
            self.stop_head(None, &format!("watchdog: {reason} during a move"));
            self.broadcast(&status(
                "watchdog",
                format!("{reason} during a move: the head was stopped"),
            ));
        }
        self.sampling = None;
        self.controller = None;
        if let Some(c) = self.clients.get_mut(&session) {
            c.role = Role::Observe;
        }
        let now = self.now();
        if let Some(r) = self.recorder.as_mut() {
            r.write(now, "end", json!({ "reason": reason }));
        }
        self.recorder = None;
        self.broadcast(&status(
            "control_free",
            format!("control released ({reason})"),
        ));
    }

    pub(super) fn leave(&mut self, session: u64) {
        self.clients.remove(&session);
        self.release(session, "the controller disconnected");
    }
}
