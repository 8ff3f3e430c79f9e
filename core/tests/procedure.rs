//! The sans-IO procedure driven by hand: the order of commands, step-by-step driving, abort,
//! refused inputs that change nothing, stalls and short moves.

use headcal_core::sim::{SimConfig, SimulatedHead};
use headcal_core::{
    Calibration, Command, Event, ImuError, ImuReading, Joints, Method, MethodConfig, Observation,
    ObservationError, Verdict,
};

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

fn head() -> SimulatedHead {
    SimulatedHead::new(SimConfig::default())
}

/// Drives until the next iteration event (one Step of the console); returns it.
fn step(cal: &mut Calibration, head: &mut SimulatedHead, now: &mut f64) -> Option<Event> {
    loop {
        while let Some(e) = cal.poll_event() {
            if matches!(e, Event::Iteration(_) | Event::Finished(_)) {
                return Some(e);
            }
        }
        match cal.poll_command()? {
            Command::MoveTo { target } => {
                let reached = head.move_to(target).expect("inside limits");
                *now += 1.0;
                cal.handle_motion_done(*now, reached).unwrap();
            }
            Command::Sample { count } => {
                for _ in 0..count {
                    *now += 0.01;
                    cal.handle_observation(*now, head.sample()).unwrap();
                }
            }
            Command::Stop => {}
        }
    }
}

#[test]
fn first_command_samples_the_start_pose_then_moves() {
    let config = MethodConfig {
        samples_per_pose: 3,
        ..MethodConfig::default()
    };
    let mut cal = Calibration::new(Method::Broyden, config);
    assert_eq!(cal.poll_command(), Some(Command::Sample { count: 3 }));
    assert_eq!(cal.poll_command(), None);
    let mut h = head();
    for i in 0..3 {
        assert!(cal.poll_event().is_none());
        cal.handle_observation(i as f64, h.sample()).unwrap();
    }
    let Some(Event::Iteration(it)) = cal.poll_event() else {
        panic!("an iteration event after the third sample")
    };
    assert_eq!(it.iteration, 0);
    let Some(Command::MoveTo { target }) = cal.poll_command() else {
        panic!("a move after the first pose")
    };
    assert_eq!(it.next, Some(target));
    // Samples while moving are refused and change nothing.
    assert_eq!(
        cal.handle_observation(4.0, h.sample()),
        Err(ObservationError::NotSampling)
    );
    assert_eq!(cal.poses().len(), 1);
}

#[test]
fn stepping_gives_one_iteration_per_pose_until_the_report() {
    let mut cal = Calibration::new(Method::BroydenSafe, MethodConfig::default());
    let mut h = head();
    let mut now = 0.0;
    let mut iterations = 0;
    let report = loop {
        match step(&mut cal, &mut h, &mut now).expect("progress") {
            Event::Iteration(it) => {
                assert_eq!(it.iteration, iterations);
                iterations += 1;
            }
            Event::Finished(r) => break r,
            _ => unreachable!(),
        }
    };
    assert!(cal.is_finished());
    assert_eq!(report.iterations, iterations);
    assert_eq!(report.moves, iterations - 1);
    assert!(report.moves <= 10);
    assert_eq!(report.residual_history.len(), iterations);
    let err = (report.offsets.unwrap() - h.true_offsets()).max_abs();
    assert!(err < 0.1, "error {err}");
    assert!(report.robot_seconds > 0.0);
    let sigma = report.sigma.expect("model-based methods report sigma");
    assert!(sigma.max_abs() > 0.0 && sigma.max_abs() < 0.1);
}

#[test]
fn abort_stops_the_head_and_ends_with_the_estimate_so_far() {
    let mut cal = Calibration::new(Method::Designed, MethodConfig::default());
    let mut h = head();
    let mut now = 0.0;
    for _ in 0..4 {
        step(&mut cal, &mut h, &mut now);
    }
    cal.abort();
    assert!(
        cal.has_ended() && !cal.is_finished(),
        "the stop is still owed"
    );
    assert_eq!(cal.poll_command(), Some(Command::Stop));
    assert_eq!(cal.poll_command(), None);
    assert!(cal.is_finished());
    let report = cal.report().unwrap();
    assert_eq!(report.verdict, Verdict::Aborted);
    assert!(report.offsets.is_some());
    assert_eq!(
        cal.handle_observation(now, h.sample()),
        Err(ObservationError::Finished)
    );
    let finished = std::iter::from_fn(|| cal.poll_event()).any(|e| matches!(e, Event::Finished(_)));
    assert!(finished);
    cal.abort(); // idempotent
    assert_eq!(cal.poll_command(), None);
}

