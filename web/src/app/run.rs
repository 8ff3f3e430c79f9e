//! Step, Run, Pause, Abort and Stop, and driving the core's calibration between them.

use super::{App, AppError, Level, Mode, RunState, Verify, Waiting, verdict_text};
use crate::robot::RobotRequest;
use headcal_core::procedure::{LinkDriver, LinkRequest, MAX_SAMPLES_PER_COMMAND};
use headcal_core::{Calibration, Event, Verdict};

impl App {
    pub(super) fn begin(&mut self, now: f64, run: RunState) -> Result<(), AppError> {
        if let Some(why) = self.start_blocked(now) {
            self.say(now, Level::Warn, format!("cannot start: {why}"));
            return Err(why);
        }
        if self.is_busy() {
            return Err(AppError::Busy("busy"));
        }
        let config = self.run_config()?;
        let what = if self.method == headcal_core::Method::Designed {
            let target = match self.form.target() {
                Some(t) => format!(", time-optimal to ±{t}° (1σ)"),
                None => format!(", {} samples per pose", config.samples_per_pose),
            };
            format!("{} (model {}{target})", self.method, config.model.set)
        } else {
            self.method.to_string()
        };
        self.calibration = Some(Calibration::new(self.method, config));
        self.link = LinkDriver::new(MAX_SAMPLES_PER_COMMAND);
        self.check_step = None;
        self.iterations.clear();
        self.report = None;
        self.origin = Some(self.origin_here());
        self.verify = None;
        self.applied = None;
        self.exported = false;
        self.truth_revealed = false;
        self.waiting = Waiting::Nothing;
        self.halting = false;
        self.pause_reason = None;
        self.end_reason = None;
        self.core_clock = Default::default();
        self.started_at = Some(now);
        self.finished_at = None;
        self.run = run;
        self.say(now, Level::Info, format!("calibration started: {what}"));
        self.pump(now);
        Ok(())
    }

    /// One iteration: start a calibration if none is under way, else resume until the next.
    pub fn step(&mut self, now: f64) -> Result<(), AppError> {
        self.drive(now, RunState::Stepping)
    }

    /// Run to the end (or resume).
    pub fn run_all(&mut self, now: f64) -> Result<(), AppError> {
        self.drive(now, RunState::Running)
    }

    /// Starts a calibration driven as `mode` (Stepping or Running), or switches the one under
    /// way to it. Resuming needs control and both confirmations; after a halt (a withdrawn
    /// confirmation stopped the head) also a still head, as a start does.
    fn drive(&mut self, now: f64, mode: RunState) -> Result<(), AppError> {
        match self.run {
            RunState::Idle | RunState::Finished => self.begin(now, mode),
            current if current == mode => Ok(()),
            _ => {
                let halted = self.pause_reason.is_some() && self.run == RunState::Paused;
                let blocked = if halted {
                    self.motion_blocked(now)
                } else {
                    self.control_blocked()
                        .or_else(|| self.confirmations_missing())
                };
                if let Some(why) = blocked {
                    self.say(now, Level::Warn, format!("cannot resume: {why}"));
                    return Err(AppError::Blocked(why));
                }
                if self.halting {
                    return Err(AppError::Stopping);
                }
                if self.run == RunState::Paused {
                    self.say(now, Level::Info, "resumed");
                }
                self.pause_reason = None;
                self.run = mode;
                self.sync_clock(now);
                self.pump(now);
                Ok(())
            }
        }
    }

    /// Pauses after the command in flight.
    pub fn pause(&mut self, now: f64) {
        if matches!(self.run, RunState::Running | RunState::Stepping) {
            self.run = RunState::Paused;
            self.say(
                now,
                Level::Info,
                "paused: the move or sampling in flight finishes, then nothing more is asked",
            );
        }
    }

