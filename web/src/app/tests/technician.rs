//! Issue 20's safety points on the app, driven with the offline robot on a fake clock: a
//! pan the data cannot determine is never applied (1), a STOP that cannot be sent is shown
//! beside the button (2), a lost bridge says the head may still be moving (4), and a sigma
//! is shown only once it means something, an aborted run's result marked partial (6).

use super::super::*;
use super::safety::{live_hello, verified};
use super::{drive, drive_at};
use crate::export::{ExportContext, report_json};
use crate::robot::{OfflineRobot, RobotInput, RobotRequest};
use headcal_core::Method;
use headcal_core::sim::SimConfig;

/// The offline demo on the paper's head with `offsets` (degrees), ready to move.
fn ready_on(offsets_deg: [f64; 3]) -> (App, OfflineRobot, f64) {
    let mut sim = SimConfig::random(3, 0.3);
    sim.offsets = Joints::from_array(offsets_deg).to_radians();
    let mut app = App::new(Mode::Offline);
    let mut robot = OfflineRobot::new(sim.clone());
    app.connect_offline(0.0, &sim);
    let mut t = 0.0;
    drive(&mut app, &mut robot, &mut t, |a, t| {
        a.imu.len() >= 20 && a.imu_status(t).still
    });
    app.workspace_clear = true;
    app.limits_confirmed = true;
    (app, robot, t)
}

/// Point 1: the head starts nearly upright, the paper's systematic method reads pan from
/// that pose alone: the page says pan cannot be determined, shows no number for it, and
/// Apply zero leaves pan's zero as it was (tilt and swing alone).
#[test]
fn a_pan_the_start_pose_cannot_see_is_said_and_never_applied() {
    let (mut app, mut robot, mut t) = ready_on([0.2, -0.2, -0.3]);
    app.method = Method::Systematic;
    app.run_all(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| {
        a.run == RunState::Finished
    });
    let r = app.report.clone().unwrap();
    assert!(r.verdict.is_success(), "{:?}", r.verdict);
    let (tone, text) = summary::summarize(&r, None);
    assert_ne!(tone, summary::Tone::Good, "{text}");
    assert!(text.contains("pan cannot be determined"), "{text}");
    let (cell, detail) = summary::joint_estimate(Some(&r), None, 2);
    assert_eq!(cell, "cannot be determined", "{detail}");
    let (tilt, _) = summary::joint_estimate(Some(&r), None, 0);
    assert!(tilt.ends_with('°'), "{tilt}");
    assert!(verified(&mut app, &mut robot, &mut t).pass);
    app.apply_zero(t).unwrap();
    let sent = std::iter::from_fn(|| app.poll_request())
        .find_map(|q| match q {
            RobotRequest::ApplyZero { offsets } => Some(offsets),
            _ => None,
        })
        .expect("the zero of tilt and swing is applied");
    let o = r.offsets.unwrap();
    assert_eq!(sent.pan, 0.0, "pan's zero is left as it was, not {}", o.pan);
    assert_eq!((sent.tilt, sent.swing), (o.tilt, o.swing));
    assert!(
        app.log
            .iter()
            .any(|l| l.text.contains("determined joints only")),
        "the log says what was applied"
    );
}

/// Point 2: the plain URL's offline demo has no robot: a STOP there is shown beside the
/// button as not sent, with what to do instead.
#[test]
fn a_stop_with_no_robot_is_shown_as_not_sent_beside_the_button() {
    let mut app = App::new(Mode::Offline);
    assert!(!app.stop_note(false).loud);
    app.stop_now(1.0);
    let note = app.stop_note(false);
    assert!(note.loud, "{note:?}");
    assert!(note.text.starts_with("STOP NOT SENT"), "{}", note.text);
    assert!(note.text.contains("e-stop"), "{}", note.text);
    assert!(app.poll_request().is_none());
    // A live page whose link is gone (watch-only or not): the same.
    let mut app = App::new(Mode::Live);
    live_hello(&mut app, 0.0, "s1", "sim");
    app.handle(0.5, RobotInput::Role { controller: false });
    assert_eq!(
        app.stop_note(true).text,
        "watching only: STOP asks the bridge to stop the head"
    );
    app.connection = Connection::Reconnecting {
        attempt: 0,
        retry_at: 2.0,
        reason: "bridge unreachable".into(),
    };
    app.stop_now(1.0);
    let note = app.stop_note(true);
    assert!(note.loud && note.text.contains("STOP NOT SENT"), "{note:?}");
    // A request the link itself could not send (the shell's route, the socket's send).
    let mut app = App::new(Mode::Live);
    live_hello(&mut app, 0.0, "s1", "sim");
    app.not_sent(1.0, &RobotRequest::Stop, "not connected");
    assert!(app.stop_note(false).loud);
}

