//! The console's state machine: plain Rust, no DOM, no clock, no socket.
//!
//! It holds the connection state, the safety checks, the calibration being driven and its
//! history, and turns button presses and robot inputs into [`RobotRequest`]s that the shell
//! carries to the offline robot or the bridge. Because it is plain data it is tested natively
//! and in the browser alike, and the DOM is only ever a view of it.
//!
//! Driving follows the core's contract (`headcal_core::procedure`): one command is in flight
//! at a time; Step drives until the next [`Event::Iteration`]; Pause lets the command in
//! flight finish and then polls no more; Abort and Stop act at once, whatever the state.

use crate::monitor::{ImuMonitor, ImuStatus};
use crate::robot::{RobotInput, RobotRequest};
use headcal_core::protocol::RobotDescription;
use headcal_core::sim::SimConfig;
use headcal_core::{
    Calibration, CalibrationReport, Command, Event, IterationEvent, Joints, Method, MethodConfig,
    Observation, Verdict,
};
use std::collections::VecDeque;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The simulated head inside the page.
    Offline,
    /// A robot behind `headcal serve`.
    Live,
}

/// Where the link to the robot stands; always on screen.
#[derive(Clone, Debug, PartialEq)]
pub enum Connection {
    Disconnected,
    Connecting {
        attempt: u32,
    },
    Connected {
        session: String,
        controller: bool,
    },
    /// The link dropped; the client tries again at `retry_at` (page clock, seconds).
    Reconnecting {
        attempt: u32,
        retry_at: f64,
        reason: String,
    },
    /// Given up, or refused (bad token, wrong version): needs the technician.
    Failed {
        reason: String,
    },
}

impl Connection {
    pub fn is_connected(&self) -> bool {
        matches!(self, Connection::Connected { .. })
    }