    /// Pauses a run and stops the head now, because `why` (a confirmation was withdrawn).
    /// A move cut short ends where the head stopped; the run can resume from there.
    pub(super) fn halt(&mut self, now: f64, why: &str) {
        if self.verify.as_ref().is_some_and(Verify::in_progress) {
            self.verify = None;
            self.push_stop();
            self.say(
                now,
                Level::Warn,
                format!("verify cancelled: {why}; head stopped"),
            );
        }
        if !self.is_calibrating() {
            return;
        }
        self.run = RunState::Paused;
        self.pause_reason = Some(why.to_string());
        if self.waiting == Waiting::Move {
            self.halting = true;
            self.push_stop();
        }
        self.say(
            now,
            Level::Warn,
            format!("run paused: {why}; the head was stopped. Tick it again, then Run to go on"),
        );
    }

    fn push_stop(&mut self) {
        self.outbox
            .retain(|r| !matches!(r, RobotRequest::Move { .. } | RobotRequest::Sample { .. }));
        if !self.outbox.contains(&RobotRequest::Stop) {
            self.outbox.push_front(RobotRequest::Stop);
        }
    }

    /// Ends the calibration; the robot is told to stop at once.
    pub fn abort(&mut self, now: f64) {
        self.end_run(now, "aborted on this page (Abort)");
    }

    fn end_run(&mut self, now: f64, why: &str) {
        if let Some(c) = self.calibration.as_mut().filter(|c| !c.is_finished()) {
            self.link.abort(c);
            self.waiting = Waiting::Nothing;
            self.halting = false;
            self.end_reason.get_or_insert_with(|| why.to_string());
            // Nothing queued may reach the robot after the stop.
            self.outbox
                .retain(|r| !matches!(r, RobotRequest::Move { .. } | RobotRequest::Sample { .. }));
            // The core's next command is Stop: send it now, paused or not.
            self.drain_commands(now, true);
            self.say(now, Level::Warn, format!("calibration ended: {why}"));
        }
    }

    /// The red button: stop all motion now, whatever is going on. An observer's STOP is
    /// sent too: the bridge decides, and its answer is shown. [`App::press_stop`], then
    /// [`App::settle_stop`]; the shell carries the STOP out between the two, so that the
    /// frame leaves before the run's partial report is built.
    pub fn stop_now(&mut self, now: f64) {
        self.press_stop(now);
        self.settle_stop(now);
    }

    /// The first half of a STOP, quick: the STOP queued ahead of everything (a move or
    /// sample queued before it never goes), counted as pressed, and said.
    pub fn press_stop(&mut self, now: f64) {
        self.stop_answer = None;
        let unreachable = self.stop_unreachable();
        self.outbox.retain(|r| {
            !matches!(
                r,
                RobotRequest::Stop | RobotRequest::Move { .. } | RobotRequest::Sample { .. }
            )
        });
        // A live link that is down keeps it for its next connection; with no robot at all
        // (offline) nothing ever carries it.
        if unreachable.is_none() || self.mode == Mode::Live {
            self.outbox.push_front(RobotRequest::Stop);
            self.stops_pressed += 1;
        }
        match unreachable {
            // Nothing carries it now: say so where the technician looks, not only in the log.
            Some(why) => self.not_sent(now, &RobotRequest::Stop, &why),
            None => self.say(now, Level::Warn, "STOP sent"),
        }
    }

    /// The second half of a STOP: the run ends (the core builds its partial report, which
    /// may take a while) and a verify in progress is dropped. The core's own stop is not
    /// sent again when the pressed one went (or is queued) already.
    pub fn settle_stop(&mut self, now: f64) {
        let queued = self.outbox.front() == Some(&RobotRequest::Stop);
        self.end_run(now, "STOP pressed on this page");
        if self.verify.as_ref().is_some_and(Verify::in_progress) {
            self.verify = None;
        }
        let mut first = queued;
        self.outbox.retain(|r| {
            if *r != RobotRequest::Stop {
                return true;
            }
            std::mem::replace(&mut first, false)
        });
    }

