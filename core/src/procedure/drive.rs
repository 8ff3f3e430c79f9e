//! A driver loop for robots on virtual time: the simulator, a replayed recording, tests.
//! Real robots are driven by the bridge and the console, which own their clocks.

use super::{Calibration, CalibrationReport, Command, Event};
use crate::{Joints, Observation};

/// A robot a calibration can be driven against without a clock: each action says how long
/// it took, in seconds of robot time.
pub trait VirtualRobot {
    /// Moves to `target` and settles; the encoders reached and the time taken, or why the
    /// run must stop.
    fn move_to(&mut self, target: Joints) -> Result<(Joints, f64), String>;
    /// One IMU sample at rest and the time it took, or why the run must stop.
    fn sample(&mut self) -> Result<(Observation, f64), String>;
}

/// How a driven run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Driven {
    pub report: CalibrationReport,
    /// Why the robot stopped the run before the method finished, if it did.
    pub stopped: Option<String>,
}

/// Drives `calibration` against `robot` until it finishes, calling `on_event` for every
/// event. A robot that cannot go on (or keeps sending refused samples) aborts the run.
pub fn drive(
    calibration: &mut Calibration,
    robot: &mut impl VirtualRobot,
    mut on_event: impl FnMut(&Event),
) -> Driven {
    let mut now = 0.0;
    let mut stopped = None;
    let mut stop = |calibration: &mut Calibration, why: String| {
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
            stop(calibration, "the procedure asked for nothing".into());
            continue;
        };
        match command {
            Command::MoveTo { target } => match robot.move_to(target) {
                Ok((reached, seconds)) => {
                    now += seconds;
                    let _ = calibration.handle_motion_done(now, reached);
                }
                Err(why) => stop(calibration, why),
            },
            Command::Sample { count } => {
                let (mut taken, mut refused) = (0, 0);
                while taken < count && !calibration.has_ended() {
                    match robot.sample() {
                        Ok((obs, seconds)) => {
                            now += seconds;
                            match calibration.handle_observation(now, obs) {
                                Ok(()) => taken += 1,
                                Err(_) => refused += 1,
                            }
                        }
                        Err(why) => stop(calibration, why),
                    }
                    if refused > 10 * count + 100 {
                        stop(calibration, format!("{refused} samples refused"));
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
