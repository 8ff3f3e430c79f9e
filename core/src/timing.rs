//! Robot time, the cost of a calibration: each pose is a move under each joint's speed limit
//! (with an acceleration phase when one is given), a settling time, and K samples at the
//! IMU's rate.

use crate::Joints;
use serde::{Deserialize, Serialize};

/// How long a robot takes to move, settle and sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct MotionTiming {
    /// Speed limit per joint (rad/s); every joint moves at its limit and the move lasts as
    /// long as its slowest joint.
    pub speed: Joints,
    /// Acceleration limit per joint (rad/s²); `None`: the speed is reached at once.
    pub acceleration: Option<Joints>,
    /// Time the head takes to come to rest after a move (s).
    pub settle_s: f64,
    /// IMU sample rate (Hz).
    pub sample_rate_hz: f64,
}

impl Default for MotionTiming {
    /// The simulator's default: 0.5 rad/s, no acceleration phase, 0.3 s settling, 100 Hz.
    fn default() -> Self {
        MotionTiming {
            speed: Joints::splat(0.5),
            acceleration: None,
            settle_s: 0.3,
            sample_rate_hz: 100.0,
        }
    }
}

/// Time to travel `d` at speed `v` with acceleration `a` (trapezoid, or triangle when the
/// speed is never reached).
fn travel(d: f64, v: f64, a: Option<f64>) -> f64 {
    let d = d.abs();
    match a {
        Some(a) if a > 0.0 => {
            if d >= v * v / a {
                d / v + v / a
            } else {
                2.0 * (d / a).sqrt()
            }
        }
        _ => d / v,
    }
}

impl MotionTiming {
    /// Seconds to move from `from` to `to` (encoder displacements), every joint at its limit.
    pub fn move_seconds(&self, from: Joints, to: Joints) -> f64 {
        (0..3)
            .map(|i| {
                travel(
                    to.get(i) - from.get(i),
                    self.speed.get(i),
                    self.acceleration.map(|a| a.get(i)),
                )
            })
            .fold(0.0, f64::max)
    }

    /// Seconds to take `samples` IMU samples.
    pub fn sample_seconds(&self, samples: usize) -> f64 {
        samples as f64 / self.sample_rate_hz
    }

    /// Seconds for one pose: the move, the settling and the samples.
    pub fn pose_seconds(&self, from: Joints, to: Joints, samples: usize) -> f64 {
        self.move_seconds(from, to) + self.settle_s + self.sample_seconds(samples)
    }

    /// Whether the numbers describe a robot (positive, finite).
    pub fn is_valid(&self) -> bool {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        self.speed.to_array().iter().all(|&v| pos(v))
            && self
                .acceleration
                .is_none_or(|a| a.to_array().iter().all(|&v| pos(v)))
            && self.settle_s.is_finite()
            && self.settle_s >= 0.0
            && pos(self.sample_rate_hz)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    #[test]
    fn moves_take_the_slowest_joints_time_with_and_without_acceleration() {
        let mut t = MotionTiming {
            speed: Joints::new(0.5, 0.25, 1.0),
            acceleration: None,
            settle_s: 0.5,
            sample_rate_hz: 100.0,
        };
        let to = Joints::new(0.5, 0.5, -0.5);
        assert!((t.move_seconds(Joints::ZERO, to) - 2.0).abs() < 1e-12);
        assert!((t.pose_seconds(Joints::ZERO, to, 50) - 3.0).abs() < 1e-12);
        t.acceleration = Some(Joints::splat(1.0));
        // swing: 0.5 rad at 0.25 rad/s, a = 1: 0.5/0.25 + 0.25 = 2.25 s.
        assert!((t.move_seconds(Joints::ZERO, to) - 2.25).abs() < 1e-12);
        // a short move never reaches the speed: 2 sqrt(d / a).
        let short = Joints::new(0.01, 0.0, 0.0);
        assert!((t.move_seconds(Joints::ZERO, short) - 0.2).abs() < 1e-12);
        assert!(t.is_valid());
        t.sample_rate_hz = 0.0;
        assert!(!t.is_valid());
    }
}
