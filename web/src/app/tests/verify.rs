//! Verify on an extended-model head and on a head that creeps after its moves (issue 19
//! §5, the page's check): the reading is compared with the fitted model's prediction at the
//! encoders reached, the core's own final check, and sampled only once the head is still.

use super::extended::ready_with;
use super::*;
use crate::robot::RobotRequest;
use headcal_core::{ImuReading, Joints, Observation};

/// A BNO055 head (misalignment, bias and scale drawn), calibrated with the extended model.
fn calibrated_bno055() -> (App, OfflineRobot, f64) {
    let (mut app, mut robot, mut t) = ready_with("bno055", &[("samples", "50")]);
    app.run_all(t).unwrap();
    drive(&mut app, &mut robot, &mut t, |a, _| {
        a.run == RunState::Finished
    });
    let report = app.report.as_ref().unwrap();
    assert!(report.verdict.is_success(), "{:?}", report.verdict);
    assert!(report.model.is_some(), "the extended model ran");
    (app, robot, t)
}

/// The samples of the check, as the page received them (the log keeps none).
fn upright_residual_of(app: &App, samples: &[Observation]) -> f64 {
    let mut up = nalgebra::Vector3::zeros();
    for s in samples {
        up += s.imu.up();
    }
    up /= samples.len() as f64;
    let r = app.config.head.upright_residual(&up);
    r[0].hypot(r[1])
}

/// What the simulated link does to the verify: the servo stopping `sag` short of every
/// move's target (the head really is there: encoders and IMU agree), encoders reading
/// `creep(t)` (radians, every joint) off while the head creeps to rest, and the samples'
/// IMU turned by `turn` about the sensor's x axis (radians: a head whose true zero is not
/// the estimated one).
struct Link {
    sag: Joints,
    creep: Box<dyn Fn(f64) -> f64>,
    turn: f64,
}

impl Link {
    fn plain() -> Self {
        Link {
            sag: Joints::ZERO,
            creep: Box::new(|_| 0.0),
            turn: 0.0,
        }
    }
}

fn turned(o: &mut Observation, angle: f64) {
    if let ImuReading::SpecificForce { force } = &mut o.imu {
        let (s, c) = angle.sin_cos();
        let [x, y, z] = *force;
        *force = [x, c * y - s * z, s * y + c * z];
    }
}

/// Drives page and robot through `link` until `until`; returns the page times at which the
/// page asked for samples.
fn drive_link(
    app: &mut App,
    robot: &mut OfflineRobot,
    t: &mut f64,
    link: &Link,
    mut until: impl FnMut(&App, f64) -> bool,
) -> Vec<f64> {
    let mut sampled = Vec::new();
    for _ in 0..100_000 {
        if until(app, *t) {
            return sampled;
        }
        *t += 1.0 / 60.0;
        while let Some(r) = app.poll_request() {
            let r = match r {
                RobotRequest::Move { target } => RobotRequest::Move {
                    target: target + link.sag,
                },
                RobotRequest::Sample { count } => {
                    sampled.push(*t);
                    RobotRequest::Sample { count }
                }
                r => r,
            };
            robot.handle(*t, r);
        }
        let c = (link.creep)(*t);
        for mut i in robot.tick(*t) {
            match &mut i {
                RobotInput::Imu { observation, .. } => {
                    observation.encoders = observation.encoders + Joints::splat(c);
                }
                RobotInput::Samples { samples: s, .. } => {
                    for o in s.iter_mut() {
                        o.encoders = o.encoders + Joints::splat(c);
                        turned(o, link.turn);
                    }
                }
                _ => {}
            }
            app.handle(*t, i);
        }
        app.tick(*t);
    }
    panic!("condition never reached: {:?}", app.verify);
}

fn done(app: &App) -> VerifyResult {
    match app.verify {
        Some(Verify::Done(v)) => v,
        ref other => panic!("verify not done: {other:?}"),
    }
}

/// Until the verify move has ended (settling or already sampling).
fn arrived(a: &App, _: f64) -> bool {
    matches!(
        a.verify,
        Some(Verify::Settling { .. } | Verify::Sampling { .. } | Verify::Done(_))
    )
}

/// On a head with bias, misalignment and scale, a converged extended fit passes Verify: the
/// check compares with the fitted model, not with "upright". The old rule (upright residual
/// against the same floor) fails these very samples, which the test shows too.
#[test]
fn a_converged_extended_fit_passes_verify_on_a_biased_misaligned_head() {
    let (mut app, mut robot, mut t) = calibrated_bno055();
    let sources = robot.config().sources;
    assert!(
        sources.bias.iter().any(|b| *b != 0.0) && sources.mount.iter().any(|m| *m != 0.0),
        "the head has the error sources: {sources:?}"
    );
    app.start_verify(t).unwrap();
    let mut seen: Vec<Observation> = Vec::new();
    for _ in 0..100_000 {
        if matches!(app.verify, Some(Verify::Done(_))) {
            break;
        }
        t += 1.0 / 60.0;
        while let Some(r) = app.poll_request() {
            robot.handle(t, r);
        }
        for i in robot.tick(t) {
            if let RobotInput::Samples { samples: s, .. } = &i {
                seen.extend(s.iter().cloned());
            }
            app.handle(t, i);
        }
        app.tick(t);
    }
    let v = done(&app);
    assert!(v.pass && v.extended, "{}", v.summary());
    assert_eq!((v.samples, seen.len()), (VERIFY_SAMPLES, VERIFY_SAMPLES));
    let old = upright_residual_of(&app, &seen);
    assert!(
        old > v.floor,
        "the old upright rule would have failed it: {old:.4} > {:.4}",
        v.floor
    );
    assert!(app.apply_blocked().is_none(), "{:?}", app.apply_blocked());
}

