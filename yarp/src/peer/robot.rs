//! The simulated robot behind the peer's ports: six head axes (the neck's three and the
//! eyes' three) that move toward their targets at their reference speeds, and an IMU whose
//! accelerometer follows the true head pose through the core's kinematics
//! (`HeadModel::up_in_sensor`), with seeded noise.
//!
//! The board can play YARP's `fakeMotionControl` as issue 12 found it (never reporting a
//! move done, ignoring stops, reaching targets at once, no `IAxisInfo`), and the eyes can
//! move on their own the whole time, as when a gaze controller runs beside the calibration.

use headcal_core::rng::Rng;
use headcal_core::{HeadModel, Joints};
use std::time::Instant;

/// iCub head: neck pitch, roll, yaw, eyes tilt, version, vergence.
pub const AXES: usize = 6;
/// The eyes' axes on the head's board.
pub const EYES: std::ops::Range<usize> = 3..6;
/// How far the moving eyes swing each way (degrees).
const EYE_SWING_DEG: f64 = 10.0;

/// How the board behaves where real boards differ.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Quirks {
    /// The board never reports a move done (`fakeMotionControl::checkMotionDoneRaw` sets
    /// the flag false unconditionally).
    pub never_done: bool,
    /// A stop is acknowledged and does nothing (`fakeMotionControl` in position mode).
    pub ignores_stop: bool,
    /// A position move reaches its target at once (`fakeMotionControl::positionMoveRaw`).
    pub instant: bool,
    /// The board has no `IAxisInfo`: 4.x `getAxesRPC` answers `([err6]) 0`, names are
    /// refused.
    pub no_axis_info: bool,
    /// 4.x only: the board does not know `stopGroupRPC` and `checkMotionDoneGroupRPC`
    /// (answers `[fail]`, as to any unknown method).
    pub no_group_calls: bool,
    /// 4.x only: the board cannot read `stopGroupRPC` and `checkMotionDoneGroupRPC` and
    /// answers them with the carrier's ack alone, as YARP 4.0.0 answered the mixed joint
    /// list headcal once wrote (issue 18).
    pub unreadable_group_calls: bool,
    /// The board reports a move done this many milliseconds after the axes reached their
    /// targets, as a real board does when its reference trajectory ends after the encoders
    /// came within the tolerance (0.17 s on a long move, issue 18). 0: at once.
    pub done_lag_ms: u64,
}

/// The robot's state. Angles in degrees, as on the wire.
pub struct Robot {
    /// The chain the IMU follows.
    pub head: HeadModel,
    /// True offsets (radians, chain order): true angle = encoder + offset.
    pub offsets: Joints,
    /// Standard deviation of each accelerometer component (m/s²).
    pub accel_std: f64,
    /// Gravity (m/s²).
    pub gravity: f64,
    /// Mechanical limits the board refuses to go past (degrees, every axis).
    pub range_deg: f64,
    /// Where the board departs from a truthful one.
    pub quirks: Quirks,
    /// The eyes keep moving between ±10° on their own.
    pub eyes_moving: bool,
    pos: [f64; AXES],
    target: [f64; AXES],
    speed: [f64; AXES],
    /// Stop commands received per axis.
    stops: [u32; AXES],
    /// When each axis reached its target (`None` while it moves).
    arrived: [Option<Instant>; AXES],
    last: Instant,
    rng: Rng,
}

impl Robot {
    /// At zero, still, with the paper's chain; `seed` seeds the IMU noise.
    pub fn new(offsets: Joints, accel_std: f64, seed: u64) -> Robot {
        Robot {
            head: HeadModel::icub(),
            offsets,
            accel_std,
            gravity: 9.81,
            range_deg: 60.0,
            quirks: Quirks::default(),
            eyes_moving: false,
            pos: [0.0; AXES],
            target: [0.0; AXES],
            speed: [10.0; AXES],
            stops: [0; AXES],
            arrived: [Some(Instant::now()); AXES],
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
            if self.eyes_moving && EYES.contains(&j) && self.pos[j] == self.target[j] {
                self.target[j] = if self.pos[j] > 0.0 {
                    -EYE_SWING_DEG
                } else {
                    EYE_SWING_DEG
                };
            }
            let step = self.speed[j] * dt;
            let d = self.target[j] - self.pos[j];
            self.pos[j] = if d.abs() <= step {
                self.target[j]
            } else {
                self.pos[j] + step * d.signum()
            };
            if self.pos[j] != self.target[j] {
                self.arrived[j] = None;
            } else if self.arrived[j].is_none() {
                self.arrived[j] = Some(now);
            }
        }
    }

    /// Every axis's encoder now (degrees).
    pub fn encoders(&mut self) -> [f64; AXES] {
        self.advance();
        self.pos
    }

    /// Whether the axes are at their targets (what a truthful board reports).
    pub fn at_target(&mut self, axes: impl IntoIterator<Item = usize>) -> bool {
        self.advance();
        axes.into_iter()
            .all(|a| a < AXES && self.pos[a] == self.target[a])
    }

    /// What the board reports for `axes`: at target, unless it never reports done.
    pub fn reports_done(&mut self, axes: impl IntoIterator<Item = usize>) -> bool {
        self.advance();
        let lag = std::time::Duration::from_millis(self.quirks.done_lag_ms);
        let now = Instant::now();
        !self.quirks.never_done
            && axes.into_iter().all(|a| {
                a < AXES && self.arrived[a].is_some_and(|at| now.duration_since(at) >= lag)
            })
    }

    /// Starts a move of `axis` to `deg`; refused outside the range or for a bad axis.
    pub fn move_to(&mut self, axis: usize, deg: f64) -> bool {
        self.advance();
        if axis >= AXES || !deg.is_finite() || deg.abs() > self.range_deg {
            return false;
        }
        if self.target[axis] != deg || self.pos[axis] != deg {
            self.arrived[axis] = None;
        }
        self.target[axis] = deg;
        if self.quirks.instant {
            self.pos[axis] = deg;
            self.arrived[axis] = Some(Instant::now());
        }
        true
    }

    /// Sets `axis`'s reference speed; refused for a bad axis or speed.
    pub fn set_speed(&mut self, axis: usize, deg_s: f64) -> bool {
        if axis >= AXES || !deg_s.is_finite() || deg_s <= 0.0 {
            return false;
        }
        self.speed[axis] = deg_s;
        true
    }

    /// Stops `axis` (unless the board ignores stops); refused for a bad axis.
    pub fn stop(&mut self, axis: usize) -> bool {
        self.advance();
        if axis >= AXES {
            return false;
        }
        self.stops[axis] += 1;
        if !self.quirks.ignores_stop {
            self.target[axis] = self.pos[axis];
        }
        true
    }

    /// Stop commands received per axis.
    pub fn stops(&self) -> [u32; AXES] {
        self.stops
    }

    /// The name of an axis, as `fakeMotionControl` gives it (`joint0`...).
    pub fn axis_name(&self, axis: usize) -> Option<String> {
        (axis < AXES && !self.quirks.no_axis_info).then(|| format!("joint{axis}"))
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
