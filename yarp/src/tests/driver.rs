//! A real-time driver of the core's procedure through a [`YarpLink`], following the
//! contract in `core/src/procedure/mod.rs` (and `core/src/sim.rs::run_with`).

use super::super::YarpLink;
use super::super::motion::MoveEnd;
use super::{Clock, wait_for_encoders};
use crate::LinkError;
use headcal_core::{Calibration, CalibrationReport, Command, ImuKind, Method, MethodConfig};
use std::time::{Duration, Instant};

enum Step {
    Idle,
    Moving,
    Sampling(usize),
}

/// How a driven calibration ended.
pub enum Outcome {
    /// The calibration ended; `ends` says how each move ended, in order.
    Finished {
        report: Box<CalibrationReport>,
        ends: Vec<MoveEnd>,
    },
    /// The link failed: the calibration was aborted and the head stopped.
    LinkFailed(LinkError),
}

pub fn method_config(link: &YarpLink) -> MethodConfig {
    let d = link.description();
    MethodConfig {
        imu: ImuKind::Accelerometer,
        limits: d.limits,
        noise: d.noise,
        samples_per_pose: 5,
        ..MethodConfig::default()
    }
}

/// Where a driven calibration is, for a test that injects a fault mid-way.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Moves started so far.
    pub moves: usize,
    /// Whether the head is moving now.
    pub moving: bool,
}

/// Drives `method` to its end, or until the link fails, or `budget` runs out (a test bug).
/// `on_poll` runs before each poll, so a test can inject a fault mid-calibration. The link
/// and the calibration run on `clock`.
pub fn run(
    link: &mut YarpLink,
    clock: &Clock,
    method: Method,
    budget: Duration,
    mut on_poll: impl FnMut(Progress),
) -> Outcome {
    wait_for_encoders(link, clock);
    let mut cal = Calibration::new(method, method_config(link));
    let start = Instant::now();
    let mut step = Step::Idle;
    let mut moves = 0;
    let mut ends = Vec::new();
    while start.elapsed() < budget {
        on_poll(Progress {
            moves,
            moving: link.is_moving(),
        });
        let now = clock.now();
        if let Err(e) = link.poll(now) {
            cal.abort();
            let _ = link.stop();
            return Outcome::LinkFailed(e);
        }
        while cal.poll_event().is_some() {}
        if cal.is_finished() {
            let report = cal.report().cloned().expect("finished has a report");
            return Outcome::Finished {
                report: Box::new(report),
                ends,
            };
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
                    ends.extend(link.last_move_end());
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
        // The peer is real: its head moves and its IMU samples on real time.
        std::thread::sleep(Duration::from_millis(2));
    }
    panic!("calibration did not end within {budget:?}");
}