#[test]
fn bad_samples_are_refused_with_their_error_and_lose_nothing() {
    let mut cal = Calibration::new(Method::Systematic, MethodConfig::default());
    let _ = cal.poll_command();
    let mut h = head();
    let good = h.sample();
    let mut nan = good;
    if let ImuReading::Orientation { matrix } = &mut nan.imu {
        matrix[0][0] = f64::NAN;
    }
    assert_eq!(
        cal.handle_observation(0.0, nan),
        Err(ObservationError::Invalid(ImuError::NotFinite))
    );
    let scaled = Observation {
        imu: ImuReading::Orientation {
            matrix: [[3.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 3.0]],
        },
        ..good
    };
    assert!(matches!(
        cal.handle_observation(0.0, scaled),
        Err(ObservationError::Invalid(ImuError::NotRotation { .. }))
    ));
    let accel = Observation {
        imu: ImuReading::SpecificForce {
            force: [0.0, 0.0, 9.8],
        },
        ..good
    };
    assert!(matches!(
        cal.handle_observation(0.0, accel),
        Err(ObservationError::Invalid(ImuError::WrongKind { .. }))
    ));
    let far = Observation {
        encoders: Joints::new(2.0, 0.0, 0.0),
        ..good
    };
    assert!(matches!(
        cal.handle_observation(0.0, far),
        Err(ObservationError::Invalid(ImuError::Encoders(_)))
    ));
    assert!(cal.poses().is_empty());
    assert_eq!(
        cal.handle_motion_done(0.0, Joints::ZERO),
        Err(ObservationError::NotMoving)
    );
    // The first refusal is said once; the core asks for the refused samples again itself
    // (the driver fed more than it was asked for: one command for the one missing).
    let Some(Event::Warning { message }) = cal.poll_event() else {
        panic!("a warning for the refused sample")
    };
    assert!(message.contains("asking for another"), "{message}");
    assert_eq!(cal.poll_event(), None, "said once per pose");
    assert_eq!(cal.poll_command(), Some(Command::Sample { count: 1 }));
    // The good sample still completes the pose.
    cal.handle_observation(0.1, good).unwrap();
    assert_eq!(cal.poses().len(), 1);
    assert!(matches!(cal.poll_command(), Some(Command::MoveTo { .. })));
}

#[test]
fn endless_bad_samples_fail_the_calibration_with_a_reason() {
    let config = MethodConfig {
        max_rejected_samples: 5,
        ..MethodConfig::default()
    };
    let mut cal = Calibration::new(Method::Designed, config);
    let _ = cal.poll_command();
    let bad = Observation {
        encoders: Joints::ZERO,
        imu: ImuReading::Orientation {
            matrix: [[0.0; 3]; 3],
        },
    };
    for _ in 0..6 {
        assert!(cal.handle_observation(0.0, bad).is_err());
    }
    // Ended, but not finished until its stop is polled: a driver that leaves its loop on
    // `is_finished()` before polling would otherwise drop the stop (issue 11).
    assert!(cal.has_ended());
    assert!(!cal.is_finished());
    assert_eq!(cal.poll_command(), Some(Command::Stop));
    assert!(cal.is_finished());
    let Verdict::Failed { reason } = &cal.report().unwrap().verdict else {
        panic!("failed verdict")
    };
    assert!(reason.contains("refused"), "{reason}");
}

