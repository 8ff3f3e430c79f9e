//! The hub's rules about the robot on virtual time (no sleeps, no sockets): the watchdog to
//! the millisecond, busy, samples taken only at rest, the limits and the zero, the IMU
//! stall, faults. The rules about sessions are in [`crate::sessions`].

use crate::pair::{Pair, TICK, code, is_stopped, reply_id};
use headcal_core::Joints;
use headcal_core::protocol::{ClientMessage, ErrorCode, Fault, ServerMessage, StatusState};
use headcal_hub::HubConfig;

#[test]
fn a_silent_controller_mid_move_is_stopped_at_the_watchdog_deadline_to_the_millisecond() {
    for scale in [1.0, 1.5, 20.0] {
        let mut p = Pair::new(
            HubConfig {
                time_scale: scale,
                ..Pair::default_config()
            },
            7,
        );
        p.controller(1);
        p.join(2, false);
        p.run_to(1.0);
        // 1 rad at 0.5 rad/s: 2 s of motion. Then nothing from the controller.
        let id = p.send(1, |id| ClientMessage::Move {
            id,
            target: Joints::new(1.0, 0.0, 0.0),
        });
        let sent = p.now();
        assert!(matches!(
            p.wait(1, 0.1, "ack", move |m| reply_id(m) == Some(id))
                .message,
            ServerMessage::Ack { .. }
        ));
        let watchdog_s = 1.0 * scale;
        if sent + watchdog_s < sent + 2.0 {
            let stop = p.wait(2, 10.0, "stopped", is_stopped);
            assert!(
                (stop.t - (sent + watchdog_s)).abs() < 1e-3,
                "stopped at {} for a deadline at {}",
                stop.t,
                sent + watchdog_s
            );
            let ServerMessage::Stopped { id, reason, .. } = &stop.message else {
                unreachable!()
            };
            assert_eq!(*id, None);
            assert!(reason.contains("watchdog"), "{reason}");
            let status = p.status(2, StatusState::Watchdog, 0.1);
            assert_eq!(status.t, stop.t);
            let ServerMessage::Status { message, .. } = &status.message else {
                unreachable!()
            };
            assert!(message.contains("silent"), "{message}");
            let done = p.wait(1, 5.0, "move_done", |m| {
                matches!(m, ServerMessage::MoveDone { .. })
            });
            let ServerMessage::MoveDone {
                encoders, reached, ..
            } = done.message
            else {
                unreachable!()
            };
            assert!(!reached);
            // Stopped where it was at the deadline: 0.5 rad/s for one watchdog period.
            assert!(
                (encoders.tilt - 0.5 * watchdog_s).abs() <= TICK,
                "{encoders}"
            );
        } else {
            // A watchdog longer than the move: it ends on its own, reached.
            let done = p.wait(1, 5.0, "move_done", |m| {
                matches!(m, ServerMessage::MoveDone { .. })
            });
            assert!(matches!(
                done.message,
                ServerMessage::MoveDone { reached: true, .. }
            ));
            assert!(p.seen(2, is_stopped).is_empty());
        }
    }
}

#[test]
fn a_controller_that_keeps_talking_reaches_its_target() {
    let mut p = Pair::icub();
    p.controller(1);
    let (t, encoders, reached) = p.move_to(1, Joints::new(0.0, 0.8, 0.0));
    assert!(reached);
    assert!((encoders.swing - 0.8).abs() <= TICK);
    // 0.8 rad at 0.5 rad/s, then 0.3 s of settling: done the poll it settled.
    assert!((t - (1.6 + 0.3)).abs() < 0.011, "move_done at {t}");
}

#[test]
fn a_controller_that_disconnects_mid_move_stops_the_head_at_once() {
    let mut p = Pair::icub();
    p.join(2, false);
    p.controller(1);
    p.send(1, |id| ClientMessage::Move {
        id,
        target: Joints::new(1.0, 0.0, 0.0),
    });
    p.run_to(0.4);
    p.leave(1);
    let stop = p.take(2, is_stopped).expect("stopped at once");
    assert_eq!(stop.t, 0.4);
    let s = p.status(2, StatusState::Watchdog, 0.0);
    let ServerMessage::Status { message, .. } = s.message else {
        unreachable!()
    };
    assert!(message.contains("disconnected"), "{message}");
    p.status(2, StatusState::ControlFree, 0.0);
    p.run_to(3.0);
    assert!(!p.robot.head().is_moving());
    assert!((p.robot.head().encoders().tilt - 0.2).abs() <= TICK);
}

