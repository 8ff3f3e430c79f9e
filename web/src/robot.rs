//! The console's two robots behind one vocabulary: what the console asks of a robot
//! ([`RobotRequest`]) and what comes back ([`RobotInput`]). The live client maps these to the
//! bridge's protocol; [`OfflineRobot`] answers them itself with the core's simulated head, on
//! the page's clock, moving smoothly so the 3D view has something honest to show.

use headcal_core::protocol::{RobotDescription, StatusState};
use headcal_core::sim::{SimConfig, SimulatedHead};
use headcal_core::{Joints, Observation};
use std::collections::VecDeque;

/// Something the console asks the robot to do.
#[derive(Clone, Debug, PartialEq)]
pub enum RobotRequest {
    Move {
        target: Joints,
    },
    Sample {
        count: usize,
    },
    /// Stop all motion now (also the big red button).
    Stop,
    ApplyZero {
        offsets: Joints,
    },
}

/// Something the robot (or the link to it) reports.
#[derive(Clone, Debug, PartialEq)]
pub enum RobotInput {
    Connected {
        session: String,
        robot: Option<RobotDescription>,
        controller: bool,
    },
    Disconnected {
        reason: String,
    },
    MoveDone {
        encoders: Joints,
        reached: bool,
    },
    Samples(Vec<Observation>),
    /// One sample of the continuous IMU stream (the stillness check and the 3D view).
    Imu {
        time: f64,
        observation: Observation,
    },
    Encoders(Joints),
    /// Control was granted (true) or lost to another client (false).
    Role {
        controller: bool,
    },
    /// The bridge's broadcast state (`imu_stalled`, `watchdog`, `link_lost`, ...).
    Status {
        state: StatusState,
        message: String,
    },
    Stopped {
        encoders: Joints,
        reason: String,
    },
    ZeroApplied {
        offsets: Joints,
    },
    Error {
        message: String,
    },
}

/// A move in progress: linear in joint space, at a fixed speed.
#[derive(Clone, Copy, Debug)]
struct Motion {
    from: Joints,
    to: Joints,
    start: f64,
    duration: f64,
}

/// The simulated head on real (page) time: moves take time, settle, then answer.
/// Most stream samples one tick delivers (a second at 20 Hz).
const STREAM_CATCH_UP: usize = 20;

pub struct OfflineRobot {
    head: SimulatedHead,
    /// The same head with its own noise for the IMU stream: how many stream samples a
    /// frame takes then never changes the calibration's samples (a seed and a typed truth
    /// give the same run at any frame rate).
    stream_head: SimulatedHead,
    motion: Option<Motion>,
    /// Samples still owed for a `Sample` request, with when the next is due.
    sampling: Option<(usize, f64, Vec<Observation>)>,
    last_stream: f64,
    out: VecDeque<RobotInput>,
    /// Set by `ApplyZero`: encoders read raw + zero, as the bridge does.
    zero: Joints,
    /// Joint speed (rad/s); faster than a real neck so the demo does not drag.
    pub speed: f64,
    pub settle: f64,
    pub sample_period: f64,
    pub stream_period: f64,
}

impl OfflineRobot {
    pub fn new(config: SimConfig) -> Self {
        let stream_seed = config.seed ^ 0x5eed_5eed_5eed_5eed;
        OfflineRobot {
            stream_head: SimulatedHead::new(SimConfig {
                seed: stream_seed,
                ..config.clone()
            }),
            head: SimulatedHead::new(config),
            motion: None,
            sampling: None,
            last_stream: f64::NEG_INFINITY,
            out: VecDeque::new(),
            zero: Joints::ZERO,
            speed: 1.2,
            settle: 0.15,
            sample_period: 0.01,
            stream_period: 0.05,
        }
    }

    pub fn config(&self) -> &SimConfig {
        self.head.config()
    }

    pub fn true_offsets(&self) -> Joints {
        self.head.true_offsets()
    }

    pub fn is_moving(&self) -> bool {
        self.motion.is_some()
    }

    /// Where the encoders are now, mid-move included (in the applied zero's frame).
    pub fn encoders(&self, now: f64) -> Joints {
        self.raw_encoders(now) + self.zero
    }

    fn raw_encoders(&self, now: f64) -> Joints {
        match self.motion {
            Some(m) => {
                let k = ((now - m.start) / m.duration.max(1e-9)).clamp(0.0, 1.0);
                let s = k * k * (3.0 - 2.0 * k);
                m.from + (m.to - m.from) * s
            }
            None => self.head.encoders(),
        }
    }

