use super::*;
use crate::robot::{OfflineRobot, RobotInput};
use headcal_core::Method;

/// Drives app and offline robot together on a fake clock, as the shell does per frame.
pub fn drive(
    app: &mut App,
    robot: &mut OfflineRobot,
    t: &mut f64,
    until: impl Fn(&App, f64) -> bool,
) {
    drive_at(app, robot, t, 1.0 / 60.0, until)
}

/// [`drive`] at a frame interval of `dt` seconds.
fn drive_at(
    app: &mut App,
    robot: &mut OfflineRobot,
    t: &mut f64,
    dt: f64,
    until: impl Fn(&App, f64) -> bool,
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
fn ready_at(seed: u64, dt: f64) -> (App, OfflineRobot, f64) {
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

fn ready() -> (App, OfflineRobot, f64) {
    ready_at(7, 1.0 / 60.0)
}

/// [`ready_at`], then a whole calibration run.
fn calibrated_at(seed: u64, dt: f64) -> (App, OfflineRobot, f64) {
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

/// The connection a live bridge gives, as the live link reports it.
fn live_hello(app: &mut App, t: f64, session: &str, robot: &str) {
    let mut description = headcal_core::protocol::RobotDescription {
        name: robot.into(),
        link: "sim".into(),
        head: app.config.head,
        limits: headcal_core::JointLimits::paper(),
        speed_limit: Joints::splat(1.0),
        imu: app.config.imu,
        imu_rate_hz: 100.0,
        encoder_resolution: 0.0,
        noise: app.config.noise,
    };
    description.head = headcal_core::HeadModel::icub();
    app.handle(
        t,
        RobotInput::Connected {
            session: session.into(),
            robot: Some(description),
            controller: true,
        },
    );
    app.on_hello(
        t,
        HelloInfo {
            zero: Joints::ZERO,
            watchdog_s: 1.0,
            interrupted: None,
        },
    );
}

/// Runs verify on a calibrated app and waits for its result.
fn verified(app: &mut App, robot: &mut OfflineRobot, t: &mut f64) -> VerifyResult {
    drive(app, robot, t, |a, now| a.verify_blocked(now).is_none());
    app.start_verify(*t).unwrap();
    drive(app, robot, t, |a, _| {
        matches!(a.verify, Some(Verify::Done(_)))
    });
    let Some(Verify::Done(v)) = app.verify else {
        unreachable!()
    };
    v
}

/// Issue 13, point 1: the offline demo's result, truth and confirmations never carry into
/// Live mode, and no robot is moved to a pose computed for another.
#[test]
fn an_offline_result_never_moves_a_live_robot() {
    let (mut app, mut robot, mut t) = calibrated_at(7, 1.0 / 60.0);
    assert!(verified(&mut app, &mut robot, &mut t).pass);
    assert!(app.apply_blocked().is_none());
    app.switch_mode(t, Mode::Live).unwrap();
    assert!(app.report.is_none() && app.iterations.is_empty() && app.verify.is_none());
    assert!(app.truth().is_none());
    assert!(!app.workspace_clear && !app.limits_confirmed);
    live_hello(&mut app, t, "s1", "simulated iCub head");
    assert!(app.start_verify(t).is_err());
    assert!(app.apply_zero(t).is_err());
    assert!(
        app.poll_request().is_none(),
        "nothing was sent to the live robot"
    );
    assert!(crate::workflow::steps(&app, t)[2].state != crate::workflow::StepState::Done);
}

/// A live result stays readable after a reconnect, but moves nothing on the new session; a
/// result from another robot is forgotten; every new connection asks for the confirmations
/// again; a zero applied by another console forgets the result.
#[test]
fn a_result_is_bound_to_its_session_and_robot() {
    let (mut app, mut robot, mut t) = calibrated_at(8, 1.0 / 60.0);
    // Another robot: forgotten.
    let (mut other, ..) = calibrated_at(8, 1.0 / 60.0);
    other.mode = Mode::Live;
    live_hello(&mut other, t, "s1", "A");
    assert!(
        other.report.is_none(),
        "the offline head's result is not robot A's"
    );
    let origin = app.origin.clone().unwrap();
    assert_eq!(origin.session, OFFLINE_SESSION);
    assert!(verified(&mut app, &mut robot, &mut t).pass);
    // The same robot on a new session (a reconnect): kept, but not for motion.
    let name = app.robot_name();
    app.set_workspace_clear(t, true);
    app.set_limits_confirmed(t, true);
    app.handle(
        t,
        RobotInput::Connected {
            session: "s2".into(),
            robot: None,
            controller: true,
        },
    );
    assert_eq!(app.robot_name(), name);
    assert!(app.report.is_some(), "kept to read and export");
    assert!(
        !app.workspace_clear && !app.limits_confirmed,
        "confirm again"
    );
    let why = app.verify_blocked(t).unwrap();
    assert!(why.contains("session offline demo"), "{why}");
    assert!(app.apply_zero(t).unwrap_err().contains("session"));
    // A zero applied by someone else: every encoder value moved; the result goes.
    app.handle(
        t,
        RobotInput::Status {
            state: "zero_applied".into(),
            message: "encoders now read raw + (...)".into(),
        },
    );
    assert!(app.report.is_none());
    assert!(
        app.log
            .iter()
            .any(|l| l.text.contains("another console applied a zero"))
    );
}

/// Issue 13, point 3: unticking a confirmation mid-move stops the head at once and pauses
/// the run; nothing moves until it is ticked again and Run is pressed; then the run ends
/// normally.
#[test]
fn withdrawing_a_confirmation_mid_run_stops_the_head_and_pauses() {
    let (mut app, mut robot, mut t) = ready();
    app.run_all(t).unwrap();
    // Frames until the head moves.
    let mut moving = false;
    for _ in 0..10_000 {
        t += 1.0 / 60.0;
        while let Some(r) = app.poll_request() {
            robot.handle(t, r);
        }
        for i in robot.tick(t) {
            app.handle(t, i);
        }
        app.tick(t);
        if robot.is_moving() {
            moving = true;
            break;
        }
    }
    assert!(moving);
    app.set_workspace_clear(t, false);
    assert_eq!(app.poll_request(), Some(RobotRequest::Stop));
    robot.handle(t, RobotRequest::Stop);
    assert!(!robot.is_moving());
    assert_eq!(app.run, RunState::Paused);
    assert!(app.pause_reason.as_deref().unwrap().contains("workspace"));
    // A minute later: nothing asked of the robot, no stall reported.
    let said = app.said;
    let end = t + 60.0;
    while t < end {
        t += 0.1;
        for i in robot.tick(t) {
            app.handle(t, i);
        }
        app.tick(t);
        assert!(app.poll_request().is_none(), "nothing moves while paused");
    }
    assert!(
        app.log
            .iter()
            .skip((said as usize).min(app.log.len()))
            .all(|l| !l.text.contains("stalled"))
    );
    assert!(app.run_all(t).unwrap_err().contains("workspace"));
    app.set_workspace_clear(t, true);
    app.run_all(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| {
        a.run == RunState::Finished
    });
    assert!(app.report.unwrap().verdict.is_success());
}

/// Issue 13, point 11: a paused run says paused and never reports a stall, however long.
#[test]
fn a_paused_run_never_stalls() {
    let (mut app, mut robot, mut t) = ready();
    app.step(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| {
        a.run == RunState::Paused
    });
    let end = t + 120.0;
    drive(&mut app, &mut robot, &mut t, |_, now| now >= end);
    assert!(
        app.log.iter().all(|l| !l.text.contains("stalled")),
        "{:?}",
        app.log
    );
    app.run_all(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| {
        a.run == RunState::Finished
    });
    let r = app.report.as_ref().unwrap();
    assert!(r.verdict.is_success(), "{:?}", r.verdict);
    assert!(
        r.robot_seconds < 100.0,
        "the pause is not robot time: {}",
        r.robot_seconds
    );
}

/// Issue 13, point 6: the verdict says why a run ended, with how long the page was silent.
#[test]
fn the_watchdog_verdict_says_how_long_the_page_was_silent() {
    let (mut app, mut robot, mut t) = ready();
    app.run_all(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| {
        !a.iterations.is_empty()
    });
    app.last_sent = Some(t - 1.3);
    app.handle(
        t,
        RobotInput::Status {
            state: "watchdog".into(),
            message: "the controller was silent".into(),
        },
    );
    assert_eq!(app.run, RunState::Finished);
    let (_, text) = summary::summarize(app.report.as_ref().unwrap(), app.end_reason.as_deref());
    assert!(
        text.contains("stopped by the bridge's watchdog: this page sent nothing for 1.3 s"),
        "{text}"
    );
}

/// Issue 13, point 4: the paper's methods compute no sigma: the bound stands in, marked as
/// such, and their result is never shown as meeting the target; the designed method's is.
#[test]
fn paper_methods_show_the_bound_and_are_never_green() {
    for method in [Method::Broyden, Method::Systematic] {
        let (mut app, mut robot, mut t) = ready_at(21, 1.0 / 60.0);
        app.method = method;
        app.run_all(t).unwrap();
        drive(&mut app, &mut robot, &mut t, |a, _| {
            a.run == RunState::Finished
        });
        let r = app.report.as_ref().unwrap();
        let u = summary::uncertainty(Some(r), None).unwrap();
        assert_eq!(u.kind, summary::UncertaintyKind::Bound, "{method}");
        let (tone, text) = summary::summarize(r, None);
        assert_ne!(tone, summary::Tone::Good, "{method}: {text}");
        assert!(text.contains("bound"), "{text}");
    }
    let (app, ..) = calibrated_at(21, 1.0 / 60.0);
    let r = app.report.as_ref().unwrap();
    assert_eq!(
        summary::uncertainty(Some(r), None).unwrap().kind,
        summary::UncertaintyKind::Sigma
    );
    let (tone, text) = summary::summarize(r, None);
    assert_eq!(tone, summary::Tone::Good, "{text}");
}

/// The designed method's 1σ meets the console's target at the console's defaults (10
/// samples per pose) in nearly every run, so green is reachable and means something.
#[test]
fn the_target_is_met_by_the_designed_method_at_the_defaults() {
    let mut over = Vec::new();
    for seed in 0..40 {
        let (app, ..) = calibrated_at(500 + seed, 0.1);
        let r = app.report.as_ref().unwrap();
        let (tone, text) = summary::summarize(r, None);
        if tone != summary::Tone::Good {
            over.push(text);
        }
    }
    assert!(over.len() <= 2, "{over:?}");
}

/// Issue 13, point 5: a zero applies once; the robot takes it as an absolute zero (a second
/// calibration after an apply is relative to the applied zero, and its apply lands on the
/// truth, not back near raw).
#[test]
fn a_zero_applies_once_and_a_second_one_adds_to_it() {
    let (mut app, mut robot, mut t) = calibrated_at(9, 1.0 / 60.0);
    let truth = robot.true_offsets();
    assert!(verified(&mut app, &mut robot, &mut t).pass);
    app.apply_zero(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| a.applied.is_some());
    assert!(app.apply_zero(t).unwrap_err().contains("already applied"));
    assert!(
        app.verify_blocked(t).is_some(),
        "the old zero pose means nothing now"
    );
    assert!(
        !app.workspace_clear,
        "the limits' numbers moved: confirm again"
    );
    let first = app.robot_zero;
    // A second calibration reads encoders that are near true angles already.
    app.set_workspace_clear(t, true);
    app.set_limits_confirmed(t, true);
    drive(&mut app, &mut robot, &mut t, |a, now| {
        a.motion_blocked(now).is_none()
    });
    app.run_all(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| {
        a.run == RunState::Finished
    });
    let second = app.report.as_ref().unwrap().offsets.unwrap();
    assert!(second.max_abs() < 0.05, "{second:?}");
    assert!(verified(&mut app, &mut robot, &mut t).pass);
    app.apply_zero(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| a.robot_zero != first);
    let sigma = app.report.as_ref().unwrap().sigma.unwrap();
    for k in 0..3 {
        let err = (app.robot_zero.get(k) - truth.get(k)).abs();
        assert!(err < 4.0 * sigma.get(k) + 1e-3, "joint {k}: {err}");
    }
}

/// Typed values are validated where they are typed: a bad samples/pose blocks Run with
/// the range, and is never clamped in silence.
#[test]
fn a_bad_field_blocks_run_with_its_range() {
    let (mut app, _robot, t) = ready();
    assert!(app.set_field("samples", "0"));
    let why = app.run_all(t).unwrap_err();
    assert!(why.contains("1 to 100"), "{why}");
    assert_eq!(
        app.config.samples_per_pose, 10,
        "the last valid value stays"
    );
    app.set_field("samples", "20");
    assert_eq!(app.config.samples_per_pose, 20);
    app.run_all(t).unwrap();
}
