//! The one driver over a link ([`LinkDriver`]), on virtual time: the requests it makes, the
//! replies it takes, refusals, stalls, and the robot's clock as the calibration's.

use headcal_core::procedure::{LinkDriver, LinkReply, LinkRequest, LinkStop, STALLED_RETRIES};
use headcal_core::protocol::ErrorCode;
use headcal_core::sim::{SimConfig, SimulatedHead};
use headcal_core::{
    Calibration, Event, ImuReading, Joints, Method, MethodConfig, Observation, Verdict,
};

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

fn config(samples: usize) -> MethodConfig {
    MethodConfig {
        samples_per_pose: samples,
        ..MethodConfig::default()
    }
}

fn events(link: &mut LinkDriver, cal: &mut Calibration) -> Vec<Event> {
    std::iter::from_fn(|| link.poll_event(cal)).collect()
}

fn broken(mut obs: Observation) -> Observation {
    if let ImuReading::Orientation { matrix } = &mut obs.imu {
        matrix[0][0] = f64::NAN;
    }
    obs
}

/// Samples stamped from `t` on at the IMU's 100 Hz.
fn stamped(head: &mut SimulatedHead, t: f64, n: usize) -> Vec<(f64, Observation)> {
    (0..n)
        .map(|k| (t + 0.01 * k as f64, head.sample()))
        .collect()
}

/// The designed method, one sample a pose, driven through its first pose: the first sample
/// answered at `now` with the robot's stamp `t`, the events so far drained. Returns the
/// machines and the head, and the first move's target, which the link has just asked for.
fn at_first_move(now: f64, t: f64) -> (Calibration, LinkDriver, SimulatedHead, Joints) {
    let mut cal = Calibration::new(Method::Designed, config(1));
    let mut link = LinkDriver::new(100);
    let mut head = SimulatedHead::new(SimConfig::default());
    let _ = link.poll_request(&mut cal);
    link.handle_reply(&mut cal, now, LinkReply::Samples(stamped(&mut head, t, 1)));
    let _ = events(&mut link, &mut cal);
    let Some(LinkRequest::Move { target }) = link.poll_request(&mut cal) else {
        panic!("a move after the first pose")
    };
    (cal, link, head, target)
}

#[test]
fn a_refused_sample_is_asked_again_by_the_core_and_said_once() {
    let mut cal = Calibration::new(Method::Designed, config(5));
    let mut link = LinkDriver::new(100);
    let mut head = SimulatedHead::new(SimConfig::default());
    assert_eq!(
        link.poll_request(&mut cal),
        Some(LinkRequest::Sample { count: 5 })
    );
    assert_eq!(link.poll_request(&mut cal), None, "one request in flight");
    let mut batch = stamped(&mut head, 1.0, 5);
    batch[1].1 = broken(batch[1].1);
    batch[3].1 = broken(batch[3].1);
    assert!(link.handle_reply(&mut cal, 0.0, LinkReply::Samples(batch)));
    let said = events(&mut link, &mut cal);
    assert_eq!(said.len(), 1, "{said:?}");
    assert!(
        matches!(&said[0], Event::Warning { message } if message.contains("sample refused")),
        "{said:?}"
    );
    // The core asks for the two it refused; the driver never counts them itself.
    assert_eq!(
        link.poll_request(&mut cal),
        Some(LinkRequest::Sample { count: 2 })
    );
    let mut again = stamped(&mut head, 1.05, 2);
    again[0].1 = broken(again[0].1);
    link.handle_reply(&mut cal, 0.0, LinkReply::Samples(again));
    assert!(events(&mut link, &mut cal).is_empty(), "said once per pose");
    assert_eq!(
        link.poll_request(&mut cal),
        Some(LinkRequest::Sample { count: 1 })
    );
    link.handle_reply(
        &mut cal,
        0.0,
        LinkReply::Samples(stamped(&mut head, 1.07, 1)),
    );
    let said = events(&mut link, &mut cal);
    let Some(Event::Iteration(it)) = said.first() else {
        panic!("the pose completes: {said:?}")
    };
    assert_eq!(it.samples, 5);
    assert!(cal.report().is_none());
    assert!(matches!(
        link.poll_request(&mut cal),
        Some(LinkRequest::Move { .. })
    ));
}

#[test]
fn samples_beyond_the_limit_per_request_are_asked_in_turns() {
    let mut cal = Calibration::new(Method::Designed, config(7));
    let mut link = LinkDriver::new(3);
    let mut head = SimulatedHead::new(SimConfig::default());
    let mut asked = Vec::new();
    while let Some(LinkRequest::Sample { count }) = link.poll_request(&mut cal) {
        asked.push(count);
        let batch = stamped(&mut head, asked.len() as f64, count);
        link.handle_reply(&mut cal, 0.0, LinkReply::Samples(batch));
    }
    assert_eq!(asked, [3, 3, 1]);
}

#[test]
fn a_refused_motion_done_says_why_stops_the_head_and_fails_the_run() {
    let (mut cal, mut link, _head, target) = at_first_move(0.0, 1.0);
    let mut encoders = target;
    encoders.swing = f64::NAN;
    assert!(link.handle_reply(
        &mut cal,
        0.5,
        LinkReply::MoveDone {
            time: 2.0,
            encoders
        }
    ));
    let said = events(&mut link, &mut cal);
    assert!(
        matches!(&said[0], Event::Warning { message } if message.contains("move's end was refused")),
        "{said:?}"
    );
    assert!(matches!(said.last(), Some(Event::Finished(_))), "{said:?}");
    assert_eq!(link.poll_request(&mut cal), Some(LinkRequest::Stop));
    assert_eq!(link.poll_request(&mut cal), None);
    assert!(cal.is_finished());
    let Verdict::Failed { reason } = &cal.report().unwrap().verdict else {
        panic!("failed: {:?}", cal.report().unwrap().verdict)
    };
    assert!(reason.contains("were refused"), "{reason}");
}

