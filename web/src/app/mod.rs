//! The console's state machine: plain Rust, no DOM, no clock, no socket.
//!
//! It holds the connection state, the safety checks, the calibration being driven and its
//! history, and turns button presses and robot inputs into [`RobotRequest`]s that the shell
//! carries to the offline robot or the bridge. Because it is plain data it is tested natively
//! and in the browser alike, and the DOM is only ever a view of it.
//!
//! Driving follows the core's contract (`headcal_core::procedure`): one command is in flight
//! at a time; Step drives until the next [`Event::Iteration`](headcal_core::Event); Pause lets
//! the command in flight finish and then polls no more; Abort and Stop act at once, whatever
//! the state. Withdrawing a confirmation mid-run pauses the run and stops the head.
//!
//! A result is bound to the robot, session and zero it was computed in ([`ResultOrigin`]):
//! switching mode, another robot or a zero applied elsewhere forgets it, and nothing moves a
//! robot to a pose computed for another.
//!
//! Split by concern: [`state`] (the states and their words), `binding` (results bound to
//! their robot, the confirmations), `run` (Step, Run, Pause, Abort, Stop and driving the
//! core), `verify` (the check at the zero pose and applying it), `input` (what the robot
//! reports), [`summary`] (the result in honest words), [`fields`] (typed inputs, validated).

mod binding;
pub mod error;
pub mod fields;
mod input;
mod link;
pub mod model;
mod run;
mod state;
pub mod stop;
pub mod summary;
mod verify;

pub use binding::{AppliedZero, ResultOrigin};
pub use error::{AppError, FieldError};
pub use state::*;

use crate::monitor::{ImuMonitor, ImuStatus};
use crate::robot::RobotRequest;
use headcal_core::extended::ErrorModel;
use headcal_core::presets::ImuPreset;
use headcal_core::protocol::{InterruptedRun, RobotDescription};
use headcal_core::sim::SimConfig;
use headcal_core::{
    Calibration, CalibrationReport, IterationEvent, Joints, Method, MethodConfig, Verdict,
};
use std::collections::VecDeque;

pub struct App {
    pub mode: Mode,
    connection: Connection,
    pub robot: Option<RobotDescription>,
    /// The IMU preset the robot names (the offline demo's choice, or the bridge's robot
    /// description): with one, the model choice `auto` is what that IMU needs.
    pub preset: Option<ImuPreset>,
    method: Method,
    /// The configuration every calibration starts from (robot's limits, IMU, noise).
    pub config: MethodConfig,
    /// Set only through [`App::set_workspace_clear`] (withdrawing it pauses a run).
    pub workspace_clear: bool,
    /// Set only through [`App::set_limits_confirmed`].
    pub limits_confirmed: bool,
    pub imu: ImuMonitor,
    /// The typed fields (offline truth, seed, samples per pose) and their errors.
    pub form: fields::Form,
    pub run: RunState,
    calibration: Option<Calibration>,
    /// The calibration's requests to the robot and its replies: the core's one driver over
    /// a link, as `headcal calibrate --connect` runs it.
    link: headcal_core::procedure::LinkDriver,
    /// The chain check's move in progress, as the core said it (`None` outside the check).
    check_step: Option<String>,
    waiting: Waiting,
    /// A stop this page sent to halt a run (a withdrawn confirmation): its answer ends the
    /// move in flight without ending the run.
    halting: bool,
    /// Why the run is paused, when it is.
    pub pause_reason: Option<String>,
    /// Why the last run ended early (Abort, STOP, the watchdog, a lost link, ...).
    pub end_reason: Option<String>,
    core_clock: CoreClock,
    pub iterations: Vec<IterationEvent>,
    pub report: Option<CalibrationReport>,
    /// The robot, session and zero the result belongs to.
    pub origin: Option<ResultOrigin>,
    pub verify: Option<Verify>,
    /// The result's zero, once applied on the robot.
    pub applied: Option<AppliedZero>,
    /// The robot's zero now (protocol frame): encoders = raw + this. From the bridge's hello
    /// and every `zero_applied`.
    pub robot_zero: Joints,
    /// `apply_zero` requests sent and not yet broadcast back: a `zero_applied` status beyond
    /// these came from another console.
    own_applies: u32,
    exported: bool,
    /// Offline: the simulator's truth, shown only once a run has finished.
    hidden_truth: Option<Joints>,
    pub truth_revealed: bool,
    pub encoders: Joints,
    pub started_at: Option<f64>,
    pub finished_at: Option<f64>,
    /// The bridge's watchdog (seconds): the controller must send something this often
    /// during a move. The default until a hello says otherwise.
    pub watchdog_s: f64,
    /// A run the bridge says was interrupted before this page connected.
    interrupted: Option<InterruptedRun>,
    /// The answer to this page's last STOP, when it came from the bridge.
    pub stop_answer: Option<StopAnswer>,
    /// STOPs pressed on this page and not yet sent: the link matches the bridge's answer
    /// to these (not to the stops a run or a halt sends itself).
    stops_pressed: u32,
    /// A halted move's own `move_done` may still come after its `stopped`: not news.
    expect_stray_move_done: bool,
    /// The link to the robot was lost since the last connection: the next one says it
    /// observes until the technician takes control.
    link_lost: bool,
    /// When this page last sent the bridge anything (page time), as the live link reports.
    last_sent: Option<f64>,
    /// Unix time (seconds) at page time 0: the wall clock for exports. Set by the shell.
    unix_at_zero: f64,
    /// The newest lines said (at most [`LOG_KEPT`]).
    pub log: Vec<LogLine>,
    /// How many lines were ever said: lets a reader tell new lines from old ones even
    /// when the log has dropped its oldest.
    pub said: u64,
    outbox: VecDeque<RobotRequest>,
}

