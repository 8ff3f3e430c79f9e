use super::*;
use crate::robot::{OfflineRobot, RobotInput};
use headcal_core::protocol::StatusState;

mod extended;
mod link;
mod safety;
mod technician;
mod verify;
mod words;

/// Drives app and offline robot together on a fake clock, as the shell does per frame.
pub fn drive(
    app: &mut App,
    robot: &mut OfflineRobot,
    t: &mut f64,
    until: impl FnMut(&App, f64) -> bool,
) {
    drive_at(app, robot, t, 1.0 / 60.0, until)
}

/// [`drive`] at a frame interval of `dt` seconds.
pub(super) fn drive_at(
    app: &mut App,
    robot: &mut OfflineRobot,
    t: &mut f64,
    dt: f64,
    mut until: impl FnMut(&App, f64) -> bool,
) {
    for _ in 0..100_000 {
        if until(app, *t) {
            return;
        }
        *t += dt;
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

/// A simulated head (random truth from `seed`) connected, its IMU stream live and still, the
/// workspace and limits confirmed: ready to move, driven at frame interval `dt`.
pub(super) fn ready_at(seed: u64, dt: f64) -> (App, OfflineRobot, f64) {
    let sim = SimConfig::random(seed, 0.3);
    let mut app = App::new(Mode::Offline);
    let mut robot = OfflineRobot::new(sim.clone());
    app.connect_offline(0.0, &sim);
    let mut t = 0.0;
    drive_at(&mut app, &mut robot, &mut t, dt, |a, t| {
        a.imu.len() >= 20 && a.imu_status(t).still
    });
    app.workspace_clear = true;
    app.limits_confirmed = true;
    (app, robot, t)
}

pub(super) fn ready() -> (App, OfflineRobot, f64) {
    ready_at(7, 1.0 / 60.0)
}

/// [`ready_at`], then a whole calibration run.
pub(super) fn calibrated_at(seed: u64, dt: f64) -> (App, OfflineRobot, f64) {
    let (mut app, mut robot, mut t) = ready_at(seed, dt);
    app.run_all(t).unwrap();
    drive_at(&mut app, &mut robot, &mut t, dt, |a, _| {
        a.run == RunState::Finished
    });
    (app, robot, t)
}

/// The offline demo with a seed and a typed truth gives the same estimate whatever the
/// page's frame rate (its IMU stream draws its own noise).
#[test]
fn the_offline_estimate_does_not_depend_on_the_frame_rate() {
    let estimate_at = |dt: f64| calibrated_at(11, dt).0.report.unwrap().offsets.unwrap();
    let smooth = estimate_at(1.0 / 60.0);
    assert_eq!(smooth, estimate_at(1.0 / 7.0));
    assert_eq!(smooth, estimate_at(0.45));
}

#[test]
fn nothing_moves_before_the_checks_pass() {
    let sim = SimConfig::default();
    let mut app = App::new(Mode::Offline);
    assert!(app.step(0.0).is_err());
    app.connect_offline(0.0, &sim);
    assert!(app.run_all(0.0).unwrap_err().to_string().contains("IMU"));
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
    // Offered at once: Verify waits at the zero pose for the head to be still.
    app.start_verify(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| {
        matches!(a.verify, Some(Verify::Done(_)))
    });
    let Some(Verify::Done(v)) = app.verify else {
        unreachable!()
    };
    assert!(v.pass, "{v:?}");
    app.apply_zero(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| a.applied.is_some());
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
            state: StatusState::Watchdog,
            message: "controller silent: head stopped".into(),
        },
    );
    assert_eq!(app.run, RunState::Finished);
    assert!(app.log.iter().any(|l| l.text.contains("bridge: watchdog")));
    app.handle(
        t,
        RobotInput::Status {
            state: StatusState::ImuOk,
            message: "back".into(),
        },
    );
    assert_eq!(app.log.last().unwrap().level, Level::Info);
}