    pub fn handle(&mut self, now: f64, request: RobotRequest) {
        match request {
            RobotRequest::Move { target } => {
                let target = target - self.zero;
                let from = self.raw_encoders(now);
                if let Err(e) = self.head.config().limits.check(target) {
                    self.out.push_back(RobotInput::Error {
                        message: format!("move refused: {e}"),
                    });
                    return;
                }
                let duration = (target - from).max_abs() / self.speed + self.settle;
                self.motion = Some(Motion {
                    from,
                    to: target,
                    start: now,
                    duration,
                });
            }
            RobotRequest::Sample { count } => {
                self.sampling = Some((count, now, Vec::with_capacity(count)));
            }
            RobotRequest::Stop => {
                let here = self.raw_encoders(now);
                self.head.set_encoders(here);
                self.motion = None;
                self.sampling = None;
                self.out.push_back(RobotInput::Stopped {
                    encoders: here + self.zero,
                    reason: "stop requested".into(),
                });
            }
            RobotRequest::ApplyZero { offsets } => {
                self.zero = offsets;
                self.out.push_back(RobotInput::ZeroApplied { offsets });
            }
        }
    }

    /// Advances to `now`; returns what the robot reports.
    pub fn tick(&mut self, now: f64) -> Vec<RobotInput> {
        if let Some(m) = self.motion {
            let here = self.raw_encoders(now);
            self.head.set_encoders(here);
            if now >= m.start + m.duration {
                self.motion = None;
                let reached = self.head.move_to(m.to).unwrap_or(here);
                self.out.push_back(RobotInput::MoveDone {
                    encoders: reached + self.zero,
                    reached: true,
                });
            }
        }
        if let Some((count, mut due, mut got)) = self.sampling.take() {
            while got.len() < count && due <= now {
                got.push(self.sample());
                due += self.sample_period;
            }
            if got.len() >= count {
                self.out.push_back(RobotInput::Samples(got));
            } else {
                self.sampling = Some((count, due, got));
            }
        }
        // The stream keeps its rate whatever the page's frame rate: a slow frame gets every
        // sample due since the last one (at most a second's worth, after a sleeping tab).
        if now - self.last_stream >= self.stream_period {
            let due = ((now - self.last_stream) / self.stream_period).floor();
            let n = if due.is_finite() {
                (due as usize).min(STREAM_CATCH_UP)
            } else {
                1
            };
            self.stream_head.set_encoders(self.head.encoders());
            for k in (0..n).rev() {
                let mut observation = self.stream_head.sample();
                observation.encoders = observation.encoders + self.zero;
                self.out.push_back(RobotInput::Imu {
                    time: now - k as f64 * self.stream_period,
                    observation,
                });
            }
            self.last_stream = now;
        }
        self.out.drain(..).collect()
    }

    fn sample(&mut self) -> Observation {
        let mut o = self.head.sample();
        o.encoders = o.encoders + self.zero;
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_move_takes_time_then_reports_done() {
        let mut r = OfflineRobot::new(SimConfig::default());
        r.handle(
            0.0,
            RobotRequest::Move {
                target: Joints::new(0.6, 0.0, 0.0),
            },
        );
        assert!(
            r.tick(0.1)
                .iter()
                .all(|i| !matches!(i, RobotInput::MoveDone { .. }))
        );
        let mid = r.encoders(0.3).tilt;
        assert!(mid > 0.0 && mid < 0.6);
        let done = r.tick(2.0);
        assert!(
            done.iter()
                .any(|i| matches!(i, RobotInput::MoveDone { .. }))
        );
        r.handle(2.0, RobotRequest::Sample { count: 5 });
        let s = r.tick(2.1);
        assert!(
            s.iter()
                .any(|i| matches!(i, RobotInput::Samples(v) if v.len() == 5))
        );
    }

    #[test]
    fn the_imu_stream_keeps_its_rate_at_a_slow_frame_rate() {
        let mut r = OfflineRobot::new(SimConfig::default());
        let count = |inputs: Vec<RobotInput>| {
            inputs
                .iter()
                .filter(|i| matches!(i, RobotInput::Imu { .. }))
                .count()
        };
        assert_eq!(count(r.tick(0.0)), 1);
        // One frame a second: each brings the second's 20 samples, in time order.
        let got = r.tick(1.0);
        let times: Vec<f64> = got
            .iter()
            .filter_map(|i| match i {
                RobotInput::Imu { time, .. } => Some(*time),
                _ => None,
            })
            .collect();
        assert_eq!(times.len(), 20);
        assert!(times.windows(2).all(|w| w[1] > w[0]) && times[19] == 1.0);
        // A tab asleep for a minute gets a second's worth, not a flood.
        assert_eq!(count(r.tick(61.0)), STREAM_CATCH_UP);
    }

    #[test]
    fn stop_freezes_mid_move() {
        let mut r = OfflineRobot::new(SimConfig::default());
        r.handle(
            0.0,
            RobotRequest::Move {
                target: Joints::new(0.6, 0.0, 0.0),
            },
        );
        r.handle(0.2, RobotRequest::Stop);
        let here = r.encoders(0.2);
        assert!(!r.is_moving());
        assert_eq!(r.encoders(5.0), here);
    }
}