#[test]
fn a_move_or_a_sample_while_busy_is_refused() {
    let mut p = Pair::icub();
    p.controller(1);
    let id = p.send(1, |id| ClientMessage::Move {
        id,
        target: Joints::new(0.5, 0.0, 0.0),
    });
    p.wait(1, 0.1, "ack", move |m| reply_id(m) == Some(id));
    p.run_to(0.3);
    for m in [
        p.request(1, |id| ClientMessage::Move {
            id,
            target: Joints::ZERO,
        }),
        p.request(1, |id| ClientMessage::Sample { id, count: 5 }),
        p.request(1, |id| ClientMessage::ApplyZero {
            id,
            offsets: Joints::ZERO,
        }),
    ] {
        assert_eq!(code(&m.message), Some(ErrorCode::Busy), "{:?}", m.message);
    }
    p.wait(1, 3.0, "move_done", |m| {
        matches!(m, ServerMessage::MoveDone { .. })
    });
    // At rest: a sample that has to wait for new samples makes a move busy too.
    p.run_to(p.now() + 0.5);
    let id = p.send(1, |id| ClientMessage::Sample { id, count: 100 });
    let m = p.request(1, |id| ClientMessage::Move {
        id,
        target: Joints::ZERO,
    });
    assert_eq!(code(&m.message), Some(ErrorCode::Busy));
    let ServerMessage::Error { message, .. } = m.message else {
        unreachable!()
    };
    assert!(message.contains("sample"), "{message}");
    let s = p.wait(1, 2.0, "samples", move |m| reply_id(m) == Some(id));
    assert!(matches!(&s.message, ServerMessage::Samples { samples, .. } if samples.len() == 100));
    let m = p.request(1, |id| ClientMessage::Move {
        id,
        target: Joints::ZERO,
    });
    assert!(
        matches!(m.message, ServerMessage::Ack { .. }),
        "{:?}",
        m.message
    );
}

#[test]
fn samples_are_taken_at_rest_and_never_twice() {
    let mut p = Pair::icub();
    p.controller(1);
    let (done, encoders, _) = p.move_to(1, Joints::new(0.3, -0.2, 0.1));
    // Asked late: the samples taken since the head came to rest come first, oldest first.
    p.run_to(done + 0.7);
    let a = p.request(1, |id| ClientMessage::Sample { id, count: 30 });
    let b = p.request(1, |id| ClientMessage::Sample { id, count: 30 });
    assert_eq!(b.t, a.t, "both from the samples kept at rest");
    let (ServerMessage::Samples { samples: a, .. }, ServerMessage::Samples { samples: b, .. }) =
        (a.message, b.message)
    else {
        panic!("samples")
    };
    for o in a.iter().chain(&b) {
        assert_eq!(o.encoders, encoders, "every sample at the rest pose");
    }
    for x in &a {
        assert!(!b.contains(x), "a sample used twice");
    }
    // More than were kept: the rest come as they are taken.
    let t0 = p.now();
    let c = p.request(1, |id| ClientMessage::Sample { id, count: 100 });
    assert!(c.t > t0 + 0.5 && c.t < t0 + 1.0, "{} after {t0}", c.t);
}

#[test]
fn moves_past_a_limit_are_refused_and_the_zero_shifts_them() {
    let mut p = Pair::icub();
    p.controller(1);
    for target in [
        Joints::new(1.5, 0.0, 0.0),
        Joints::new(0.0, -1.01, 0.0),
        Joints::new(0.0, 0.0, 1e308),
        Joints::new(f64::NAN, 0.0, 0.0),
    ] {
        let m = p.request(1, |id| ClientMessage::Move { id, target });
        assert_eq!(code(&m.message), Some(ErrorCode::LimitExceeded), "{target}");
    }
    // A hair past the limit (a JSON round trip's rounding) is taken, clamped to it.
    let (_, e, reached) = p.move_to(1, Joints::new(1.0 + 1e-10, 0.0, 0.0));
    assert!(reached && (e.tilt - 1.0).abs() <= TICK);
    for offsets in [
        Joints::new(10.0, 0.0, 0.0),
        Joints::new(0.0, f64::INFINITY, 0.0),
    ] {
        let m = p.request(1, |id| ClientMessage::ApplyZero { id, offsets });
        assert_eq!(code(&m.message), Some(ErrorCode::LimitExceeded));
    }
    let m = p.request(1, |id| ClientMessage::ApplyZero {
        id,
        offsets: Joints::new(0.5, 0.0, 0.0),
    });
    assert!(matches!(m.message, ServerMessage::ZeroApplied { .. }));
    p.status(1, StatusState::ZeroApplied, 0.0);
    // The frame moved: [-0.5, 1.5] in tilt now, and the encoders read raw + 0.5.
    let m = p.request(1, |id| ClientMessage::Move {
        id,
        target: Joints::new(1.6, 0.0, 0.0),
    });
    assert_eq!(code(&m.message), Some(ErrorCode::LimitExceeded));
    let (_, e, reached) = p.move_to(1, Joints::new(1.4, 0.0, 0.0));
    assert!(reached && (e.tilt - 1.4).abs() <= TICK, "{e}");
    assert!(
        (p.robot.head().encoders().tilt - 0.9).abs() <= TICK,
        "raw 0.9"
    );
    let s = p.request(1, |id| ClientMessage::Sample { id, count: 2 });
    let ServerMessage::Samples { samples, .. } = s.message else {
        panic!()
    };
    assert!((samples[0].encoders.tilt - 1.4).abs() <= TICK);
    let hello = p.join(2, false);
    let ServerMessage::Hello { robot, zero, .. } = hello else {
        panic!()
    };
    assert_eq!(zero, Joints::new(0.5, 0.0, 0.0));
    assert_eq!(robot.limits.max.tilt, 1.5);
    assert_eq!(robot.limits.min.tilt, -0.5);
}

