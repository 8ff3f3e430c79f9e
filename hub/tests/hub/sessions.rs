//! The hub's rules about sessions on virtual time: the control lease, stops from observers,
//! interrupted runs told to the next hello, and what a controlling session records.

use crate::pair::{Pair, TICK, TOKEN, code, is_stopped};
use headcal_core::Joints;
use headcal_core::protocol::{ClientMessage, ErrorCode, Role, ServerMessage, StatusState};
use headcal_hub::RecordAction;
use headcal_hub::record::RecordEvent;

#[test]
fn the_lease_passes_only_by_request() {
    let mut p = Pair::icub();
    p.controller(1);
    let hello = p.join(2, true);
    assert!(matches!(
        hello,
        ServerMessage::Hello {
            role: Role::Observe,
            ..
        }
    ));
    let e = p.wait(2, 0.0, "control_taken", |m| {
        code(m) == Some(ErrorCode::ControlTaken)
    });
    assert!(e.t <= p.now());
    for m in [
        p.request(2, |id| ClientMessage::Move {
            id,
            target: Joints::ZERO,
        }),
        p.request(2, |id| ClientMessage::Sample { id, count: 1 }),
        p.request(2, |id| ClientMessage::ApplyZero {
            id,
            offsets: Joints::ZERO,
        }),
    ] {
        assert_eq!(code(&m.message), Some(ErrorCode::NotController));
    }
    let m = p.request(2, |id| ClientMessage::RequestControl {
        id,
        token: TOKEN.into(),
    });
    assert_eq!(code(&m.message), Some(ErrorCode::ControlTaken));
    p.leave(1);
    p.status(2, StatusState::ControlFree, 0.0);
    // Free, but not given: the observer is still an observer until it asks.
    let m = p.request(2, |id| ClientMessage::Move {
        id,
        target: Joints::ZERO,
    });
    assert_eq!(code(&m.message), Some(ErrorCode::NotController));
    // (A wrong token never reaches the hub: the session machine answers it, see
    // session_machine.rs.)
    let m = p.request(2, |id| ClientMessage::RequestControl {
        id,
        token: TOKEN.into(),
    });
    assert!(matches!(
        m.message,
        ServerMessage::Role {
            role: Role::Control,
            ..
        }
    ));
    let m = p.request(2, |id| ClientMessage::Sample { id, count: 3 });
    assert!(matches!(&m.message, ServerMessage::Samples { samples, .. } if samples.len() == 3));
    let m = p.request(2, |id| ClientMessage::ReleaseControl { id });
    assert!(matches!(
        m.message,
        ServerMessage::Role {
            role: Role::Observe,
            ..
        }
    ));
    let m = p.request(2, |id| ClientMessage::Sample { id, count: 3 });
    assert_eq!(code(&m.message), Some(ErrorCode::NotController));
    // A third client asking for control in its hello now gets it.
    let hello = p.join(3, true);
    assert!(matches!(
        hello,
        ServerMessage::Hello {
            role: Role::Control,
            ..
        }
    ));
}

#[test]
fn a_stop_from_an_observer_stops_the_head_and_the_controller_is_told() {
    let mut p = Pair::icub();
    p.controller(1);
    p.join(2, false);
    p.send(1, |id| ClientMessage::Move {
        id,
        target: Joints::new(0.0, 0.0, 1.0),
    });
    p.run_to(0.6);
    p.send(1, |id| ClientMessage::Ping { id });
    let stop = p.request(2, |id| ClientMessage::Stop { id });
    let ServerMessage::Stopped { id, reason, .. } = &stop.message else {
        panic!("{:?}", stop.message)
    };
    assert!(id.is_some(), "the observer's copy carries its id");
    assert!(reason.contains("observer test-client (s2)"), "{reason}");
    let told = p.take(1, is_stopped).expect("the controller is told");
    let ServerMessage::Stopped { id, reason, .. } = told.message else {
        unreachable!()
    };
    assert_eq!(
        id, None,
        "another client's request id is not the controller's"
    );
    assert!(reason.contains("stopped by observer"), "{reason}");
    let done = p.wait(1, 1.0, "move_done", |m| {
        matches!(m, ServerMessage::MoveDone { .. })
    });
    let ServerMessage::MoveDone {
        encoders, reached, ..
    } = done.message
    else {
        unreachable!()
    };
    assert!(!reached && (encoders.pan - 0.3).abs() <= TICK, "{encoders}");
    assert!(
        p.log
            .iter()
            .any(|l| l.contains("stop from observer test-client (s2)"))
    );
    let by = p.records.iter().find_map(|r| match r {
        RecordAction::Line(l) => match &l.event {
            RecordEvent::Stopped { by, .. } => by.clone(),
            _ => None,
        },
        _ => None,
    });
    assert_eq!(
        by.as_deref(),
        Some("test-client (s2)"),
        "recorded who stopped it"
    );
}

