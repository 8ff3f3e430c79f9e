//! Everything the robot or its link reports, and what it changes.

use super::{App, AppliedZero, Connection, HelloInfo, Level, StopAnswer, Verify, Waiting};
use crate::robot::RobotInput;
use headcal_core::procedure::LinkReply;
use headcal_core::protocol::StatusState;
use headcal_core::{Joints, Observation};

impl App {
    /// Everything the robot or its link reports.
    pub fn handle(&mut self, now: f64, input: RobotInput) {
        self.sync_clock(now);
        match input {
            RobotInput::Connected {
                session,
                robot,
                controller,
            } => self.on_connected(now, session, robot, controller),
            RobotInput::Disconnected { reason } => {
                self.link_lost = true;
                if self.is_busy() {
                    self.fail_run(
                        now,
                        format!(
                            "the link to the bridge was lost mid-run ({reason}): {}",
                            super::stop::bridge_unreachable()
                        ),
                    );
                }
                self.imu.clear();
                self.say(now, Level::Error, format!("disconnected: {reason}"));
            }
            RobotInput::MoveDone {
                encoders,
                reached,
                time,
            } => {
                self.encoders = encoders;
                if std::mem::take(&mut self.expect_stray_move_done) && self.waiting != Waiting::Move
                {
                    return;
                }
                if !reached && !self.halting {
                    self.say(now, Level::Warn, "the move stopped short of its target");
                }
                if self.waiting == Waiting::Move {
                    self.motion_done(now, encoders, time);
                } else if let Some(Verify::Moving { .. }) = self.verify {
                    self.verify = Some(Verify::Settling { since: now });
                    self.verify_settle(now);
                }
            }
            RobotInput::Samples { samples, times } => self.handle_samples(now, samples, times),
            RobotInput::Imu {
                time: _,
                observation,
            } => {
                self.encoders = observation.encoders;
                self.imu.push(now, observation);
            }
            RobotInput::Encoders(e) => self.encoders = e,
            RobotInput::Status { state, message } => self.on_status(now, state, &message),
            RobotInput::Role { controller } => {
                if let Connection::Connected { session, .. } = &self.connection {
                    self.connection = Connection::Connected {
                        session: session.clone(),
                        controller,
                    };
                }
                if controller {
                    self.say(now, Level::Info, "this page is in control of the robot now");
                } else {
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
            RobotInput::Stopped {
                encoders,
                reason,
                confirmed,
            } => {
                if !confirmed {
                    self.say(
                        now,
                        Level::Error,
                        format!(
                            "STOP NOT CONFIRMED by the robot: {reason}. The head may still move: \
                             check it, and stop it at the robot"
                        ),
                    );
                }
                self.encoders = encoders;
                if self.halting {
                    // The answer to this page's own halt: the move ends where the head
                    // stopped, and the run stays paused.
                    self.halting = false;
                    if self.waiting == Waiting::Move {
                        self.expect_stray_move_done = true;
                        self.motion_done(now, encoders, None);
                    }
                    self.say(now, Level::Info, format!("head stopped ({reason})"));
                } else if self.is_busy() {
                    self.fail_run(now, format!("the robot stopped: {reason}"));
                }
            }
            RobotInput::ZeroApplied { offsets } => self.on_zero_applied(now, offsets),
            RobotInput::Error { message } => {
                self.say(now, Level::Error, message.clone());
                if self.is_busy() {
                    self.fail_run(now, format!("robot error: {message}"));
                }
            }
        }
    }

    fn on_connected(
        &mut self,
        now: f64,
        session: String,
        robot: Option<headcal_core::protocol::RobotDescription>,
        controller: bool,
    ) {
        if let Some(r) = &robot {
            self.config.head = r.head;
            self.config.limits = r.limits;
            self.config.imu = r.imu;
            self.config.noise = r.noise;
            // The chain check runs before the method on a robot; the time-optimal design
            // plans with its speeds and IMU rate.
            let robot_config = headcal_core::MethodConfig::for_robot(r, 1);
            self.config.chain_check = robot_config.chain_check;
            self.config.timing = robot_config.timing;
        }
        self.robot = robot;
        let name = self.robot_name();
        // Another robot: its result means nothing here. The same robot on a new session:
        // the result stays to read and export, never to move (ResultOrigin).
        if self
            .origin
            .as_ref()
            .is_some_and(|o| o.robot != name || o.mode != self.mode)
        {
            self.forget_result(now, "connected to another robot");
        }
        self.withdraw_confirmations(now, "a new connection");
        self.robot_zero = Joints::ZERO;
        self.own_applies = 0;
        self.stop_answer = None;
        self.stops_pressed = 0;
        self.imu.clear();
        self.say(
            now,
            Level::Info,
            format!("connected to {name} (session {session})"),
        );
        if std::mem::take(&mut self.link_lost) && !controller {
            self.say(
                now,
                Level::Warn,
                "reconnected after a lost link: this page only observes; taking control is yours to do (Request control)",
            );
        }
        self.connection = Connection::Connected {
            session,
            controller,
        };
    }

    /// What the live link's hello adds to [`RobotInput::Connected`] (called right after it).
    pub fn on_hello(&mut self, now: f64, hello: HelloInfo) {
        self.robot_zero = hello.zero;
        self.preset = hello.imu_preset;
        if let Some(p) = hello.imu_preset {
            self.say(
                now,
                Level::Info,
                format!("the robot's IMU is a {p} (its preset): the model choice auto fits what it needs"),
            );
        }
        if hello.watchdog_s.is_finite() && hello.watchdog_s > 0.0 {
            self.watchdog_s = hello.watchdog_s;
        }
        if let Some(run) = &hello.interrupted {
            self.say(now, Level::Warn, super::summary::interrupted_text(run));
        }
        self.interrupted = hello.interrupted;
    }

    /// The bridge's answer to this page's STOP.
    pub fn on_stop_answer(&mut self, now: f64, answer: StopAnswer) {
        match &answer {
            StopAnswer::Stopped => self.say(now, Level::Info, "STOP: the bridge stopped the head"),
            // Said, in red, with the `stopped` message itself (every console gets it).
            StopAnswer::Unconfirmed(_) => {}
            StopAnswer::Refused(why) => self.say(
                now,
                Level::Error,
                format!(
                    "STOP REFUSED by the bridge: {why}. The head was NOT stopped by this page: \
                     stop it from the controlling console, or Request control"
                ),
            ),
            StopAnswer::NotSent(why) => {
                self.say(now, Level::Error, format!("STOP NOT SENT: {why}"))
            }
        }
        self.stop_answer = Some(answer);
    }

    fn on_status(&mut self, now: f64, state: StatusState, message: &str) {
        let warn = state.ends_a_run() || state == StatusState::ImuStalled;
        let level = if warn { Level::Error } else { Level::Info };
        self.say(now, level, format!("bridge: {state}: {message}"));
        if state.ends_a_run() && self.is_busy() {
            let why = match state {
                StatusState::Watchdog => self.watchdog_words(now),
                _ => format!("the bridge reports {state}: {message}"),
            };
            self.fail_run(now, why);
        }
        if state == StatusState::ZeroApplied {
            if self.own_applies > 0 {
                self.own_applies -= 1;
            } else {
                // Another console changed the zero: every encoder value moved under us.
                self.forget_result(now, "another console applied a zero on this robot");
                self.withdraw_confirmations(now, "the robot's zero changed");
            }
        }
    }

    /// Why the bridge's watchdog stopped the head, in words: how long this page had been
    /// silent (the shell reports what it last sent through [`App::sent_at`]).
    fn watchdog_words(&self, now: f64) -> String {
        match self.last_sent {
            Some(t) => format!(
                "stopped by the bridge's watchdog: this page sent nothing for {:.1} s (the bridge allows {:.1} s during a move)",
                (now - t).max(0.0),
                self.watchdog_s
            ),
            None => format!(
                "stopped by the bridge's watchdog: this page was silent for over {:.1} s during a move",
                self.watchdog_s
            ),
        }
    }

    fn on_zero_applied(&mut self, now: f64, absolute: Joints) {
        // From now on encoders read raw + `absolute`, limits included.
        let shift = absolute - self.robot_zero;
        self.config.limits.min = self.config.limits.min + shift;
        self.config.limits.max = self.config.limits.max + shift;
        self.robot_zero = absolute;
        if self.mode == super::Mode::Live {
            self.own_applies += 1;
        }
        // What was applied: the determined joints' offsets (an undetermined one kept its zero).
        let offsets = self
            .report
            .as_ref()
            .and_then(|r| r.applicable_offsets())
            .unwrap_or(Joints::ZERO);
        self.applied = Some(AppliedZero {
            offsets,
            robot_zero: absolute,
            robot: self.robot_name(),
            session: self.session().unwrap_or_default().to_string(),
            unix_s: self.unix_at_zero + now,
        });
        self.say(
            now,
            Level::Info,
            "zero applied on the robot: its encoders read true angles now",
        );
        self.withdraw_confirmations(now, "the zero was applied (the limits' numbers changed)");
    }

    /// The move in flight ended at `encoders`, at `time` on the robot's clock where the
    /// reply says (else the robot's clock as the link last saw it, run on). A refused end is
    /// the core's to say: it ends the run with its stop. The run's clock is the robot's less
    /// the page's pauses (a real robot's clock and the page's both run in real time; the
    /// offline robot runs on the page's): a paused step is not the run's time.
    fn motion_done(&mut self, now: f64, encoders: Joints, time: Option<f64>) {
        self.waiting = Waiting::Nothing;
        let t = self.core_now(now);
        let shift = self.core_clock.paused_total();
        if let Some(c) = self.calibration.as_mut() {
            let time = time.map_or_else(|| self.link.robot_time(t), |s| s - shift);
            self.link
                .handle_reply(c, t, LinkReply::MoveDone { time, encoders });
        }
        self.pump(now);
    }

    /// Samples for the calibration (each at the robot's time in `times`, where the reply
    /// stamps them) or for Verify. The core asks again for the ones it refused.
    pub(super) fn handle_samples(&mut self, now: f64, samples: Vec<Observation>, times: Vec<f64>) {
        if let Some(obs) = samples.last() {
            self.encoders = obs.encoders;
        }
        if let Waiting::Samples { .. } = self.waiting {
            self.waiting = Waiting::Nothing;
            let t = self.core_now(now);
            let shift = self.core_clock.paused_total();
            let Some(cal) = self.calibration.as_mut() else {
                return;
            };
            let at = self.link.robot_time(t);
            let stamped = samples
                .into_iter()
                .enumerate()
                .map(|(k, o)| (times.get(k).map_or(at, |s| s - shift), o))
                .collect();
            self.link.handle_reply(cal, t, LinkReply::Samples(stamped));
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