/// The same head and fit: where the IMU reads 0.3° off what the estimate predicts (a wrong
/// zero), Verify fails, and Apply zero stays refused.
#[test]
fn a_wrong_estimate_fails_verify_on_the_extended_model() {
    let (mut app, mut robot, mut t) = calibrated_bno055();
    app.start_verify(t).unwrap();
    let link = Link {
        turn: 0.3f64.to_radians(),
        ..Link::plain()
    };
    drive_link(&mut app, &mut robot, &mut t, &link, |a, _| {
        matches!(a.verify, Some(Verify::Done(_)))
    });
    let v = done(&app);
    assert!(!v.pass && v.residual > v.floor, "{}", v.summary());
    assert!(app.apply_blocked().is_some());
}

/// A servo head stops short of its target and creeps for seconds after a move: Verify is
/// offered right after the run (it used to refuse, "the head is moving"), waits at the zero
/// pose while the encoders still change, samples only once the head is still, and compares
/// with the model at the encoders reached (0.5° short on tilt and swing): it passes.
#[test]
fn verify_waits_at_the_zero_pose_for_a_creeping_head_to_settle() {
    let (mut app, mut robot, mut t) = calibrated_bno055();
    assert_eq!(app.verify_blocked(t), None, "offered right after the run");
    app.start_verify(t).unwrap();
    let sag = Joints::new(0.5, -0.5, 0.0).to_radians();
    let link = Link {
        sag,
        ..Link::plain()
    };
    let mut sampled = drive_link(&mut app, &mut robot, &mut t, &link, arrived);
    let at = t;
    let creep_s = 4.0;
    // The encoders come to rest at 0.2°/s (every joint), reaching the head's pose at
    // `at + creep_s`.
    let link = Link {
        sag,
        creep: Box::new(move |now| 0.2f64.to_radians() * (at + creep_s - now).max(0.0)),
        turn: 0.0,
    };
    sampled.extend(drive_link(&mut app, &mut robot, &mut t, &link, |a, _| {
        matches!(a.verify, Some(Verify::Done(_)))
    }));
    let [first] = sampled[..] else {
        panic!("one sample request, not {sampled:?}")
    };
    assert!(
        (at + creep_s..at + creep_s + 3.0).contains(&first),
        "sampled at {first:.2} s; the head crept until {:.2} s",
        at + creep_s
    );
    let v = done(&app);
    assert!(v.pass, "{}", v.summary());
    assert!(
        (v.off_zero_deg - 0.5).abs() < 0.05,
        "compared at the encoders reached: {}",
        v.summary()
    );
    assert!(
        !app.log
            .iter()
            .any(|l| l.text.contains("the head is moving"))
    );
}

/// A head that never settles: Verify gives up after its bounded wait with a clear message,
/// samples nothing, and leaves no check under way (Apply zero stays refused).
#[test]
fn verify_gives_up_with_a_clear_message_when_the_head_never_settles() {
    let (mut app, mut robot, mut t) = calibrated_bno055();
    app.start_verify(t).unwrap();
    drive_link(&mut app, &mut robot, &mut t, &Link::plain(), arrived);
    let at = t;
    assert!(
        matches!(app.verify, Some(Verify::Settling { .. })),
        "{:?}",
        app.verify
    );
    // Swaying ±0.2° with a 2 s period, for ever.
    let link = Link {
        creep: Box::new(|now| 0.2f64.to_radians() * (std::f64::consts::PI * now).sin()),
        ..Link::plain()
    };
    let sampled = drive_link(&mut app, &mut robot, &mut t, &link, |a, _| {
        a.verify.is_none()
    });
    assert!(
        sampled.is_empty(),
        "nothing sampled on a moving head: {sampled:?}"
    );
    let waited = t - at;
    assert!(
        (VERIFY_SETTLE_S..VERIFY_SETTLE_S + 0.1).contains(&waited),
        "gave up after {waited:.2} s"
    );
    let said = app.log.last().unwrap();
    assert_eq!(said.level, Level::Error);
    assert!(
        said.text.starts_with("verify not done: the head was not still 30 s after reaching the zero pose (the head is moving (encoders changed by"),
        "{}",
        said.text
    );
    assert!(said.text.ends_with("press Verify again"), "{}", said.text);
    assert!(app.apply_blocked().is_some());
    assert!(!app.is_busy());
}
