//! A driver loop for robots on virtual time: the simulator, a replayed recording, tests.
//! Real robots are driven by the bridge and the console, which own their clocks.

use super::{Calibration, CalibrationReport, Command, Event};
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
    /// The robot kept sending samples the procedure refused (invalid or moving).
    #[error("{refused} samples refused")]
    SamplesRefused {
        /// How many samples were refused at the pose.
        refused: usize,
    },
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
/// event. A robot that cannot go on (or keeps sending refused samples) aborts the run.
pub fn drive<R: VirtualRobot>(
    calibration: &mut Calibration,
    robot: &mut R,
    mut on_event: impl FnMut(&Event),
) -> Driven<R::Error> {
    let mut now = 0.0;
    let mut stopped = None;
    let mut stop = |calibration: &mut Calibration, why: DriveStop<R::Error>| {
        stopped.get_or_insert(why);
        calibration.abort();
    };
    loop {
        while let Some(event) = calibration.poll_event() {
            on_event(&event);
        }
        if calibration.is_finished() {
            break;
        }
        let Some(command) = calibration.poll_command() else {
            // Not finished and nothing to do: cannot happen with the built-in planners.
            stop(calibration, DriveStop::NothingAsked);
            continue;
        };
        match command {
            Command::MoveTo { target } => match robot.move_to(target) {
                Ok((reached, seconds)) => {
                    now += seconds;
                    let _ = calibration.handle_motion_done(now, reached);
                }
                Err(why) => stop(calibration, DriveStop::Robot(why)),
            },
            Command::Sample { count } => {
                let (mut taken, mut refused) = (0, 0);
                while taken < count && !calibration.has_ended() {
                    match robot.sample() {
                        Ok((obs, seconds)) => {
                            now += seconds;
                            if let Some(rate) = robot.gyro() {
                                calibration.handle_gyro(now, rate);
                            }
                            match calibration.handle_observation(now, obs) {
                                Ok(()) => taken += 1,
                                Err(_) => refused += 1,
                            }
                        }
                        Err(why) => stop(calibration, DriveStop::Robot(why)),
                    }
                    if refused > 10 * count + 100 {
                        stop(calibration, DriveStop::SamplesRefused { refused });
                    }
                }
            }
            Command::Stop => {}
        }
    }
    while let Some(event) = calibration.poll_event() {
        on_event(&event);
    }
    let report = calibration
        .report()
        .cloned()
        .expect("a finished calibration has a report");
    Driven { report, stopped }
}
