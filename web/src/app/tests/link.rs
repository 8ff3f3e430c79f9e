//! The page runs the core's one driver over a link (`LinkDriver`), as the CLI does: the core
//! asks again for a refused sample, a refused move end stops the head and ends the run, and
//! the robot's stamps are the calibration's clock.

use super::*;
use crate::robot::RobotRequest;
use headcal_core::ImuReading;

/// Frames until the page asks the robot for something of the kind `want` picks; returns it
/// (not yet sent to the robot).
fn until_request(
    app: &mut App,
    robot: &mut OfflineRobot,
    t: &mut f64,
    want: impl Fn(&RobotRequest) -> bool,
) -> RobotRequest {
    for _ in 0..100_000 {
        *t += 1.0 / 60.0;
        while let Some(r) = app.poll_request() {
            if want(&r) {
                return r;
            }
            robot.handle(*t, r);
        }
        for i in robot.tick(*t) {
            app.handle(*t, i);
        }
        app.tick(*t);
    }
    panic!("the page never asked");
}

/// The robot's answer to `request`, collected over frames without the page seeing it.
fn answer(robot: &mut OfflineRobot, t: &mut f64, request: RobotRequest) -> RobotInput {
    robot.handle(*t, request);
    for _ in 0..100_000 {
        *t += 1.0 / 60.0;
        for i in robot.tick(*t) {
            if matches!(i, RobotInput::Samples { .. } | RobotInput::MoveDone { .. }) {
                return i;
            }
        }
    }
    panic!("the robot never answered");
}

#[test]
fn a_refused_sample_is_asked_again_by_the_core_not_the_page() {
    let (mut app, mut robot, mut t) = ready();
    app.run_all(t).unwrap();
    let ask = until_request(
        &mut app,
        &mut robot,
        &mut t,
        |r| matches!(r, RobotRequest::Sample { count } if *count >= 2),
    );
    let RobotInput::Samples { mut samples, times } = answer(&mut robot, &mut t, ask.clone()) else {
        panic!("samples")
    };
    assert_eq!(
        times.len(),
        samples.len(),
        "each sample carries the robot's time"
    );
    if let ImuReading::Orientation { matrix } = &mut samples[0].imu {
        matrix[0][0] = f64::NAN;
    }
    let said = app.said;
    app.handle(t, RobotInput::Samples { samples, times });
    assert_eq!(
        app.poll_request(),
        Some(RobotRequest::Sample { count: 1 }),
        "the one refused is asked again"
    );
    assert!(
        app.log
            .iter()
            .skip((said as usize).min(app.log.len()))
            .any(|l| l.text.contains("sample refused")),
        "said in the log"
    );
}

#[test]
fn a_refused_move_end_stops_the_head_and_ends_the_run() {
    let (mut app, mut robot, mut t) = ready();
    app.run_all(t).unwrap();
    let ask = until_request(&mut app, &mut robot, &mut t, |r| {
        matches!(r, RobotRequest::Move { .. })
    });
    let RobotInput::MoveDone {
        mut encoders,
        reached,
        time,
    } = answer(&mut robot, &mut t, ask)
    else {
        panic!("a move's end")
    };
    assert!(time.is_some(), "the robot's time of the move's end");
    encoders.pan = f64::NAN;
    app.handle(
        t,
        RobotInput::MoveDone {
            encoders,
            reached,
            time,
        },
    );
    assert_eq!(app.poll_request(), Some(RobotRequest::Stop));
    assert_eq!(app.run, RunState::Finished);
    let report = app.report.as_ref().expect("the run's report");
    assert!(
        report.verdict.reason().contains("were refused"),
        "{:?}",
        report.verdict
    );
}

#[test]
fn the_robots_stamps_are_the_runs_clock() {
    // The offline robot's hub runs on the page's clock: a finished run's poses carry its
    // stamps, which lie on the IMU's sample grid, not the frames' (60 Hz).
    let (app, _, _) = calibrated_at(7, 1.0 / 7.0);
    let report = app.report.expect("a report");
    let rate = 100.0;
    for p in &report.poses {
        let k = p.time * rate;
        assert!(
            (k - k.round()).abs() < 1e-6,
            "pose at {} s is not a sample's time",
            p.time
        );
    }
}