#[test]
fn a_run_cut_off_mid_move_is_told_to_the_next_hello() {
    let mut p = Pair::icub();
    p.controller(1);
    p.robot
        .hub_mut()
        .recording_named("session-1-s1.jsonl".into());
    p.request(1, |id| ClientMessage::Sample { id, count: 10 });
    p.move_to(1, Joints::new(0.2, 0.0, 0.0));
    p.send(1, |id| ClientMessage::Move {
        id,
        target: Joints::new(0.4, 0.0, 0.0),
    });
    p.run_to(p.now() + 0.2);
    let left = p.now();
    p.leave(1);
    let ServerMessage::Hello { interrupted, .. } = p.join(2, true) else {
        panic!()
    };
    let run = interrupted.expect("the run is reported");
    assert_eq!(run.session, "s1");
    assert_eq!(run.time, left);
    assert!(
        run.reason.contains("disconnected during a move"),
        "{}",
        run.reason
    );
    assert_eq!(run.recording.as_deref(), Some("session-1-s1.jsonl"));
    assert_eq!((run.moves, run.samples), (2, 1));
    assert_eq!(run.idle_s, 0.0, "a move was in progress");
    // Every later hello says it too, until a controller works the robot again.
    let ServerMessage::Hello { interrupted, .. } = p.join(3, false) else {
        panic!()
    };
    assert!(interrupted.is_some());
    // (The stopped head settles first: a sample now would be busy.)
    p.run_to(p.now() + 0.5);
    let m = p.request(2, |id| ClientMessage::Sample { id, count: 1 });
    assert!(
        matches!(m.message, ServerMessage::Samples { .. }),
        "{:?}",
        m.message
    );
    let ServerMessage::Hello { interrupted, .. } = p.join(4, false) else {
        panic!()
    };
    assert!(interrupted.is_none());
}

#[test]
fn a_finished_or_long_idle_run_is_not_interrupted_but_a_watchdog_stop_is() {
    // Reported: finished.
    let mut p = Pair::icub();
    p.controller(1);
    p.move_to(1, Joints::new(0.2, 0.0, 0.0));
    let report = headcal_core::sim::run(
        &mut headcal_core::Calibration::new(headcal_core::Method::Designed, Default::default()),
        &mut headcal_core::SimulatedHead::new(Default::default()),
    );
    p.request(1, |id| ClientMessage::Report {
        id,
        report: Box::new(report),
    });
    p.leave(1);
    assert!(matches!(
        p.join(2, false),
        ServerMessage::Hello {
            interrupted: None,
            ..
        }
    ));
    // Idle for more than a minute after its last move: nothing was in progress.
    let mut p = Pair::icub();
    p.controller(1);
    p.move_to(1, Joints::new(0.2, 0.0, 0.0));
    // (Keeping its lease meanwhile, as a real client's keep-alive does.)
    p.run_talking(1, p.now() + 61.0);
    p.leave(1);
    assert!(matches!(
        p.join(2, false),
        ServerMessage::Hello {
            interrupted: None,
            ..
        }
    ));
    // Stopped by the watchdog mid-move: interrupted, with the watchdog's reason.
    let mut p = Pair::icub();
    p.controller(1);
    p.send(1, |id| ClientMessage::Move {
        id,
        target: Joints::new(1.0, 0.0, 0.0),
    });
    p.status(1, StatusState::Watchdog, 2.0);
    let ServerMessage::Hello { interrupted, .. } = p.join(2, false) else {
        panic!()
    };
    assert!(
        interrupted
            .expect("reported")
            .reason
            .starts_with("watchdog")
    );
}

#[test]
fn the_controllers_session_is_recorded_as_typed_lines() {
    let mut p = Pair::icub();
    p.controller(1);
    p.request(1, |id| ClientMessage::Sample { id, count: 4 });
    p.move_to(1, Joints::new(0.1, 0.0, 0.0));
    p.leave(1);
    assert!(matches!(p.records.first(), Some(RecordAction::Open { session }) if session == "s1"));
    assert!(matches!(p.records.last(), Some(RecordAction::Close)));
    let kinds: Vec<String> = p
        .records
        .iter()
        .filter_map(|r| match r {
            RecordAction::Line(l) => {
                let v: serde_json::Value = serde_json::from_str(&l.to_json()).unwrap();
                Some(v["kind"].as_str().unwrap().to_string())
            }
            _ => None,
        })
        .collect();
    assert_eq!(
        kinds,
        ["start", "command", "samples", "command", "move_done", "end"],
        "pings are not recorded"
    );
}
