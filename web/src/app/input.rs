//! Everything the robot or its link reports, and what it changes.

use super::{App, Connection, Level, VERIFY_SAMPLES, Verify, Waiting};
use crate::robot::{RobotInput, RobotRequest};
use headcal_core::protocol::StatusState;
use headcal_core::{Joints, Observation};

impl App {
    /// Everything the robot or its link reports.
    pub fn handle(&mut self, now: f64, input: RobotInput) {
        match input {
            RobotInput::Connected {
                session,
                robot,
                controller,
            } => {
                if let Some(r) = &robot {
                    self.config.head = r.head;
                    self.config.limits = r.limits;
                    self.config.imu = r.imu;
                    self.config.noise = r.noise;
                }
                let name = robot
                    .as_ref()
                    .map_or("robot".to_string(), |r| r.name.clone());
                self.robot = robot;
                self.imu.clear();
                self.say(
                    now,
                    Level::Info,
                    format!("connected to {name} (session {session})"),
                );
                self.connection = Connection::Connected {
                    session,
                    controller,
                };
            }
            RobotInput::Disconnected { reason } => {
                if self.is_busy() {
                    self.fail_run(
                        now,
                        format!("link lost mid-run ({reason}); the bridge stops the head"),
                    );
                }
                self.imu.clear();
                self.say(now, Level::Error, format!("disconnected: {reason}"));
            }
            RobotInput::MoveDone { encoders, reached } => {
                self.encoders = encoders;
                if !reached {
                    self.say(now, Level::Warn, "the move stopped short of its target");
                }
                if self.waiting == Waiting::Move {
                    self.waiting = Waiting::Nothing;
                    if let Some(c) = self.calibration.as_mut() {
                        if let Err(e) = c.handle_motion_done(now, encoders) {
                            self.say(now, Level::Error, format!("move result refused: {e}"));
                            self.abort(now);
                        }
                    }
                    self.pump(now);
                } else if let Some(Verify::Moving { .. }) = self.verify {
                    self.verify = Some(Verify::Sampling {
                        count: VERIFY_SAMPLES,
                    });
                    self.outbox.push_back(RobotRequest::Sample {
                        count: VERIFY_SAMPLES,
                    });
                }
            }
            RobotInput::Samples(samples) => self.handle_samples(now, samples),
            RobotInput::Imu {
                time: _,
                observation,
            } => {
                self.encoders = observation.encoders;
                self.imu.push(now, observation);
            }
            RobotInput::Encoders(e) => self.encoders = e,
            RobotInput::Status { state, message } => {
                // These mean the head was stopped or cannot be trusted to move now.
                let fatal = state.ends_a_run();
                let warn = fatal || state == StatusState::ImuStalled;
                let level = if warn { Level::Error } else { Level::Info };
                self.say(now, level, format!("bridge: {state}: {message}"));
                if fatal && self.is_busy() {
                    self.fail_run(now, format!("the bridge reports {state}: {message}"));
                }
            }
            RobotInput::Role { controller } => {
                if let Connection::Connected { session, .. } = &self.connection {
                    self.connection = Connection::Connected {
                        session: session.clone(),
                        controller,
                    };
                }
                if !controller {
                    if self.is_busy() {
                        self.fail_run(now, "control was taken by another client".into());
                    }
                    self.say(
                        now,
                        Level::Warn,
                        "observing only: another client controls the robot",
                    );
                }
            }
            RobotInput::Stopped { encoders, reason } => {
                self.encoders = encoders;
                if self.is_busy() {
                    self.fail_run(now, format!("the robot stopped: {reason}"));
                }
            }
            RobotInput::ZeroApplied { offsets } => {
                // From now on encoders read true angles, limits included.
                let shift = offsets - self.zero_applied.unwrap_or(Joints::ZERO);
                self.config.limits.min = self.config.limits.min + shift;
                self.config.limits.max = self.config.limits.max + shift;
                self.zero_applied = Some(offsets);
                self.say(now, Level::Info, "zero applied on the robot");
            }
            RobotInput::Error { message } => {
                self.say(now, Level::Error, message.clone());
                if self.is_busy() {
                    self.fail_run(now, format!("robot error: {message}"));
                }
            }
        }
    }

    pub(super) fn handle_samples(&mut self, now: f64, samples: Vec<Observation>) {
        if let Some(obs) = samples.last() {
            self.encoders = obs.encoders;
        }
        if let Waiting::Samples { .. } = self.waiting {
            self.waiting = Waiting::Nothing;
            let Some(cal) = self.calibration.as_mut() else {
                return;
            };
            let mut refused = 0;
            for obs in samples {
                if cal.is_finished() || !cal.is_sampling() {
                    break;
                }
                if cal.handle_observation(now, obs).is_err() {
                    refused += 1;
                }
            }
            if refused > 0 && cal.is_sampling() && !cal.is_finished() {
                // The core did not count those: ask for as many again.
                self.waiting = Waiting::Samples { count: refused };
                self.outbox
                    .push_back(RobotRequest::Sample { count: refused });
            }
            self.pump(now);
        } else if let Some(Verify::Sampling { .. }) = self.verify {
            self.verify = Some(Verify::Done(self.verify_result(&samples)));
            if let Some(Verify::Done(r)) = &self.verify {
                let text = format!(
                    "verify {}: {}",
                    if r.pass { "passed" } else { "FAILED" },
                    r.summary()
                );
                let level = if r.pass { Level::Info } else { Level::Error };
                self.say(now, level, text);
            }
        }
    }
}
