//! A result belongs to the robot, session and zero it was computed in; the confirmations
//! belong to the robot the technician looked at. Both go when the robot changes under them.

use super::{App, AppError, Connection, Level, Mode, RunState, Waiting};
use headcal_core::Joints;
use serde::Serialize;

/// Where a result came from.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ResultOrigin {
    pub mode: Mode,
    /// The robot's name (from the bridge's hello, or the offline demo).
    pub robot: String,
    /// The session the run was driven on.
    pub session: String,
    /// The robot's zero during the run: the offsets are relative to the encoders then.
    pub zero: Joints,
}

/// A result's zero as applied on the robot.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AppliedZero {
    /// The result's offsets (radians), relative to its origin's zero.
    pub offsets: Joints,
    /// The robot's zero after it (radians): encoders = raw + this.
    pub robot_zero: Joints,
    pub robot: String,
    pub session: String,
    /// When the robot confirmed it (Unix seconds).
    pub unix_s: f64,
}

impl App {
    /// Switches between the offline demo and the live robot: a different robot, so the
    /// result, its truth and every confirmation go. Refused while something moves.
    pub fn switch_mode(&mut self, now: f64, mode: Mode) -> Result<(), AppError> {
        if self.is_busy() {
            return Err(AppError::Busy("finish or abort the run first"));
        }
        if mode == self.mode {
            return Ok(());
        }
        let what = match mode {
            Mode::Live => "switched to the live robot",
            Mode::Offline => "switched to the offline demo",
        };
        self.forget_result(now, what);
        self.withdraw_confirmations(now, what);
        self.mode = mode;
        self.connection = Connection::Disconnected;
        self.robot = None;
        self.preset = None;
        self.robot_zero = Joints::ZERO;
        self.hidden_truth = None;
        self.truth_revealed = false;
        self.interrupted = None;
        self.stop_answer = None;
        self.imu.clear();
        Ok(())
    }

    /// Forgets the calibration, its result, verification and exports (not the log).
    pub fn forget_result(&mut self, now: f64, why: &str) {
        let had = self.report.is_some() || !self.iterations.is_empty();
        self.calibration = None;
        self.waiting = Waiting::Nothing;
        self.halting = false;
        self.expect_stray_move_done = false;
        self.iterations.clear();
        self.report = None;
        self.origin = None;
        self.verify = None;
        self.applied = None;
        self.exported = false;
        self.truth_revealed = false;
        self.started_at = None;
        self.finished_at = None;
        self.pause_reason = None;
        self.end_reason = None;
        self.run = RunState::Idle;
        self.core_clock = Default::default();
        if had {
            self.say(now, Level::Info, format!("previous result cleared: {why}"));
        }
    }

    /// Unticks both confirmations (a new robot or connection): the technician looks again.
    pub fn withdraw_confirmations(&mut self, now: f64, why: &str) {
        if self.workspace_clear || self.limits_confirmed {
            self.say(
                now,
                Level::Warn,
                format!("{why}: confirm the workspace and the joint limits again"),
            );
        }
        self.set_workspace_clear(now, false);
        self.set_limits_confirmed(now, false);
    }

    /// The "workspace is clear" box. Unticked mid-run: the run pauses and the head stops.
    pub fn set_workspace_clear(&mut self, now: f64, clear: bool) {
        let withdrawn = self.workspace_clear && !clear;
        self.workspace_clear = clear;
        if withdrawn {
            self.halt(now, "the workspace confirmation was withdrawn");
        }
    }

    /// The "joint limits confirmed" box. Unticked mid-run: the run pauses and the head stops.
    pub fn set_limits_confirmed(&mut self, now: f64, confirmed: bool) {
        let withdrawn = self.limits_confirmed && !confirmed;
        self.limits_confirmed = confirmed;
        if withdrawn {
            self.halt(now, "the joint limits confirmation was withdrawn");
        }
    }

    /// Where a run started now belongs.
    pub(super) fn origin_here(&self) -> ResultOrigin {
        ResultOrigin {
            mode: self.mode,
            robot: self.robot_name(),
            session: self.session().unwrap_or_default().to_string(),
            zero: self.robot_zero,
        }
    }

    /// Why the result may not move this robot, if it may not: it was computed on another
    /// session, or in another zero, or there is none.
    pub fn result_blocked(&self) -> Option<String> {
        let Some(origin) = &self.origin else {
            return Some("run a calibration first".into());
        };
        if self.session() != Some(origin.session.as_str()) {
            return Some(format!(
                "this result is from session {} of {}: run the calibration again on this connection",
                origin.session, origin.robot
            ));
        }
        if self.applied.is_some() {
            return Some("its zero is applied: the encoders read true angles now".into());
        }
        if origin.zero != self.robot_zero {
            return Some(
                "the robot's zero changed since this result: run the calibration again".into(),
            );
        }
        None
    }
}