/// How many log lines the console keeps.
pub const LOG_KEPT: usize = 200;

/// The bridge's watchdog until its hello says (`SessionLimits::default()`).
pub const DEFAULT_WATCHDOG_S: f64 = 1.0;

/// The calibration's own clock: page time less the time spent paused with nothing in
/// flight, so a pause is never taken for a stalled robot.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct CoreClock {
    paused_since: Option<f64>,
    paused_total: f64,
}

impl CoreClock {
    /// Seconds of the pauses that have ended (no reply comes while the clock is stopped).
    fn paused_total(&self) -> f64 {
        self.paused_total
    }

    fn at(&self, now: f64) -> f64 {
        now - self.paused_total - self.paused_since.map_or(0.0, |s| (now - s).max(0.0))
    }

    fn set_paused(&mut self, now: f64, paused: bool) {
        match (self.paused_since, paused) {
            (None, true) => self.paused_since = Some(now),
            (Some(s), false) => {
                self.paused_total += (now - s).max(0.0);
                self.paused_since = None;
            }
            _ => {}
        }
    }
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
            preset: None,
            method: Method::Designed,
            config: MethodConfig {
                samples_per_pose: 10,
                ..MethodConfig::default()
            },
            workspace_clear: false,
            limits_confirmed: false,
            imu: ImuMonitor::default(),
            form: fields::Form::default(),
            run: RunState::Idle,
            calibration: None,
            link: headcal_core::procedure::LinkDriver::new(
                headcal_core::procedure::MAX_SAMPLES_PER_COMMAND,
            ),
            check_step: None,
            waiting: Waiting::Nothing,
            halting: false,
            pause_reason: None,
            end_reason: None,
            core_clock: CoreClock::default(),
            iterations: Vec::new(),
            report: None,
            origin: None,
            verify: None,
            applied: None,
            robot_zero: Joints::ZERO,
            own_applies: 0,
            exported: false,
            hidden_truth: None,
            truth_revealed: false,
            encoders: Joints::ZERO,
            started_at: None,
            finished_at: None,
            watchdog_s: DEFAULT_WATCHDOG_S,
            interrupted: None,
            stop_answer: None,
            stops_pressed: 0,
            expect_stray_move_done: false,
            link_lost: false,
            last_sent: None,
            unix_at_zero: 0.0,
            log: Vec::new(),
            said: 0,
            outbox: VecDeque::new(),
        }
    }

    pub fn say(&mut self, now: f64, level: Level, text: impl Into<String>) {
        self.log.push(LogLine {
            time: now,
            level,
            text: text.into(),
        });
        self.said += 1;
        if self.log.len() > LOG_KEPT {
            self.log.remove(0);
        }
    }

    /// The link's state.
    pub fn connection(&self) -> &Connection {
        &self.connection
    }

    /// The method the next run uses.
    pub fn method(&self) -> Method {
        self.method
    }

    /// Chooses the method the next run uses.
    pub fn set_method(&mut self, method: Method) {
        self.method = method;
    }

    /// Whether the result was exported (downloaded or copied).
    pub fn exported(&self) -> bool {
        self.exported
    }

    /// The result was exported.
    pub fn mark_exported(&mut self) {
        self.exported = true;
    }

    /// Unix time (seconds) at page time 0: the wall clock for exports.
    pub fn unix_at_zero(&self) -> f64 {
        self.unix_at_zero
    }

    /// Sets the wall clock at page time 0 (the shell, once).
    pub fn set_unix_at_zero(&mut self, unix: f64) {
        self.unix_at_zero = unix;
    }

    /// When this page last sent the bridge anything (page time), as the live link reports.
    pub fn last_sent(&self) -> Option<f64> {
        self.last_sent
    }

    /// A run the bridge says was interrupted before this page connected.
    pub fn interrupted(&self) -> Option<&InterruptedRun> {
        self.interrupted.as_ref()
    }

    /// The technician read the note on the interrupted run.
    pub fn dismiss_interrupted(&mut self) {
        self.interrupted = None;
    }

    /// The next request for the robot, in order.
    pub fn poll_request(&mut self) -> Option<RobotRequest> {
        self.outbox.pop_front()
    }

    /// The offline demo's robot is "connected" as soon as it exists: a new robot, so any
    /// earlier result and every confirmation are gone.
    pub fn connect_offline(&mut self, now: f64, sim: &SimConfig) {
        self.connect_offline_preset(now, sim, None)
    }

    /// [`App::connect_offline`] to a head whose IMU is `preset` (its error sources are in
    /// `sim`). The method plans with the demo robot's own speed, settling and rate.
    pub fn connect_offline_preset(&mut self, now: f64, sim: &SimConfig, preset: Option<ImuPreset>) {
        self.mode = Mode::Offline;
        self.preset = preset;
        self.config.timing = headcal_core::timing::MotionTiming {
            speed: Joints::splat(crate::robot::OFFLINE_SPEED),
            acceleration: None,
            settle_s: crate::robot::OFFLINE_SETTLE_S,
            sample_rate_hz: crate::robot::OFFLINE_IMU_HZ,
        };
        self.forget_result(now, "a new simulated head was started");
        self.withdraw_confirmations(now, "a new simulated head");
        self.config.head = sim.head;
        self.config.limits = sim.limits;
        self.config.imu = sim.imu;
        self.config.noise = sim.noise;
        self.robot = None;
        self.robot_zero = Joints::ZERO;
        self.hidden_truth = Some(sim.offsets);
        self.truth_revealed = false;
        self.imu.clear();
        self.connection = Connection::Connected {
            session: OFFLINE_SESSION.into(),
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
        self.is_calibrating() || self.verify.as_ref().is_some_and(Verify::in_progress)
    }

    pub fn imu_status(&self, now: f64) -> ImuStatus {
        self.imu.status(now, &self.config.noise, self.config.imu)
    }

    /// Why the console may not command motion now (connection and control), if so.
    pub fn control_blocked(&self) -> Option<String> {
        match &self.connection {
            Connection::Connected {
                controller: false, ..
            } => Some("this page only observes: another client controls the robot".into()),
            Connection::Connected { .. } => None,
            _ => Some("not connected".into()),
        }
    }

    /// Why nothing may move yet, if anything: the workflow's steps 1 to 3.
    pub fn motion_blocked(&self, now: f64) -> Option<String> {
        if let Some(why) = self.control_blocked() {
            return Some(why);
        }
        if let Some(why) = self.imu_status(now).why_not_still() {
            return Some(why);
        }
        self.confirmations_missing()
    }

    /// Why a calibration may not start now: [`App::motion_blocked`], or a field in error,
    /// or a model the IMU cannot have.
    pub fn start_blocked(&self, now: f64) -> Option<AppError> {
        if let Some(why) = self.motion_blocked(now) {
            return Some(AppError::Blocked(why));
        }
        self.run_config().err()
    }

    /// The configuration the next calibration runs with: [`App::config`], and for the
    /// designed method the model set and the target chosen on the page.
    pub fn run_config(&self) -> Result<MethodConfig, AppError> {
        let mut config = self.config.clone();
        let mut fields = vec![("samples", "samples/pose")];
        if self.method == Method::Designed {
            fields.extend([("model", "model"), ("target", "target")]);
        }
        for (key, field) in fields {
            if let Some(e) = self.form.error(key) {
                return Err(AppError::Field {
                    field,
                    error: e.clone(),
                });
            }
        }
        if self.method != Method::Designed {
            return Ok(config);
        }
        let set = self.form.model().resolve(config.imu, self.preset);
        set.check(config.imu)?;
        config.model = ErrorModel {
            set,
            ..ErrorModel::default()
        };
        if let Some(t) = self.form.target() {
            // `headcal calibrate --target-deg`: poses and K chosen for the fewest
            // robot-seconds to this 1σ, with room for the moves it takes.
            config.target_sigma = t.to_radians();
            config.time_optimal = true;
            config.max_moves = config.max_moves.max(40);
        }
        Ok(config)
    }

    /// A typed field's new text: validated, and taken when valid. `false` for a field the
    /// app does not hold.
    pub fn set_field(&mut self, name: &str, text: &str) -> bool {
        if !self.form.set(name, text) {
            return false;
        }
        if name == "samples" {
            if let Ok(n) = fields::samples(text) {
                self.config.samples_per_pose = n;
            }
        }
        true
    }

    /// Which confirmation is missing, if one is.
    pub fn confirmations_missing(&self) -> Option<String> {
        if !self.workspace_clear {
            return Some("confirm the workspace is clear".into());
        }
        if !self.limits_confirmed {
            return Some("confirm the joint limits".into());
        }
        None
    }

    /// What to add to the encoders to draw the true angles: the estimate while it belongs to
    /// the robot's present zero; nothing once a zero is applied (the encoders then read true
    /// angles) or without an estimate.
    pub fn view_offset(&self) -> Joints {
        match (&self.origin, self.estimate()) {
            (Some(o), Some(e)) if o.zero == self.robot_zero && self.applied.is_none() => e,
            _ => Joints::ZERO,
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

    /// The session the console is connected to now, if any.
    pub fn session(&self) -> Option<&str> {
        match &self.connection {
            Connection::Connected { session, .. } => Some(session),
            _ => None,
        }
    }

    /// The robot's name as the results and exports give it.
    pub fn robot_name(&self) -> String {
        match (self.mode, &self.robot) {
            (_, Some(r)) => r.name.clone(),
            (Mode::Offline, None) => "simulated head".into(),
            (Mode::Live, None) => "robot".into(),
        }
    }
}

/// The offline demo's session name.
pub const OFFLINE_SESSION: &str = "offline demo";

/// A verdict in words, for the log and the results.
pub fn verdict_text(v: &Verdict) -> String {
    match v {
        Verdict::Running { reason } => format!("running: {reason}"),
        Verdict::Converged { reason } => format!("converged: {reason}"),
        Verdict::NotConverged { reason } => format!("not converged: {reason}"),
        Verdict::Misfit { reason, .. } => format!("misfit, not converged: {reason}"),
        Verdict::Aborted => "aborted".into(),
        Verdict::Failed { reason } => format!("failed: {reason}"),
    }
}

impl App {
    /// The chain check's progress while it runs: its move, and the samples taken of the
    /// pose's wanted (`chain check: moving neck_pitch by +3.0° · 412/1200 samples`).
    pub fn check_progress(&self) -> Option<String> {
        let cal = self.calibration.as_ref()?;
        if !cal.is_checking_chain() || cal.has_ended() {
            return None;
        }
        let step = self
            .check_step
            .as_deref()
            .unwrap_or("chain check: first pose");
        Some(match cal.sampling_progress() {
            Some((k, n)) => format!("{step} · {k}/{n} samples"),
            None if cal.is_settling() => format!("{step} · waiting for the head to be still"),
            None => format!("{step} · moving"),
        })
    }
}

#[cfg(test)]
mod tests;
