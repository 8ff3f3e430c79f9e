//! The robot thread's tick: advance the link, stream its data, finish moves and samples, and
//! watch for a stalled IMU or a silent controller.

use super::{Hub, REACHED_TOLERANCE, SAMPLE_GIVE_UP_S, status};
use headcal_core::Observation;
use headcal_core::protocol::{ErrorCode, ServerMessage, StreamKind};
use std::time::Duration;

/// Seconds between polls of a lost link.
const LINK_RETRY_S: f64 = 1.0;

impl Hub {
    /// One tick: advance the link, stream, finish moves and samples, run the watchdog.
    pub(super) fn step(&mut self) {
        let now = self.now();
        if self.link_lost.is_none() {
            if let Err(e) = self.link.poll(now) {
                self.on_link_lost(e.to_string());
            }
        }
        if self.link_lost.is_some() && !self.link_recovered(now) {
            return;
        }
        for (t, mut obs) in self.link.take_imu() {
            obs.encoders = obs.encoders + self.zero;
            self.on_imu(t, obs);
        }
        self.check_imu(now);
        self.check_motion();
        self.watchdog();
        let encoders = self.encoders();
        let moving = self.link.is_moving();
        let target = self.motion.as_ref().map(|m| m.target + self.zero);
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

    /// While the link is lost, polls it once a second: a real robot's link reconnects on its
    /// own (idle: it never resumes a move), and then the bridge serves it again. Clients are
    /// told; nothing is commanded until a client asks.
    fn link_recovered(&mut self, now: f64) -> bool {
        if now < self.link_retry_at + LINK_RETRY_S {
            return false;
        }
        self.link_retry_at = now;
        if self.link.poll(now).is_err() {
            return false;
        }
        self.link_lost = None;
        self.imu.last = now;
        self.broadcast(&status(
            "link_ok",
            "the robot link is back; the head is at rest".into(),
        ));
        eprintln!("headcal: robot link is back");
        true
    }

    pub(super) fn on_imu(&mut self, t: f64, obs: Observation) {
        self.imu.last = t;
        if self.imu.stalled {
            self.imu.stalled = false;
            self.broadcast(&status("imu_ok", "the IMU stream is back".into()));
        }
        self.stream(StreamKind::Imu, t, || ServerMessage::Imu {
            time: t,
            observation: obs,
        });
        if let Some(s) = self.sampling.as_mut()
            && t >= s.since
        {
            s.got.push(obs);
            if s.got.len() >= s.count {
                self.finish_sample();
            }
        }
    }

    pub(super) fn check_imu(&mut self, now: f64) {
        let silent = now - self.imu.last;
        if !self.imu.stalled && silent > self.imu.after {
            self.imu.stalled = true;
            let pending = if self.sampling.is_some() {
                "; sampling paused"
            } else {
                ""
            };
            self.broadcast(&status(
                "imu_stalled",
                format!("no IMU sample for {silent:.2} s{pending}"),
            ));
        }
        if self.imu.stalled && silent > SAMPLE_GIVE_UP_S {
            if let Some(s) = self.sampling.take() {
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
    }

    pub(super) fn check_motion(&mut self) {
        if self.link.is_moving() {
            return;
        }
        let Some(m) = self.motion.take() else { return };
        let raw = self.link.encoders();
        let reached = (raw - m.target).max_abs() <= REACHED_TOLERANCE + self.raw.encoder_resolution;
        let msg = ServerMessage::MoveDone {
            id: m.id,
            encoders: raw + self.zero,
            reached,
        };
        if self.controller == Some(m.session) {
            self.record_reply(&msg);
        }
        self.send(m.session, &msg);
    }

    /// Stops the head when the controller has been silent for too long during a move.
    pub(super) fn watchdog(&mut self) {
        if !self.link.is_moving() || self.motion.as_ref().is_none_or(|m| m.stopped) {
            return;
        }
        let limit = Duration::from_secs_f64(self.opts.limits.watchdog_s.max(0.05));
        let silent = match self.controller.and_then(|c| self.clients.get(&c)) {
            Some(c) => c.last_heard.elapsed() > limit,
            None => true,
        };
        if silent {
            let why = format!(
                "the controller was silent for over {:.1} s during a move",
                limit.as_secs_f64()
            );
            self.stop_head(None, &format!("watchdog: {why}"));
            self.broadcast(&status("watchdog", format!("{why}: the head was stopped")));
        }
    }
}
