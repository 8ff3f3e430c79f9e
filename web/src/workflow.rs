//! The technician's guided workflow: numbered steps, each saying what it waits for.
//! Derived from the [`App`] on every frame, never stored, so it cannot disagree with it.

use crate::app::{App, Connection, RunState, Verify};
use headcal_core::{JointLimits, Verdict};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepState {
    Done,
    /// The step to do now.
    Current,
    /// Waiting for an earlier step.
    Pending,
    Failed,
}

#[derive(Clone, Debug, PartialEq)]
pub struct WorkflowStep {
    pub number: usize,
    pub title: &'static str,
    pub state: StepState,
    /// What it waits for, or what came of it.
    pub detail: String,
}

pub fn steps(app: &App, now: f64) -> Vec<WorkflowStep> {
    let mut out = Vec::new();
    let mut blocked = false;
    let mut push = |title: &'static str, done: Option<bool>, detail: String| {
        let state = match (blocked, done) {
            (true, _) => StepState::Pending,
            (false, Some(true)) => StepState::Done,
            (false, Some(false)) => StepState::Failed,
            (false, None) => StepState::Current,
        };
        if state != StepState::Done {
            blocked = true;
        }
        out.push(WorkflowStep {
            number: out.len() + 1,
            title,
            state,
            detail,
        });
    };

    let conn = match app.connection() {
        Connection::Connected {
            controller: true, ..
        } => Some(true),
        Connection::Failed { .. } => Some(false),
        _ => None,
    };
    push("Connect", conn, app.connection().label());

    let s = app.imu_status(now);
    // Checked before the run started: the head moves during a run and a verify, and the
    // workflow must not go back to step 2 while it does.
    let under_way = app.is_busy() || app.run == RunState::Paused;
    // A zero applied ends the calibration: its steps stay done (applying it withdraws the
    // confirmations, which the next motion asks for again).
    let applied = app.applied.is_some();
    let imu_detail = if applied {
        "checked before the run".to_string()
    } else if under_way {
        format!(
            "checked at the start{}",
            if s.live {
                " · stream live"
            } else {
                " · stream NOT live"
            }
        )
    } else if !s.live {
        "waiting for the IMU stream".to_string()
    } else {
        format!(
            "{} · spread {:.3} (noise {:.3}){}",
            if s.still {
                "live and still"
            } else {
                "live, head NOT still"
            },
            s.spread,
            s.expected,
            if s.encoder_motion > 1e-3 {
                " · encoders moving"
            } else {
                ""
            }
        )
    };
    push(
        "IMU live, head still",
        (s.still || under_way || applied).then_some(true),
        imu_detail,
    );

    let limits = limit_ranges_deg(&app.config.limits)
        .map(|(j, lo, hi)| format!("{j} {lo:.0}…{hi:.0}°"))
        .join(", ");
    let ws = app.workspace_clear && app.limits_confirmed;
    let ws_detail = match (app.workspace_clear, app.limits_confirmed) {
        (true, true) => format!("confirmed · {limits}"),
        _ if applied => "confirmed for this calibration · tick again before the head moves".into(),
        (false, _) => "tick: nothing within reach of the head".to_string(),
        (true, false) => format!("tick to confirm the limits: {limits}"),
    };
    push(
        "Workspace clear, limits confirmed",
        (ws || applied).then_some(true),
        ws_detail,
    );

    let started = app.run != RunState::Idle || applied;
    push(
        "Choose a method",
        started.then_some(true),
        format!("{} — {}", app.method().name(), app.method().description()),
    );

    let (run_done, run_detail) = match (&app.report, app.run) {
        (Some(r), _) => (
            Some(r.verdict.is_success()),
            crate::app::verdict_text(&r.verdict),
        ),
        (None, RunState::Idle) => (None, "press Run (or Step)".to_string()),
        (None, run) => (
            None,
            match (app.last_iteration(), run, &app.pause_reason) {
                (_, RunState::Paused, Some(why)) => format!("PAUSED: {why}"),
                (Some(i), RunState::Paused, None) => {
                    format!(
                        "PAUSED after iteration {}: Run or Step to go on",
                        i.iteration
                    )
                }
                (Some(i), ..) => format!("iteration {} · {}", i.iteration, i.verdict.reason()),
                (None, ..) => "starting…".to_string(),
            },
        ),
    };
    push("Run the calibration", run_done, run_detail);

    let (v_done, v_detail) = match &app.verify {
        None => (
            None,
            "press Verify: moves to the zero pose and checks the IMU reads what the fitted model predicts there".to_string(),
        ),
        Some(Verify::Moving { .. }) => (None, "moving to the estimated zero pose…".to_string()),
        Some(Verify::Settling { .. }) => (
            None,
            "at the zero pose: waiting for the head to be still…".to_string(),
        ),
        Some(Verify::Sampling { count }) => (None, format!("sampling {count} readings…")),
        Some(Verify::Done(r)) => (
            Some(r.pass),
            r.short(),
        ),
    };
    push("Verify at the zero pose", v_done, v_detail);

    let zero = app.applied.as_ref().map(|_| true);
    push(
        "Apply the zero",
        zero,
        match &app.applied {
            Some(a) => format!("{} on {}", applied_words(a.offsets), a.robot),
            None => "press Apply zero".into(),
        },
    );
    push(
        "Export",
        app.exported().then_some(true),
        if app.exported() {
            "report saved".into()
        } else {
            "download or copy the report".into()
        },
    );
    out
}