/// Verify after a correct calibration passes but for the rare chance the check allows
/// (about 1 in 500): over 300 fixed seeds, at most 3 fail. Its old 3-sigma floor, which left
/// out the estimate's own uncertainty, failed 12 of these 300.
#[test]
fn verify_passes_correct_calibrations_but_rarely() {
    let (mut failed, mut unconverged) = (Vec::new(), 0);
    for seed in 0..300 {
        let (mut app, mut robot, mut t) = calibrated_at(1000 + seed, 0.1);
        // Verify is offered for converged results only.
        if !app.report.as_ref().unwrap().verdict.is_success() {
            assert!(app.start_verify(t).is_err());
            unconverged += 1;
            continue;
        }
        drive_at(&mut app, &mut robot, &mut t, 0.1, |a, now| {
            a.motion_blocked(now).is_none()
        });
        app.start_verify(t).unwrap();
        drive_at(&mut app, &mut robot, &mut t, 0.1, |a, _| {
            matches!(a.verify, Some(Verify::Done(_)))
        });
        if let Some(Verify::Done(v)) = app.verify {
            if !v.pass {
                failed.push((seed, v));
            }
        }
    }
    assert!(
        failed.len() <= 3,
        "{} of 300 failed: {failed:?}",
        failed.len()
    );
    assert!(unconverged <= 3, "{unconverged} of 300 did not converge");
}

#[test]
fn the_log_keeps_the_newest_lines_and_counts_all() {
    let mut app = App::new(Mode::Offline);
    for i in 0..LOG_KEPT + 5 {
        app.say(0.0, Level::Info, format!("line {i}"));
    }
    assert_eq!(app.log.len(), LOG_KEPT);
    assert_eq!(app.said, (LOG_KEPT + 5) as u64);
    assert_eq!(app.log[0].text, "line 5");
    assert_eq!(
        app.log.last().unwrap().text,
        format!("line {}", LOG_KEPT + 4)
    );
}

/// The chain check runs inside the console's run: its moves and verdict reach the log, and
/// a wrong chain (the head's tilt reversed against the model) ends the run with the verdict
/// naming the joint, before the method moves.
#[test]
fn the_chain_checks_verdict_reaches_the_log_and_the_report() {
    let mut sim = SimConfig::random(3, 0.3);
    sim.head.axes[0] = sim.head.axes[0].reversed();
    let mut app = App::new(Mode::Offline);
    let mut robot = OfflineRobot::new(sim.clone());
    app.connect_offline(0.0, &sim);
    app.config.head = headcal_core::HeadModel::icub();
    app.config.chain_check.enabled = true;
    let mut t = 0.0;
    drive(&mut app, &mut robot, &mut t, |a, t| {
        a.imu.len() >= 20 && a.imu_status(t).still
    });
    app.workspace_clear = true;
    app.limits_confirmed = true;
    app.run_all(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| {
        a.run == RunState::Finished
    });
    let log: Vec<&str> = app.log.iter().map(|l| l.text.as_str()).collect();
    assert!(
        log.iter()
            .any(|l| l.starts_with("chain check: moving tilt")),
        "{log:?}"
    );
    let verdict = log
        .iter()
        .find(|l| l.starts_with("finished: failed: chain check: moving tilt"))
        .unwrap_or_else(|| panic!("{log:?}"));
    assert!(
        verdict.contains("turned the IMU the other way"),
        "{verdict}"
    );
    let report = app.report.as_ref().unwrap();
    assert!(report.poses.is_empty() && !report.chain_check.as_ref().unwrap().passed);
}

/// Issue 20, point 3: a STOP's frame is ready before the run's end is worked out (the
/// core's abort builds the partial report): [`App::press_stop`] queues it and nothing
/// else, [`App::settle_stop`] ends the run and sends no second stop.
#[test]
fn a_stop_is_ready_to_send_before_the_run_ends() {
    let (mut app, mut robot, mut t) = ready();
    app.run_all(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| {
        a.iterations.len() >= 2 && a.waiting == Waiting::Move
    });
    app.press_stop(t);
    assert!(app.is_calibrating(), "the run is not ended yet");
    assert_eq!(app.poll_request(), Some(RobotRequest::Stop));
    assert!(app.poll_request().is_none());
    app.settle_stop(t);
    assert_eq!(app.run, RunState::Finished);
    assert_eq!(app.report.as_ref().unwrap().verdict, Verdict::Aborted);
    assert!(
        app.poll_request().is_none(),
        "the core's own stop is not sent again"
    );
    // Both halves at once: one stop.
    let (mut app, mut robot, mut t) = ready();
    app.run_all(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| a.iterations.len() >= 2);
    app.stop_now(t);
    assert_eq!(app.poll_request(), Some(RobotRequest::Stop));
    assert!(app.poll_request().is_none());
}
