//! The simulated robot behind the peer's ports: six head axes that move toward their
//! targets at their reference speeds, and an IMU whose accelerometer follows the true head
//! pose through the core's kinematics (`HeadModel::up_in_sensor`), with seeded noise.

use headcal_core::rng::Rng;
use headcal_core::{HeadModel, Joints};
use std::time::Instant;

/// iCub head: neck pitch, roll, yaw, eyes tilt, version, vergence.
pub const AXES: usize = 6;

/// The robot's state. Angles in degrees, as on the wire.
pub struct Robot {
    pub head: HeadModel,
    /// True offsets (radians, chain order): true angle = encoder + offset.
    pub offsets: Joints,
    /// Standard deviation of each accelerometer component (m/s²).
    pub accel_std: f64,
    pub gravity: f64,
    /// Mechanical limits the board refuses to go past (degrees, every axis).
    pub range_deg: f64,
    pos: [f64; AXES],
    target: [f64; AXES],
    speed: [f64; AXES],
    last: Instant,
    rng: Rng,
}

impl Robot {
    pub fn new(offsets: Joints, accel_std: f64, seed: u64) -> Robot {
        Robot {
            head: HeadModel::icub(),
            offsets,
            accel_std,
            gravity: 9.81,
            range_deg: 60.0,
            pos: [0.0; AXES],
            target: [0.0; AXES],
            speed: [10.0; AXES],
            last: Instant::now(),
            rng: Rng::new(seed),
        }
    }

    /// Integrates the trajectories up to now.
    fn advance(&mut self) {
        let now = Instant::now();
        let dt = now.duration_since(self.last).as_secs_f64();
        self.last = now;
        for j in 0..AXES {
            let step = self.speed[j] * dt;
            let d = self.target[j] - self.pos[j];
            self.pos[j] = if d.abs() <= step {
                self.target[j]
            } else {
                self.pos[j] + step * d.signum()
            };
        }
    }

    pub fn encoders(&mut self) -> [f64; AXES] {
        self.advance();
        self.pos
    }

    pub fn is_done(&mut self) -> bool {
        self.advance();
        self.pos == self.target
    }

    /// Starts a move of `axis` to `deg`; refused outside the range or for a bad axis.
    pub fn move_to(&mut self, axis: usize, deg: f64) -> bool {
        self.advance();
        if axis >= AXES || !deg.is_finite() || deg.abs() > self.range_deg {
            return false;
        }
        self.target[axis] = deg;
        true
    }

    pub fn set_speed(&mut self, axis: usize, deg_s: f64) -> bool {
        if axis >= AXES || !deg_s.is_finite() || deg_s <= 0.0 {
            return false;
        }
        self.speed[axis] = deg_s;
        true
    }

    pub fn stop(&mut self, axis: usize) -> bool {
        self.advance();
        if axis >= AXES {
            return false;
        }
        self.target[axis] = self.pos[axis];
        true
    }

    /// The true neck angles (radians, chain order).
    pub fn true_angles(&mut self) -> Joints {
        self.advance();
        let e = Joints::new(
            self.pos[0].to_radians(),
            self.pos[1].to_radians(),
            self.pos[2].to_radians(),
        );
        e + self.offsets
    }

    /// One accelerometer sample (m/s², sensor frame): `g · up + noise`.
    pub fn accelerometer(&mut self) -> [f64; 3] {
        let q = self.true_angles();
        let up = self.head.up_in_sensor(q);
        let mut f = [0.0; 3];
        for (i, v) in f.iter_mut().enumerate() {
            *v = self.gravity * up[i] + self.rng.gaussian(self.accel_std);
        }
        f
    }
}