    /// The calibration's clock runs while a command is in flight or the run goes on.
    pub(super) fn sync_clock(&mut self, now: f64) {
        let frozen = self.run == RunState::Paused && self.waiting == Waiting::Nothing;
        self.core_clock.set_paused(now, frozen);
    }

    /// Page time as the calibration sees it (pauses left out).
    pub(super) fn core_now(&self, now: f64) -> f64 {
        self.core_clock.at(now)
    }

    /// Drives the calibration: polls commands while allowed, then shows its events.
    pub(super) fn pump(&mut self, now: f64) {
        let allowed = matches!(self.run, RunState::Running | RunState::Stepping);
        self.drain_commands(now, allowed);
        self.sync_clock(now);
    }

    pub(super) fn drain_commands(&mut self, now: f64, allowed: bool) {
        loop {
            self.drain_events(now);
            let Some(cal) = self.calibration.as_mut() else {
                return;
            };
            // A run that has ended may still owe the robot its stop (the core queues it with
            // the verdict): it is polled whatever the run state says.
            let may_poll = (allowed && matches!(self.run, RunState::Running | RunState::Stepping))
                || cal.has_ended();
            if self.waiting != Waiting::Nothing || !may_poll {
                return;
            }
            match self.link.poll_request(cal) {
                Some(LinkRequest::Move { target }) => {
                    self.waiting = Waiting::Move;
                    self.outbox.push_back(RobotRequest::Move { target });
                }
                Some(LinkRequest::Sample { count }) => {
                    self.waiting = Waiting::Samples { count };
                    self.outbox.push_back(RobotRequest::Sample { count });
                }
                Some(LinkRequest::Stop) => self.outbox.push_back(RobotRequest::Stop),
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
        while let Some(e) = self.link.poll_event(cal) {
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
                // The chain check before the method: its moves and its verdict in the log
                // (a failed check also ends the run with that verdict).
                Event::ChainCheck { message, passed } => {
                    let level = if passed == Some(false) {
                        Level::Error
                    } else {
                        Level::Info
                    };
                    // Without its "N samples" tail: the progress says how many are in.
                    self.check_step = passed.is_none().then(|| {
                        message
                            .rsplit_once(", ")
                            .map_or(message.clone(), |(m, _)| m.to_string())
                    });
                    self.say(now, level, message)
                }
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
                    let mut text = format!("finished: {}", verdict_text(&report.verdict));
                    if let (Verdict::Aborted, Some(why)) = (&report.verdict, &self.end_reason) {
                        text = format!("{text}: {why}");
                    }
                    self.say(now, level, text);
                    self.report = Some(*report);
                    self.run = RunState::Finished;
                    self.pause_reason = None;
                    self.finished_at = Some(now);
                    self.truth_revealed = true;
                    self.waiting = Waiting::Nothing;
                }
            }
        }
    }

    /// Called every frame and every keep-alive tick: timeouts, resuming after a Step, and
    /// Verify's wait for a still head.
    /// A paused run with nothing in flight has its clock stopped: no stall is reported.
    pub fn tick(&mut self, now: f64) {
        self.sync_clock(now);
        let core_now = self.core_now(now);
        if let Some(c) = self.calibration.as_mut() {
            if self.link.poll_timeout(c).is_some_and(|t| core_now >= t) {
                self.link.handle_timeout(c, core_now);
            }
        }
        self.verify_settle(now);
        self.pump(now);
    }

    /// Ends a run (and a verify in progress) because of something outside the page's
    /// control; `why` becomes the run's stated end.
    pub(super) fn fail_run(&mut self, now: f64, why: String) {
        self.say(now, Level::Error, why.clone());
        if self.is_calibrating() {
            self.end_reason = Some(why.clone());
            self.end_run(now, &why);
        }
        if self.verify.as_ref().is_some_and(Verify::in_progress) {
            self.verify = None;
        }
    }
}
