//! A real-time driver of the core's procedure through a [`HeadLink`], following the
//! contract in `core/src/procedure/mod.rs` (and `core/src/sim.rs::run_with`).

use super::super::super::{HeadLink, LinkError};
use headcal_core::{Calibration, CalibrationReport, Command, ImuKind, Method, MethodConfig};
use std::time::{Duration, Instant};

enum Step {
    Idle,
    Moving,
    Sampling(usize),
}

/// How a driven calibration ended.
pub enum Outcome {
    Finished(Box<CalibrationReport>),
    /// The link failed: the calibration was aborted and the head stopped.
    LinkFailed(LinkError),
}

pub fn method_config(link: &dyn HeadLink) -> MethodConfig {
    let d = link.description();
    MethodConfig {
        imu: ImuKind::Accelerometer,
        limits: d.limits,
        noise: d.noise,
        samples_per_pose: 5,
        ..MethodConfig::default()
    }
}

/// Drives `method` to its end, or until the link fails, or `budget` runs out (a test bug).
/// Where a driven calibration is, for a test that injects a fault mid-way.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Moves started so far.
    pub moves: usize,
    /// Whether the head is moving now.
    pub moving: bool,
}

/// `on_poll` runs before each poll, so a test can inject a fault mid-calibration.
pub fn run(
    link: &mut dyn HeadLink,
    method: Method,
    budget: Duration,
    mut on_poll: impl FnMut(Progress),
) -> Outcome {
    let mut cal = Calibration::new(method, method_config(link));
    let start = Instant::now();
    let mut step = Step::Idle;
    let mut moves = 0;
    while start.elapsed() < budget {
        on_poll(Progress {
            moves,
            moving: link.is_moving(),
        });
        let now = start.elapsed().as_secs_f64();
        if let Err(e) = link.poll(now) {
            cal.abort();
            let _ = link.stop();
            return Outcome::LinkFailed(e);
        }
        while cal.poll_event().is_some() {}
        if cal.is_finished() {
            let report = cal.report().cloned().expect("finished has a report");
            return Outcome::Finished(Box::new(report));
        }
        let result = match step {
            Step::Idle => match cal.poll_command() {
                Some(Command::MoveTo { target }) => {
                    let speed = link.description().speed_limit;
                    step = Step::Moving;
                    moves += 1;
                    link.start_move(target, speed)
                }
                Some(Command::Sample { count }) => {
                    link.take_imu(); // samples from before or during the move
                    step = Step::Sampling(count);
                    Ok(())
                }
                Some(Command::Stop) => link.stop(),
                None => Ok(()),
            },
            Step::Moving => {
                if !link.is_moving() {
                    let _ = cal.handle_motion_done(now, link.encoders());
                    step = Step::Idle;
                }
                Ok(())
            }
            Step::Sampling(mut left) => {
                for (t, obs) in link.take_imu() {
                    if left > 0 && cal.handle_observation(t, obs).is_ok() {
                        left -= 1;
                    }
                }
                step = if left == 0 {
                    Step::Idle
                } else {
                    Step::Sampling(left)
                };
                Ok(())
            }
        };
        if let Err(e) = result {
            cal.abort();
            let _ = link.stop();
            return Outcome::LinkFailed(e);
        }
        if let Some(t) = cal.poll_timeout() {
            if now >= t {
                cal.handle_timeout(now);
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    panic!("calibration did not end within {budget:?}");
}