    pub fn label(&self) -> String {
        match self {
            Connection::Disconnected => "not connected".into(),
            Connection::Connecting { attempt: 0 } => "connecting…".into(),
            Connection::Connecting { attempt } => format!("connecting (attempt {})…", attempt + 1),
            Connection::Connected {
                session,
                controller: true,
            } => format!("connected · {session} · in control"),
            Connection::Connected {
                session,
                controller: false,
            } => format!("connected · {session} · observing only"),
            Connection::Reconnecting { reason, .. } => {
                format!("link lost ({reason}); reconnecting")
            }
            Connection::Failed { reason } => format!("failed: {reason}"),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunState {
    /// No calibration yet (or a new one may start).
    Idle,
    Running,
    /// Driving until the next iteration, then pausing.
    Stepping,
    Paused,
    Finished,
}

/// What the robot owes the console for the request in flight.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Waiting {
    Nothing,
    Move,
    Samples { count: usize },
}

/// The check after calibration: at the estimated zero pose the head must read upright.
#[derive(Clone, Debug, PartialEq)]
pub enum Verify {
    Moving { target: Joints },
    Sampling { count: usize },
    Done(VerifyResult),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VerifyResult {
    pub r33: f64,
    pub residual: f64,
    /// The residual norm a truly upright head stays under (3 sigma for these samples).
    pub floor: f64,
    pub samples: usize,
    pub pass: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    Info,
    Warn,
    Error,
}

#[derive(Clone, Debug, PartialEq)]
pub struct LogLine {
    pub time: f64,
    pub level: Level,
    pub text: String,
}

/// Samples taken at the zero pose to verify.
pub const VERIFY_SAMPLES: usize = 40;

pub struct App {
    pub mode: Mode,
    pub connection: Connection,
    pub robot: Option<RobotDescription>,
    pub method: Method,
    /// The configuration every calibration starts from (robot's limits, IMU, noise).
    pub config: MethodConfig,
    pub workspace_clear: bool,
    pub limits_confirmed: bool,
    pub imu: ImuMonitor,
    pub run: RunState,
    calibration: Option<Calibration>,
    waiting: Waiting,
    pub iterations: Vec<IterationEvent>,
    pub report: Option<CalibrationReport>,
    pub verify: Option<Verify>,
    pub zero_applied: Option<Joints>,
    pub exported: bool,
    /// Offline: the simulator's truth, shown only once a run has finished.
    hidden_truth: Option<Joints>,
    pub truth_revealed: bool,
    pub encoders: Joints,
    pub started_at: Option<f64>,
    pub finished_at: Option<f64>,
    pub log: Vec<LogLine>,
    outbox: VecDeque<RobotRequest>,
}

impl Default for App {
    fn default() -> Self {
        App::new(Mode::Offline)
    }
}

impl App {
    pub fn new(mode: Mode) -> Self {
        App {
            mode,
            connection: Connection::Disconnected,
            robot: None,
            method: Method::Designed,
            config: MethodConfig {
                samples_per_pose: 10,
                ..MethodConfig::default()
            },
            workspace_clear: false,
            limits_confirmed: false,
            imu: ImuMonitor::default(),
            run: RunState::Idle,
            calibration: None,
            waiting: Waiting::Nothing,
            iterations: Vec::new(),
            report: None,
            verify: None,
            zero_applied: None,
            exported: false,
            hidden_truth: None,
            truth_revealed: false,
            encoders: Joints::ZERO,
            started_at: None,
            finished_at: None,
            log: Vec::new(),
            outbox: VecDeque::new(),
        }
    }

    pub fn say(&mut self, now: f64, level: Level, text: impl Into<String>) {
        self.log.push(LogLine {
            time: now,
            level,
            text: text.into(),
        });
        if self.log.len() > 200 {
            self.log.remove(0);
        }
    }

    /// The next request for the robot, in order.
    pub fn poll_request(&mut self) -> Option<RobotRequest> {
        self.outbox.pop_front()
    }

    /// The offline demo's robot is "connected" as soon as it exists.
    pub fn connect_offline(&mut self, now: f64, sim: &SimConfig) {
        self.mode = Mode::Offline;
        self.config.head = sim.head;
        self.config.limits = sim.limits;
        self.config.imu = sim.imu;
        self.config.noise = sim.noise;
        self.hidden_truth = Some(sim.offsets);
        self.truth_revealed = false;
        self.imu.clear();
        self.connection = Connection::Connected {
            session: "offline demo".into(),
            controller: true,
        };
        self.say(
            now,
            Level::Info,
            "simulated head ready (offsets hidden until the run ends)",
        );
    }

    pub fn truth(&self) -> Option<Joints> {
        self.hidden_truth.filter(|_| self.truth_revealed)
    }

    pub fn is_calibrating(&self) -> bool {
        self.calibration.as_ref().is_some_and(|c| !c.is_finished())
    }

    pub fn is_busy(&self) -> bool {
        self.is_calibrating()
            || matches!(
                self.verify,
                Some(Verify::Moving { .. } | Verify::Sampling { .. })
            )
    }

    pub fn imu_status(&self, now: f64) -> ImuStatus {
        self.imu.status(now, &self.config.noise, self.config.imu)
    }

    /// Why nothing may move yet, if anything: the workflow's steps 1 to 3.
    pub fn motion_blocked(&self, now: f64) -> Option<String> {
        match &self.connection {
            Connection::Connected {
                controller: false, ..
            } => {
                return Some("another client controls the robot".into());
            }
            Connection::Connected { .. } => {}
            _ => return Some("not connected".into()),
        }
        if let Some(why) = self.imu_status(now).why_not_still() {
            return Some(why);
        }
        if !self.workspace_clear {
            return Some("confirm the workspace is clear".into());
        }
        if !self.limits_confirmed {
            return Some("confirm the joint limits".into());
        }
        None
    }

    fn begin(&mut self, now: f64, run: RunState) -> Result<(), String> {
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
        match self.run {
            RunState::Paused | RunState::Running => {
                self.run = RunState::Stepping;
                self.pump(now);
                Ok(())
            }
            RunState::Stepping => Ok(()),
            RunState::Idle | RunState::Finished => self.begin(now, RunState::Stepping),
        }
    }

    /// Run to the end (or resume).
    pub fn run_all(&mut self, now: f64) -> Result<(), String> {
        match self.run {
            RunState::Paused | RunState::Stepping => {
                self.run = RunState::Running;
                self.pump(now);
                Ok(())
            }
            RunState::Running => Ok(()),
            RunState::Idle | RunState::Finished => self.begin(now, RunState::Running),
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

    /// Moves to the estimated zero pose and samples there: upright, at the noise floor?
    pub fn start_verify(&mut self, now: f64) -> Result<(), String> {
        let target = self
            .report
            .as_ref()
            .and_then(|r| r.zero_pose)
            .ok_or("no estimate to verify")?;
        if let Some(why) = self.motion_blocked(now) {
            return Err(why);
        }
        if self.is_busy() {
            return Err("busy".into());
        }
        if let Err(e) = self.config.limits.check(target) {
            let why = format!("the zero pose is outside the limits: {e}");
            self.say(now, Level::Error, why.clone());
            return Err(why);
        }
        self.verify = Some(Verify::Moving { target });
        self.outbox.push_back(RobotRequest::Move { target });
        self.say(
            now,
            Level::Info,
            "verifying: moving to the estimated zero pose",
        );
        Ok(())
    }

    pub fn apply_zero(&mut self, now: f64) -> Result<(), String> {
        let passed = matches!(
            self.verify,
            Some(Verify::Done(VerifyResult { pass: true, .. }))
        );
        if !passed {
            return Err("verify first".into());
        }
        let offsets = self
            .report
            .as_ref()
            .and_then(|r| r.offsets)
            .ok_or("no estimate")?;
        self.outbox.push_back(RobotRequest::ApplyZero { offsets });
        self.say(now, Level::Info, "applying the zero on the robot");
        Ok(())
    }

    /// Drives the calibration: polls commands while allowed, then shows its events.
    fn pump(&mut self, now: f64) {
        let allowed = matches!(self.run, RunState::Running | RunState::Stepping);
        self.drain_commands(now, allowed);
    }

    fn drain_commands(&mut self, now: f64, allowed: bool) {
        loop {
            self.drain_events(now);
            let Some(cal) = self.calibration.as_mut() else {
                return;
            };
            let may_poll = (allowed && matches!(self.run, RunState::Running | RunState::Stepping))
                || cal.is_finished();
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

    fn drain_events(&mut self, now: f64) {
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
                let fatal = matches!(state.as_str(), "watchdog" | "link_lost" | "shutdown");
                let warn = fatal || state == "imu_stalled";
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

    fn handle_samples(&mut self, now: f64, samples: Vec<Observation>) {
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
                    "verify {}: r33 {:.4}, residual {:.4} (floor {:.4})",
                    if r.pass { "passed" } else { "FAILED" },
                    r.r33,
                    r.residual,
                    r.floor
                );
                let level = if r.pass { Level::Info } else { Level::Error };
                self.say(now, level, text);
            }
        }
    }

    fn verify_result(&self, samples: &[Observation]) -> VerifyResult {
        let n = samples.len().max(1);
        let mut up = nalgebra::Vector3::zeros();
        for s in samples {
            up += s.imu.up();
        }
        up /= n as f64;
        let head = self.config.head;
        let res = head.upright_residual(&up);
        let residual = res[0].hypot(res[1]);
        let r33 = up.z / up.norm().max(1e-12);
        let floor = 3.0 * (self.config.noise.entry_variance(self.config.imu) / n as f64).sqrt();
        VerifyResult {
            r33,
            residual,
            floor,
            samples: samples.len(),
            pass: residual <= floor && r33 > 0.99,
        }
    }

    fn fail_run(&mut self, now: f64, why: String) {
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

    /// What to add to the encoders to draw the true angles: nothing once the zero is
    /// applied (the encoders then read true angles), else the newest estimate.
    pub fn view_offset(&self) -> Joints {
        if self.zero_applied.is_some() {
            Joints::ZERO
        } else {
            self.estimate().unwrap_or(Joints::ZERO)
        }
    }

    /// The newest estimate, for the 3D view and the results panel.
    pub fn estimate(&self) -> Option<Joints> {
        self.report
            .as_ref()
            .and_then(|r| r.offsets)
            .or_else(|| self.iterations.iter().rev().find_map(|i| i.estimate))
    }

    pub fn last_iteration(&self) -> Option<&IterationEvent> {
        self.iterations.last()
    }
}

/// A verdict in words, for the log and the results.
pub fn verdict_text(v: &Verdict) -> String {
    match v {
        Verdict::Running { reason } => format!("running: {reason}"),
        Verdict::Converged { reason } => format!("converged: {reason}"),
        Verdict::NotConverged { reason } => format!("not converged: {reason}"),
        Verdict::Aborted => "aborted".into(),
        Verdict::Failed { reason } => format!("failed: {reason}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::OfflineRobot;

    /// Drives app and offline robot together on a fake clock, as the shell does per frame.
    pub fn drive(
        app: &mut App,
        robot: &mut OfflineRobot,
        t: &mut f64,
        until: impl Fn(&App, f64) -> bool,
    ) {
        for _ in 0..100_000 {
            if until(app, *t) {
                return;
            }
            *t += 1.0 / 60.0;
            while let Some(r) = app.poll_request() {
                robot.handle(*t, r);
            }
            for i in robot.tick(*t) {
                app.handle(*t, i);
            }
            app.tick(*t);
        }
        panic!("condition never reached");
    }

    fn ready() -> (App, OfflineRobot, f64) {
        let sim = SimConfig::random(7, 0.3);
        let mut app = App::new(Mode::Offline);
        let mut robot = OfflineRobot::new(sim.clone());
        app.connect_offline(0.0, &sim);
        let mut t = 0.0;
        drive(&mut app, &mut robot, &mut t, |a, _| a.imu.len() >= 20);
        app.workspace_clear = true;
        app.limits_confirmed = true;
        (app, robot, t)
    }

    #[test]
    fn nothing_moves_before_the_checks_pass() {
        let sim = SimConfig::default();
        let mut app = App::new(Mode::Offline);
        assert!(app.step(0.0).is_err());
        app.connect_offline(0.0, &sim);
        assert!(app.run_all(0.0).unwrap_err().contains("IMU"));
        assert!(app.poll_request().is_none());
    }

    #[test]
    fn step_pauses_after_each_iteration_and_run_finishes_near_truth() {
        let (mut app, mut robot, mut t) = ready();
        app.step(t).unwrap();
        drive(&mut app, &mut robot, &mut t, |a, _| {
            a.run == RunState::Paused
        });
        assert_eq!(app.iterations.len(), 1);
        assert!(app.truth().is_none(), "truth stays hidden mid-run");
        app.step(t).unwrap();
        drive(&mut app, &mut robot, &mut t, |a, _| {
            a.run == RunState::Paused || a.run == RunState::Finished
        });
        assert_eq!(app.iterations.len(), 2);
        app.run_all(t).unwrap();
        drive(&mut app, &mut robot, &mut t, |a, _| {
            a.run == RunState::Finished
        });
        let r = app.report.clone().unwrap();
        assert!(r.verdict.is_success(), "{:?}", r.verdict);
        let (est, sig, truth) = (r.offsets.unwrap(), r.sigma.unwrap(), app.truth().unwrap());
        for i in 0..3 {
            assert!((est.get(i) - truth.get(i)).abs() < 4.0 * sig.get(i) + 1e-3);
        }
        // Verify, then apply the zero.
        assert!(app.apply_zero(t).is_err());
        assert!(
            app.start_verify(t).is_err(),
            "the head has just moved: not still yet"
        );
        drive(&mut app, &mut robot, &mut t, |a, now| {
            a.motion_blocked(now).is_none()
        });
        app.start_verify(t).unwrap();
        drive(&mut app, &mut robot, &mut t, |a, _| {
            matches!(a.verify, Some(Verify::Done(_)))
        });
        let Some(Verify::Done(v)) = app.verify else {
            unreachable!()
        };
        assert!(v.pass, "{v:?}");
        app.apply_zero(t).unwrap();
        drive(&mut app, &mut robot, &mut t, |a, _| {
            a.zero_applied.is_some()
        });
    }

    #[test]
    fn abort_stops_the_head_at_once() {
        let (mut app, mut robot, mut t) = ready();
        app.run_all(t).unwrap();
        drive(&mut app, &mut robot, &mut t, |a, _| a.iterations.len() >= 2);
        app.abort(t);
        assert_eq!(app.poll_request(), Some(RobotRequest::Stop));
        assert_eq!(app.run, RunState::Finished);
        assert_eq!(app.report.as_ref().unwrap().verdict, Verdict::Aborted);
        assert!(app.poll_request().is_none());
    }

    #[test]
    fn a_robot_error_mid_run_ends_it_with_the_error_shown() {
        let (mut app, mut robot, mut t) = ready();
        app.run_all(t).unwrap();
        drive(&mut app, &mut robot, &mut t, |a, _| {
            !a.iterations.is_empty()
        });
        app.handle(
            t,
            RobotInput::Error {
                message: "limit exceeded".into(),
            },
        );
        assert_eq!(app.run, RunState::Finished);
        assert!(
            app.log
                .iter()
                .any(|l| l.level == Level::Error && l.text.contains("limit exceeded"))
        );
        app.handle(
            t,
            RobotInput::Disconnected {
                reason: "closed".into(),
            },
        );
        assert!(app.log.iter().any(|l| l.text.contains("disconnected")));
    }

    #[test]
    fn the_bridge_watchdog_ends_a_run() {
        let (mut app, mut robot, mut t) = ready();
        app.run_all(t).unwrap();
        drive(&mut app, &mut robot, &mut t, |a, _| {
            !a.iterations.is_empty()
        });
        app.handle(
            t,
            RobotInput::Status {
                state: "watchdog".into(),
                message: "controller silent: head stopped".into(),
            },
        );
        assert_eq!(app.run, RunState::Finished);
        assert!(app.log.iter().any(|l| l.text.contains("bridge: watchdog")));
        app.handle(
            t,
            RobotInput::Status {
                state: "imu_ok".into(),
                message: "back".into(),
            },
        );
        assert_eq!(app.log.last().unwrap().level, Level::Info);
    }
}