#[test]
fn a_stalled_imu_stream_is_reported_once_and_a_short_move_warns() {
    let mut cal = Calibration::new(Method::Broyden, MethodConfig::default());
    let _ = cal.poll_command();
    let mut h = head();
    cal.handle_observation(0.0, h.sample()).unwrap();
    let _ = cal.poll_event();
    let Some(Command::MoveTo { target }) = cal.poll_command() else {
        panic!("move")
    };
    // Motor stops short of the target.
    let short = target * 0.5;
    cal.handle_motion_done(1.0, short).unwrap();
    assert!(matches!(cal.poll_event(), Some(Event::Warning { .. })));
    assert_eq!(cal.poll_command(), Some(Command::Sample { count: 1 }));
    let deadline = cal.poll_timeout().expect("a deadline while sampling");
    cal.handle_timeout(deadline - 0.5);
    assert!(cal.poll_event().is_none());
    cal.handle_timeout(deadline + 0.1);
    assert!(matches!(cal.poll_event(), Some(Event::Stalled { .. })));
    assert_eq!(cal.poll_timeout(), None, "reported once");
    h.set_encoders(short);
    cal.handle_observation(deadline + 1.0, h.sample()).unwrap();
    assert!(cal.poll_timeout().is_some(), "re-armed by progress");
}

#[test]
fn a_move_outside_the_limits_is_never_commanded() {
    // The paper's Broyden with limits too tight to reach the zero.
    let config = MethodConfig {
        limits: headcal_core::JointLimits::symmetric(Joints::splat(0.1)),
        ..MethodConfig::default()
    };
    let mut cal = Calibration::new(Method::Broyden, config.clone());
    let mut h = SimulatedHead::new(SimConfig {
        limits: config.limits,
        ..SimConfig::default()
    });
    let mut now = 0.0;
    while let Some(e) = step(&mut cal, &mut h, &mut now) {
        if let Event::Finished(r) = e {
            assert!(
                matches!(r.verdict, Verdict::Failed { .. }),
                "{:?}",
                r.verdict
            );
            assert!(r.verdict.reason().contains("limits"));
            return;
        }
    }
    panic!("did not finish");
}

#[test]
fn systematic_refuses_fewer_than_six_probe_poses() {
    let config = MethodConfig {
        probe_poses: vec![[0.0, 0.0], [0.3, 0.0], [0.0, 0.3]],
        ..MethodConfig::default()
    };
    let mut cal = Calibration::new(Method::Systematic, config);
    let mut h = head();
    let mut now = 0.0;
    let Some(Event::Iteration(it)) = step(&mut cal, &mut h, &mut now) else {
        panic!("an iteration")
    };
    assert!(matches!(it.verdict, Verdict::Failed { .. }));
    assert!(
        it.verdict.reason().contains("at least 6"),
        "{}",
        it.verdict.reason()
    );
    assert!(
        cal.is_finished(),
        "a planner's verdict at rest owes no stop"
    );
}

/// A driver written the common way (leave on `is_finished()`, then poll) must still send the
/// stop of a run that failed or was aborted between two polls: the stop is never dropped.
#[test]
fn a_driver_that_leaves_on_is_finished_still_gets_the_stop() {
    for end in ["abort", "refused samples"] {
        let mut cal = Calibration::new(Method::Designed, MethodConfig::default());
        let mut h = head();
        let mut now = 0.0;
        step(&mut cal, &mut h, &mut now);
        match end {
            "abort" => cal.abort(),
            _ => {
                // Finish the move the first iteration asked for, so that samples are wanted.
                let Some(Command::MoveTo { target }) = cal.poll_command() else {
                    panic!("a move after the first pose")
                };
                let reached = h.move_to(target).expect("inside limits");
                cal.handle_motion_done(now + 1.0, reached).unwrap();
                let bad = Observation {
                    encoders: reached,
                    imu: ImuReading::Orientation {
                        matrix: [[0.0; 3]; 3],
                    },
                };
                for _ in 0..10_000 {
                    if cal.has_ended() {
                        break;
                    }
                    assert!(cal.handle_observation(now + 1.0, bad).is_err());
                }
                assert!(cal.has_ended(), "refused samples end the run");
            }
        }
        let mut sent = Vec::new();
        loop {
            while cal.poll_event().is_some() {}
            if cal.is_finished() {
                break;
            }
            match cal.poll_command() {
                Some(c) => sent.push(c),
                None => break,
            }
        }
        assert_eq!(sent.last(), Some(&Command::Stop), "{end}: {sent:?}");
    }
}