/// The offsets applied, in degrees ("tilt +1.20°, swing -0.40°; pan left as it was").
fn applied_words(o: headcal_core::Joints) -> String {
    let d = o.to_degrees();
    let mut parts = Vec::new();
    let mut kept = Vec::new();
    for (name, v) in [("tilt", d.tilt), ("swing", d.swing), ("pan", d.pan)] {
        if v == 0.0 {
            kept.push(name);
        } else {
            parts.push(format!("{name} {v:+.2}°"));
        }
    }
    let mut s = format!("zero applied: {}", parts.join(", "));
    if !kept.is_empty() {
        s.push_str(&format!("; {} left as it was", kept.join(", ")));
    }
    s
}

/// The calibration is complete (the zero applied and the report exported): what was
/// written where, for the panel's last line; `None` until then.
pub fn completion(app: &App) -> Option<String> {
    let a = app.applied.as_ref()?;
    app.exported().then(|| {
        format!(
            "Calibration complete: {} on {} (session {}) at {}; report exported.",
            applied_words(a.offsets),
            a.robot,
            a.session,
            crate::app::summary::iso_utc(a.unix_s)
        )
    })
}

/// Whether a report's verdict lets the technician go on.
/// Each joint's encoder limits in degrees, `(name, min, max)`: what the technician confirms.
pub fn limit_ranges_deg(l: &JointLimits) -> [(&'static str, f64, f64); 3] {
    let (lo, hi) = (l.min.to_degrees(), l.max.to_degrees());
    [
        ("tilt", lo.tilt, hi.tilt),
        ("swing", lo.swing, hi.swing),
        ("pan", lo.pan, hi.pan),
    ]
}

pub fn trusted(v: &Verdict) -> bool {
    v.is_success()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::Mode;

    /// During a run the head moves and the IMU is not still: the workflow stays on "Run".
    #[test]
    fn a_running_calibration_keeps_its_step() {
        use crate::robot::OfflineRobot;
        use headcal_core::sim::SimConfig;
        let sim = SimConfig::random(3, 0.3);
        let mut app = App::new(Mode::Offline);
        let mut robot = OfflineRobot::new(sim.clone());
        app.connect_offline(0.0, &sim);
        let mut t = 0.0;
        let mut frame = |app: &mut App, t: &mut f64| {
            *t += 1.0 / 60.0;
            while let Some(r) = app.poll_request() {
                robot.handle(*t, r);
            }
            for i in robot.tick(*t) {
                app.handle(*t, i);
            }
            app.tick(*t);
        };
        while !app.imu_status(t).still {
            frame(&mut app, &mut t);
        }
        app.set_workspace_clear(t, true);
        app.set_limits_confirmed(t, true);
        app.run_all(t).unwrap();
        let mut seen_moving = false;
        loop {
            frame(&mut app, &mut t);
            if app.run == RunState::Finished {
                break;
            }
            let s = steps(&app, t);
            seen_moving |= !app.imu_status(t).still;
            assert!(
                s[..4].iter().all(|x| x.state == StepState::Done),
                "at {t:.2} s: {s:#?}"
            );
            assert_eq!(s[4].state, StepState::Current, "Run stays the current step");
            assert!(t < 120.0);
        }
        assert!(
            seen_moving,
            "the head moved, so the IMU check alone would have failed"
        );
    }

    /// Issue 20, point 9: after Apply zero and the export, every step stays done and the
    /// workflow says the calibration is complete, with what was written where.
    #[test]
    fn an_applied_and_exported_calibration_is_complete() {
        use crate::app::Verify;
        use crate::robot::OfflineRobot;
        use headcal_core::sim::SimConfig;
        let sim = SimConfig::random(3, 0.3);
        let mut app = App::new(Mode::Offline);
        let mut robot = OfflineRobot::new(sim.clone());
        app.connect_offline(0.0, &sim);
        let mut t = 0.0;
        let mut until = |app: &mut App, t: &mut f64, done: &dyn Fn(&App, f64) -> bool| {
            while !done(app, *t) {
                *t += 1.0 / 30.0;
                while let Some(r) = app.poll_request() {
                    robot.handle(*t, r);
                }
                for i in robot.tick(*t) {
                    app.handle(*t, i);
                }
                app.tick(*t);
                assert!(*t < 600.0);
            }
        };
        until(&mut app, &mut t, &|a, t| a.imu_status(t).still);
        app.set_workspace_clear(t, true);
        app.set_limits_confirmed(t, true);
        app.run_all(t).unwrap();
        until(&mut app, &mut t, &|a, _| a.run == RunState::Finished);
        until(&mut app, &mut t, &|a, t| a.verify_blocked(t).is_none());
        app.start_verify(t).unwrap();
        until(&mut app, &mut t, &|a, _| {
            matches!(a.verify, Some(Verify::Done(_)))
        });
        app.apply_zero(t).unwrap();
        until(&mut app, &mut t, &|a, _| a.applied.is_some());
        assert!(completion(&app).is_none(), "not exported yet");
        app.mark_exported();
        let s = steps(&app, t);
        assert!(s.iter().all(|x| x.state == StepState::Done), "{s:#?}");
        let done = completion(&app).expect("complete");
        assert!(
            done.starts_with("Calibration complete: zero applied: tilt "),
            "{done}"
        );
        assert!(done.contains("report exported"), "{done}");
    }

    #[test]
    fn a_fresh_console_waits_on_step_one() {
        let app = App::new(Mode::Live);
        let s = steps(&app, 0.0);
        assert_eq!(s.len(), 8);
        assert_eq!(s[0].state, StepState::Current);
        assert!(s[1..].iter().all(|x| x.state == StepState::Pending));
    }
}
