//! Step, Run, Pause, Abort and Stop, and driving the core's calibration between them.

use super::{App, Level, RunState, Verify, Waiting, verdict_text};
use crate::robot::RobotRequest;
use headcal_core::{Calibration, Command, Event, Verdict};

impl App {
    pub(super) fn begin(&mut self, now: f64, run: RunState) -> Result<(), String> {
        if let Some(why) = self.motion_blocked(now) {
            self.say(now, Level::Warn, format!("cannot start: {why}"));
            return Err(why);
        }
        if self.is_busy() {
            return Err("busy".into());
        }
        self.calibration = Some(Calibration::new(self.method, self.config.clone()));
        self.iterations.clear();
        self.report = None;
        self.verify = None;
        self.zero_applied = None;
        self.exported = false;
        self.truth_revealed = false;
        self.waiting = Waiting::Nothing;
        self.started_at = Some(now);
        self.finished_at = None;
        self.run = run;
        self.say(
            now,
            Level::Info,
            format!("calibration started: {}", self.method),
        );
        self.pump(now);
        Ok(())
    }

    /// One iteration: start a calibration if none is under way, else resume until the next.
    pub fn step(&mut self, now: f64) -> Result<(), String> {
        self.drive(now, RunState::Stepping)
    }

    /// Run to the end (or resume).
    pub fn run_all(&mut self, now: f64) -> Result<(), String> {
        self.drive(now, RunState::Running)
    }

    /// Starts a calibration driven as `mode` (Stepping or Running), or switches the one under
    /// way to it.
    fn drive(&mut self, now: f64, mode: RunState) -> Result<(), String> {
        match self.run {
            RunState::Idle | RunState::Finished => self.begin(now, mode),
            current if current == mode => Ok(()),
            _ => {
                self.run = mode;
                self.pump(now);
                Ok(())
            }
        }
    }

    pub fn pause(&mut self) {
        if matches!(self.run, RunState::Running | RunState::Stepping) {
            self.run = RunState::Paused;
        }
    }

    /// Ends the calibration; the robot is told to stop at once.
    pub fn abort(&mut self, now: f64) {
        if let Some(c) = self.calibration.as_mut().filter(|c| !c.is_finished()) {
            c.abort();
            self.waiting = Waiting::Nothing;
            // Nothing queued may reach the robot after the stop.
            self.outbox
                .retain(|r| !matches!(r, RobotRequest::Move { .. } | RobotRequest::Sample { .. }));
            // The core's next command is Stop: send it now, paused or not.
            self.drain_commands(now, true);
            self.say(now, Level::Warn, "calibration aborted: head stopped");
        }
    }

    /// The red button: stop all motion now, whatever is going on.
    pub fn stop_now(&mut self, now: f64) {
        self.abort(now);
        if matches!(
            self.verify,
            Some(Verify::Moving { .. } | Verify::Sampling { .. })
        ) {
            self.verify = None;
        }
        if !self.outbox.contains(&RobotRequest::Stop) {
            self.outbox.push_back(RobotRequest::Stop);
        }
        self.say(now, Level::Warn, "STOP sent");
    }

    /// Drives the calibration: polls commands while allowed, then shows its events.
    pub(super) fn pump(&mut self, now: f64) {
        let allowed = matches!(self.run, RunState::Running | RunState::Stepping);
        self.drain_commands(now, allowed);
    }

    pub(super) fn drain_commands(&mut self, now: f64, allowed: bool) {
        loop {
            self.drain_events(now);
            let Some(cal) = self.calibration.as_mut() else {
                return;
            };
            let may_poll = (allowed && matches!(self.run, RunState::Running | RunState::Stepping))
                || cal.has_ended();
            if self.waiting != Waiting::Nothing || !may_poll {
                return;
            }
            match cal.poll_command() {
                Some(Command::MoveTo { target }) => {
                    self.waiting = Waiting::Move;
                    self.outbox.push_back(RobotRequest::Move { target });
                }
                Some(Command::Sample { count }) => {
                    self.waiting = Waiting::Samples { count };
                    self.outbox.push_back(RobotRequest::Sample { count });
                }
                Some(Command::Stop) => self.outbox.push_back(RobotRequest::Stop),
                None => {
                    self.drain_events(now);
                    return;
                }
            }
        }
    }

    pub(super) fn drain_events(&mut self, now: f64) {
        let Some(cal) = self.calibration.as_mut() else {
            return;
        };
        let mut events = Vec::new();
        while let Some(e) = cal.poll_event() {
            events.push(e);
        }
        for e in events {
            match e {
                Event::Iteration(it) => {
                    if self.run == RunState::Stepping && !it.verdict.is_final() {
                        self.run = RunState::Paused;
                    }
                    self.iterations.push(it);
                }
                Event::Warning { message } => self.say(now, Level::Warn, message),
                Event::Stalled { waiting_for, .. } => self.say(
                    now,
                    Level::Error,
                    format!("stalled: waiting for {waiting_for}"),
                ),
                Event::Finished(report) => {
                    let level = match report.verdict {
                        Verdict::Converged { .. } => Level::Info,
                        Verdict::Aborted => Level::Warn,
                        _ => Level::Error,
                    };
                    self.say(
                        now,
                        level,
                        format!("finished: {}", verdict_text(&report.verdict)),
                    );
                    self.report = Some(*report);
                    self.run = RunState::Finished;
                    self.finished_at = Some(now);
                    self.truth_revealed = true;
                    self.waiting = Waiting::Nothing;
                }
            }
        }
    }

    /// Called every frame: timeouts, and resuming after a Step.
    pub fn tick(&mut self, now: f64) {
        if let Some(c) = self.calibration.as_mut() {
            if c.poll_timeout().is_some_and(|t| now >= t) {
                c.handle_timeout(now);
            }
        }
        self.pump(now);
    }

    pub(super) fn fail_run(&mut self, now: f64, why: String) {
        self.say(now, Level::Error, why);
        if let Some(c) = self.calibration.as_mut().filter(|c| !c.is_finished()) {
            c.abort();
            self.waiting = Waiting::Nothing;
            self.drain_commands(now, true);
        }
        if matches!(
            self.verify,
            Some(Verify::Moving { .. } | Verify::Sampling { .. })
        ) {
            self.verify = None;
        }
    }
}