/// Point 4: the bridge dies mid-run: nothing says it stopped the head; the page says the
/// head may still be moving and to use the e-stop, beside STOP too.
#[test]
fn a_bridge_lost_mid_run_is_said_to_stop_nothing() {
    let (mut app, mut robot, mut t) = ready_on([5.0, -3.0, 2.0]);
    app.run_all(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| a.iterations.len() >= 2);
    app.mode = Mode::Live;
    app.handle(
        t,
        RobotInput::Disconnected {
            reason: "closed (code 1006)".into(),
        },
    );
    app.connection = Connection::Reconnecting {
        attempt: 0,
        retry_at: t + 1.0,
        reason: "bridge unreachable".into(),
    };
    let why = app.end_reason.clone().unwrap();
    assert!(!why.contains("the bridge stops the head"), "{why}");
    assert!(
        why.contains("bridge unreachable: the head may still be moving; use the robot's e-stop"),
        "{why}"
    );
    let (_, line) = summary::status_line(&app, t);
    assert!(line.contains("the head may still be moving"), "{line}");
    let note = app.stop_note(false);
    assert!(note.loud && note.text.contains("e-stop"), "{note:?}");
    // The bridge comes back; the link's hello only watches: the page says control is the
    // technician's to take, and STOP asks the bridge again.
    app.handle(
        t + 2.0,
        RobotInput::Connected {
            session: "s2".into(),
            robot: None,
            controller: false,
        },
    );
    assert!(
        app.log
            .iter()
            .any(|l| l.text.contains("taking control is yours to do")),
        "{:?}",
        app.log
    );
    assert_eq!(
        app.stop_note(true).text,
        "watching only: STOP asks the bridge to stop the head"
    );
}

/// Point 6: on a BNO055-class head the first poses cannot separate the extended model's
/// parameters: the page says the uncertainty is not yet meaningful, with no ±; an aborted
/// run's result is marked partial in the page and in its JSON.
#[test]
fn mid_run_sigmas_wait_until_meaningful_and_an_abort_is_partial() {
    let mut app = App::new(Mode::Offline);
    assert!(app.set_field("sim-preset", "bno055"));
    assert!(app.set_field("seed", "3"));
    let sim = app.form.sim_config().unwrap();
    let mut robot = OfflineRobot::new(sim.clone());
    app.connect_offline_preset(0.0, &sim, app.form.preset());
    let mut t = 0.0;
    drive_at(&mut app, &mut robot, &mut t, 0.1, |a, t| {
        a.imu.len() >= 20 && a.imu_status(t).still
    });
    app.workspace_clear = true;
    app.limits_confirmed = true;
    app.run_all(t).unwrap();
    drive_at(&mut app, &mut robot, &mut t, 0.1, |a, _| {
        a.iterations.iter().any(|i| i.estimate.is_some())
    });
    let last = app.last_iteration().unwrap().clone();
    let (cell, _) = summary::joint_estimate(None, Some(&last), 0);
    assert!(cell.contains("uncertainty not yet meaningful"), "{cell}");
    assert!(!cell.contains('±'), "{cell}");
    assert!(summary::uncertainty(None, Some(&last)).is_none());
    app.abort(t);
    drive_at(&mut app, &mut robot, &mut t, 0.1, |a, _| a.report.is_some());
    let r = app.report.clone().unwrap();
    assert!(r.partial);
    let (_, text) = summary::summarize(&r, app.end_reason.as_deref());
    if r.offsets.is_some() {
        assert!(text.contains("PARTIAL RESULT"), "{text}");
    }
    let ctx = ExportContext::of(&app, t, None).unwrap();
    let json: serde_json::Value = serde_json::from_str(&report_json(&ctx)).unwrap();
    assert_eq!(json["report"]["partial"], true, "{json}");
}