#[test]
fn a_stall_is_seen_on_the_robots_clock_whatever_the_drivers() {
    // The robot runs 20 times faster than the driver's clock (`--time-scale 20`).
    let (mut cal, mut link, mut head, target) = at_first_move(5.0, 100.0);
    let reached = head.move_to(target).unwrap();
    link.handle_reply(
        &mut cal,
        5.1,
        LinkReply::MoveDone {
            time: 102.0,
            encoders: reached,
        },
    );
    let _ = events(&mut link, &mut cal);
    assert_eq!(
        link.poll_request(&mut cal),
        Some(LinkRequest::Sample { count: 1 })
    );
    // No samples come: the stall is due `sample_timeout_s` of robot time after the move's
    // end, told on the driver's clock.
    let timeout = MethodConfig::default().sample_timeout_s;
    let deadline = link.poll_timeout(&cal).expect("a deadline while sampling");
    assert!(
        (deadline - (5.1 + timeout)).abs() < 1e-9,
        "{deadline} on the driver's clock"
    );
    link.handle_timeout(&mut cal, deadline - 0.01);
    assert!(events(&mut link, &mut cal).is_empty());
    link.handle_timeout(&mut cal, deadline + 1e-6);
    let said = events(&mut link, &mut cal);
    let [Event::Stalled { since, .. }] = &said[..] else {
        panic!("one stall: {said:?}")
    };
    assert_eq!(*since, 102.0, "the robot's time of the last progress");
}

#[test]
fn an_imu_stall_is_asked_again_three_times_then_the_run_stops() {
    let mut cal = Calibration::new(Method::Designed, config(4));
    let mut link = LinkDriver::new(100);
    let stalled = || LinkReply::Refused {
        code: ErrorCode::ImuStalled,
        message: "no IMU sample for 1.0 s".into(),
    };
    for _ in 0..STALLED_RETRIES {
        assert_eq!(
            link.poll_request(&mut cal),
            Some(LinkRequest::Sample { count: 4 })
        );
        link.handle_reply(&mut cal, 0.0, stalled());
        let said = events(&mut link, &mut cal);
        assert!(
            matches!(&said[..], [Event::Warning { message }] if message.ends_with("asking again")),
            "{said:?}"
        );
    }
    assert_eq!(
        link.poll_request(&mut cal),
        Some(LinkRequest::Sample { count: 4 })
    );
    link.handle_reply(&mut cal, 0.0, stalled());
    assert_eq!(link.poll_request(&mut cal), Some(LinkRequest::Stop));
    assert!(cal.is_finished());
    assert_eq!(cal.report().unwrap().verdict, Verdict::Aborted);
    assert!(matches!(
        link.stopped(),
        Some(LinkStop::SampleRefused {
            code: ErrorCode::ImuStalled,
            ..
        })
    ));
}

#[test]
fn an_abort_while_a_move_is_in_flight_sends_its_stop_at_once() {
    let mut cal = Calibration::new(Method::Designed, config(1));
    let mut link = LinkDriver::new(100);
    let mut head = SimulatedHead::new(SimConfig::default());
    let _ = link.poll_request(&mut cal);
    link.handle_reply(
        &mut cal,
        0.0,
        LinkReply::Samples(stamped(&mut head, 0.0, 1)),
    );
    assert!(matches!(
        link.poll_request(&mut cal),
        Some(LinkRequest::Move { .. })
    ));
    link.abort(&mut cal);
    assert_eq!(
        link.poll_request(&mut cal),
        Some(LinkRequest::Stop),
        "not held back by the move in flight"
    );
    assert!(cal.is_finished());
    // The late move_done changes nothing.
    link.handle_reply(
        &mut cal,
        0.0,
        LinkReply::MoveDone {
            time: 1.0,
            encoders: Joints::ZERO,
        },
    );
    assert_eq!(cal.report().unwrap().verdict, Verdict::Aborted);
}

#[test]
fn the_robots_stamps_are_the_calibrations_clock() {
    // The driver's own clock stands still; the robot's stamps alone say the time.
    let mut cal = Calibration::new(Method::Designed, config(3));
    let mut link = LinkDriver::new(100);
    let mut head = SimulatedHead::new(SimConfig::default());
    let _ = link.poll_request(&mut cal);
    link.handle_reply(
        &mut cal,
        0.0,
        LinkReply::Samples(stamped(&mut head, 40.0, 3)),
    );
    let Some(Event::Iteration(first)) = link.poll_event(&mut cal) else {
        panic!("an iteration")
    };
    assert_eq!(first.time, 40.0 + 0.01 * 2.0, "the last sample's stamp");
    let Some(LinkRequest::Move { target }) = link.poll_request(&mut cal) else {
        panic!("a move")
    };
    let reached = head.move_to(target).unwrap();
    link.handle_reply(
        &mut cal,
        0.0,
        LinkReply::MoveDone {
            time: 41.5,
            encoders: reached,
        },
    );
    let _ = link.poll_request(&mut cal);
    link.handle_reply(
        &mut cal,
        0.0,
        LinkReply::Samples(stamped(&mut head, 41.6, 3)),
    );
    let second = std::iter::from_fn(|| link.poll_event(&mut cal))
        .find_map(|e| match e {
            Event::Iteration(it) => Some(it),
            _ => None,
        })
        .expect("a second iteration");
    assert_eq!(second.time, 41.6 + 0.01 * 2.0);
    assert!((second.robot_seconds - 1.62).abs() < 1e-12);
}