#[test]
fn sample_counts_are_bounded() {
    let mut p = Pair::icub();
    p.controller(1);
    for count in [0, 101] {
        let m = p.request(1, |id| ClientMessage::Sample { id, count });
        assert_eq!(code(&m.message), Some(ErrorCode::BadMessage), "{count}");
    }
}

#[test]
fn an_imu_stall_pauses_sampling_and_a_long_one_abandons_it() {
    let mut p = Pair::icub();
    p.controller(1);
    p.join(2, false);
    p.run_to(1.0);
    // Use up the samples kept at rest (0 to 1 s): the second request waits for new ones.
    p.request(1, |id| ClientMessage::Sample { id, count: 100 });
    let last = p
        .request(1, |id| ClientMessage::Sample { id, count: 100 })
        .t;
    assert!((last - 1.99).abs() < 1e-9, "{last}");
    let m = p.request(1, |id| ClientMessage::Inject {
        id,
        fault: Fault::ImuStall { seconds: 2.0 },
    });
    assert!(matches!(m.message, ServerMessage::Ack { .. }));
    // The last sample came at 1.99 s: silent 0.2 s (five periods, at least 0.2 s) is a stall.
    let s = p.status(2, StatusState::ImuStalled, 1.0);
    assert!((s.t - (last + 0.2)).abs() < 1e-9, "stall seen at {}", s.t);
    let id = p.send(1, |id| ClientMessage::Sample { id, count: 5 });
    // The controller is told its sampling waits (the broadcast stall came before).
    p.wait(1, 0.0, "sampling paused", |m| {
        matches!(m, ServerMessage::Status { state: StatusState::ImuStalled, message }
            if message.contains("sampling paused"))
    });
    let ok = p.status(1, StatusState::ImuOk, 3.0);
    assert!((ok.t - (last + 2.0)).abs() < 0.011, "back at {}", ok.t);
    let s = p.wait(1, 0.1, "samples", move |m| reply_id(m) == Some(id));
    assert!(matches!(s.message, ServerMessage::Samples { .. }));
    // A stall longer than SAMPLE_GIVE_UP_S: the request is answered with imu_stalled.
    p.request(1, |id| ClientMessage::Inject {
        id,
        fault: Fault::ImuStall { seconds: 60.0 },
    });
    let t0 = p.now();
    let id = p.send(1, |id| ClientMessage::Sample { id, count: 5 });
    // (The controller keeps its lease meanwhile, as a real client's keep-alive does.)
    let e = p.wait_talking(1, 20.0, "imu_stalled", move |m| reply_id(m) == Some(id));
    assert_eq!(code(&e.message), Some(ErrorCode::ImuStalled));
    assert!((e.t - (t0 + 10.0)).abs() < 0.011, "gave up at {}", e.t - t0);
    let m = p.request(1, |id| ClientMessage::Inject {
        id,
        fault: Fault::ImuStall { seconds: -1.0 },
    });
    assert_eq!(code(&m.message), Some(ErrorCode::BadMessage));
    // The reply says which parameter and its range (InjectError::Invalid).
    assert!(
        matches!(&m.message, ServerMessage::Error { message, .. }
            if message.contains("seconds must be within (0, 3600]")),
        "{:?}",
        m.message
    );
}

#[test]
fn faults_need_permission_and_a_dropped_link_refuses_moves() {
    let mut p = Pair::new(HubConfig::new(), 3);
    p.controller(1);
    let m = p.request(1, |id| ClientMessage::Inject {
        id,
        fault: Fault::LinkDrop,
    });
    assert_eq!(code(&m.message), Some(ErrorCode::Unsupported));

    let mut p = Pair::icub();
    p.controller(1);
    p.request(1, |id| ClientMessage::Inject {
        id,
        fault: Fault::StopShort { fraction: 0.5 },
    });
    let (_, e, reached) = p.move_to(1, Joints::new(0.4, 0.0, 0.0));
    assert!(!reached && (e.tilt - 0.2).abs() <= TICK, "{e}");
    p.request(1, |id| ClientMessage::Inject {
        id,
        fault: Fault::LinkDrop,
    });
    p.status(1, StatusState::LinkLost, 0.1);
    let m = p.request(1, |id| ClientMessage::Move {
        id,
        target: Joints::ZERO,
    });
    assert_eq!(code(&m.message), Some(ErrorCode::RobotError));
    // The link is polled once a second and stays lost: no second link_lost, no link_ok.
    p.run_to(p.now() + 5.0);
    assert!(
        p.seen(1, |m| matches!(
            m,
            ServerMessage::Status {
                state: StatusState::LinkOk,
                ..
            }
        ))
        .is_empty()
    );
    assert!(
        p.log.iter().any(|l| l.contains("robot link lost")),
        "{:?}",
        p.log
    );
}
