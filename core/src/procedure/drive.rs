//! A driver loop for robots on virtual time: the simulator, a replayed recording, tests.
//! It runs the same [`LinkDriver`] as the bridge's client and the console.

use super::link::{LinkDriver, LinkReply, LinkRequest, LinkStop};
use super::{Calibration, CalibrationReport, Event, MAX_SAMPLES_PER_COMMAND};
use crate::{Joints, Observation};

/// A robot a calibration can be driven against without a clock: each action says how long
/// it took, in seconds of robot time.
pub trait VirtualRobot {
    /// Why the robot cannot go on ([`std::convert::Infallible`] for one that always can).
    type Error: std::error::Error + 'static;
    /// Moves to `target` (encoder displacement, radians) and settles; the encoders reached
    /// and the time taken (seconds), or why the run must stop.
    fn move_to(&mut self, target: Joints) -> Result<(Joints, f64), Self::Error>;
    /// One IMU sample at rest and the time it took (seconds), or why the run must stop.
    fn sample(&mut self) -> Result<(Observation, f64), Self::Error>;
    /// The gyroscope's sample (rad/s, sensor frame) taken with the last IMU sample, where the
    /// robot streams one (none by default).
    fn gyro(&mut self) -> Option<[f64; 3]> {
        None
    }
    /// The robot's own clock after its last move or sample (seconds), where it keeps one (a
    /// recording does: its time stamps); `None`: the durations returned are summed.
    fn clock(&self) -> Option<f64> {
        None
    }
}

/// Why [`drive`] aborted a run before its method finished.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DriveStop<E> {
    /// The robot could not go on (its own error).
    #[error(transparent)]
    Robot(E),
    /// The procedure was not finished yet asked for nothing (not seen with the built-in
    /// planners: a bug in the procedure).
    #[error("the procedure asked for nothing")]
    NothingAsked,
}

/// How a driven run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Driven<E> {
    /// The calibration's final report (an aborted run's too).
    pub report: CalibrationReport,
    /// Why the run was aborted before the method finished, if it was.
    pub stopped: Option<DriveStop<E>>,
}

/// Drives `calibration` against `robot` until it finishes, calling `on_event` for every
/// event, through the same [`LinkDriver`] as a robot behind a bridge. A robot that cannot go
/// on aborts the run (the core itself gives up on endless refused samples).
pub fn drive<R: VirtualRobot>(
    calibration: &mut Calibration,
    robot: &mut R,
    mut on_event: impl FnMut(&Event),
) -> Driven<R::Error> {
    let mut link = LinkDriver::new(MAX_SAMPLES_PER_COMMAND);
    let mut now = 0.0;
    let mut stopped = None;
    let clock = |robot: &R, now: &mut f64, seconds: f64| {
        *now = robot.clock().unwrap_or(*now + seconds);
        *now
    };
    loop {
        while let Some(event) = link.poll_event(calibration) {
            on_event(&event);
        }
        if calibration.is_finished() {
            break;
        }
        let Some(request) = link.poll_request(calibration) else {
            continue;
        };
        match request {
            LinkRequest::Move { target } => match robot.move_to(target) {
                Ok((encoders, seconds)) => {
                    let time = clock(robot, &mut now, seconds);
                    link.handle_reply(calibration, now, LinkReply::MoveDone { time, encoders });
                }
                Err(why) => {
                    stopped.get_or_insert(DriveStop::Robot(why));
                    link.abort(calibration);
                }
            },
            LinkRequest::Sample { count } => {
                // One sample at a time, each with its gyroscope sample first.
                for _ in 0..count {
                    match robot.sample() {
                        Ok((obs, seconds)) => {
                            let time = clock(robot, &mut now, seconds);
                            if let Some(rate) = robot.gyro() {
                                link.handle_reply(calibration, now, LinkReply::Gyro { time, rate });
                            }
                            link.handle_reply(
                                calibration,
                                now,
                                LinkReply::Samples(vec![(time, obs)]),
                            );
                        }
                        Err(why) => {
                            stopped.get_or_insert(DriveStop::Robot(why));
                            link.abort(calibration);
                            break;
                        }
                    }
                }
            }
            LinkRequest::Stop => {}
        }
    }
    if stopped.is_none() && link.stopped() == Some(&LinkStop::NothingAsked) {
        stopped = Some(DriveStop::NothingAsked);
    }
    while let Some(event) = link.poll_event(calibration) {
        on_event(&event);
    }
    let report = calibration
        .report()
        .cloned()
        .expect("a finished calibration has a report");
    Driven { report, stopped }
}
