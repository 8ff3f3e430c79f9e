//! The console's state machine: plain Rust, no DOM, no clock, no socket.
//!
//! It holds the connection state, the safety checks, the calibration being driven and its
//! history, and turns button presses and robot inputs into [`RobotRequest`]s that the shell
//! carries to the offline robot or the bridge. Because it is plain data it is tested natively
//! and in the browser alike, and the DOM is only ever a view of it.
//!
//! Driving follows the core's contract (`headcal_core::procedure`): one command is in flight
//! at a time; Step drives until the next [`Event::Iteration`]; Pause lets the command in
//! flight finish and then polls no more; Abort and Stop act at once, whatever the state.//!
//! Split by concern: [`state`] (the states and their words), `run` (Step, Run, Pause,
//! Abort, Stop and driving the core), `verify` (the check at the zero pose and applying
//! it), `input` (what the robot reports).

mod input;
mod run;
mod state;
mod verify;

pub use state::*;

use crate::monitor::{ImuMonitor, ImuStatus};
use crate::robot::RobotRequest;
use headcal_core::protocol::RobotDescription;
use headcal_core::sim::SimConfig;
use headcal_core::{
    Calibration, CalibrationReport, IterationEvent, Joints, Method, MethodConfig, Verdict,
};
use std::collections::VecDeque;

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
    /// The newest lines said (at most [`LOG_KEPT`]).
    pub log: Vec<LogLine>,
    /// How many lines were ever said: lets a reader tell new lines from old ones even
    /// when the log has dropped its oldest.
    pub said: u64,
    outbox: VecDeque<RobotRequest>,
}

/// How many log lines the console keeps.
pub const LOG_KEPT: usize = 200;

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
mod tests;
