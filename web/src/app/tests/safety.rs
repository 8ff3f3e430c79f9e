//! Issue 13's safety and honesty rules on the app, driven with the offline robot on a fake
//! clock: results bound to their robot, confirmations that pause a run, a paused run that
//! never stalls, verdicts that say why and how sure, a zero applied once.

use super::super::*;
use super::{calibrated_at, drive, ready, ready_at};
use crate::robot::{OfflineRobot, RobotInput, RobotRequest};
use headcal_core::protocol::StatusState;
use headcal_core::{Joints, Method};

/// The connection a live bridge gives, as the live link reports it.
pub(super) fn live_hello(app: &mut App, t: f64, session: &str, robot: &str) {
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
        joint_names: Joints::NAMES.map(String::from),
        max_offset: 30f64.to_radians(),
        target_sigma: None,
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
            imu_preset: None,
        },
    );
}

/// Runs verify on a calibrated app and waits for its result.
pub(super) fn verified(app: &mut App, robot: &mut OfflineRobot, t: &mut f64) -> VerifyResult {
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
    assert!(
        app.apply_zero(t)
            .unwrap_err()
            .to_string()
            .contains("session")
    );
    // A zero applied by someone else: every encoder value moved; the result goes.
    app.handle(
        t,
        RobotInput::Status {
            state: StatusState::ZeroApplied,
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
    // The head stops where it is and settles (0.1 s at most), as the bridge's does.
    let at_stop = robot.encoders(t);
    let settled = t + 0.2;
    while t < settled {
        t += 1.0 / 60.0;
        for i in robot.tick(t) {
            app.handle(t, i);
        }
        app.tick(t);
    }
    assert!(!robot.is_moving());
    assert!(
        (robot.encoders(t) - at_stop).max_abs() < 1e-9,
        "stopped where it was"
    );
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
    assert!(
        app.run_all(t)
            .unwrap_err()
            .to_string()
            .contains("workspace")
    );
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
            state: StatusState::Watchdog,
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
    assert!(
        app.apply_zero(t)
            .unwrap_err()
            .to_string()
            .contains("already applied")
    );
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
    let why = app.run_all(t).unwrap_err().to_string();
    assert!(why.contains("1 to 100"), "{why}");
    assert_eq!(
        app.config.samples_per_pose, 10,
        "the last valid value stays"
    );
    app.set_field("samples", "20");
    assert_eq!(app.config.samples_per_pose, 20);
    app.run_all(t).unwrap();
}

/// Issue 13, points 5 and 19: the JSON says when, which robot and session, the Verify
/// result, whether (and when) the zero was applied, and its units; the export panel's text
/// says the zero was applied.
#[test]
fn exports_say_when_where_and_whether_applied() {
    let (mut app, mut robot, mut t) = calibrated_at(12, 1.0 / 60.0);
    app.unix_at_zero = 1_714_566_896.0 - t;
    let json = |app: &App, t: f64| -> serde_json::Value {
        let ctx = crate::export::ExportContext::of(app, t, None).unwrap();
        serde_json::from_str(&crate::export::report_json(&ctx)).unwrap()
    };
    let before = json(&app, t);
    assert_eq!(before["exported_at"], "2024-05-01 12:34:56 UTC");
    assert_eq!(before["units"]["angles"], "rad");
    assert_eq!(before["origin"]["robot"], "simulated head");
    assert_eq!(before["origin"]["session"], OFFLINE_SESSION);
    assert!(before["verify"].is_null() && before["zero_applied"].is_null());
    assert!(before["simulator_truth"].is_object());
    assert!(verified(&mut app, &mut robot, &mut t).pass);
    app.apply_zero(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| a.applied.is_some());
    let after = json(&app, t);
    assert_eq!(after["verify"]["pass"], true);
    assert_eq!(after["zero_applied"]["offsets"], after["report"]["offsets"]);
    assert!(
        after["zero_applied"]["at"]
            .as_str()
            .unwrap()
            .ends_with("UTC")
    );
    let ctx = crate::export::ExportContext::of(&app, t, None).unwrap();
    let text = crate::export::with_applied_note(&ctx, "the file's diff".into());
    assert!(
        text.starts_with("APPLIED on simulated head (session offline demo)")
            && text.contains("Do not apply these offsets again")
            && text.ends_with("the file's diff"),
        "{text}"
    );
}

/// Issue 17: a `stopped` the robot did not confirm (its link is lost) is said as an error,
/// in red, not as "head stopped"; a confirmed one is news, not an error.
#[test]
fn an_unconfirmed_stop_is_said_as_an_error() {
    let p = crate::live::Protocol::new(None);
    for (confirmed, json) in [
        (
            false,
            r#"{"type":"stopped","id":null,"encoders":{"tilt":0,"swing":0,"pan":0},"reason":"stop requested; NOT delivered: the robot link is lost (x)","stop_confirmed":false}"#,
        ),
        (
            true,
            r#"{"type":"stopped","id":null,"encoders":{"tilt":0,"swing":0,"pan":0},"reason":"stop requested","stop_confirmed":true}"#,
        ),
    ] {
        let (mut app, _, t) = ready();
        let input = p
            .decode(crate::live::parse(json).expect("a stopped"))
            .expect("an input");
        app.handle(t, input);
        let errors: Vec<&str> = app
            .log
            .iter()
            .filter(|l| l.level == Level::Error)
            .map(|l| l.text.as_str())
            .collect();
        if confirmed {
            assert!(errors.is_empty(), "{errors:?}");
        } else {
            assert!(
                errors.iter().any(|e| e.contains("STOP NOT CONFIRMED")),
                "{errors:?}"
            );
        }
    }
}
