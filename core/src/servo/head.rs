//! The servo-level head on a clock, with the timed head's interface.

use super::ServoParams;
use super::body::{Body, Lever};
use super::dynamics::{self, Gains, MinJerk, State};
use crate::kinematics::{Axis, rot};
use crate::protocol::Fault;
use crate::rng::Rng;
use crate::timed_head::{FaultError, MAX_BACKLOG, TimedHeadError, check_fault};
use crate::{ImuKind, ImuReading, Joints, Observation, SimConfig};
use nalgebra::Vector3;

/// Injected faults in force (as the timed head's).
#[derive(Clone, Copy, Debug, Default)]
struct Faults {
    stall_from: f64,
    stall_until: f64,
    stop_short: Option<f64>,
    dropped: bool,
}

/// The servo-level simulated head (see the [module docs](super)).
#[derive(Clone, Debug)]
pub struct ServoHead {
    config: SimConfig,
    params: ServoParams,
    body: Body,
    gains: Gains,
    state: State,
    reference: MinJerk,
    /// The time the state is at.
    now: f64,
    rate_hz: f64,
    next_sample: u64,
    rng: Rng,
    imu: Vec<(f64, Observation)>,
    gyro: Vec<(f64, [f64; 3])>,
    faults: Faults,
}

impl ServoHead {
    /// The head `config` describes with servos `params`, at rest (settled, no sag) at encoder
    /// zero at time 0, its IMU at `imu_rate_hz` (100 Hz if that is not positive and finite).
    /// `config.settling` is not used: the servos make their own motion.
    pub fn new(config: SimConfig, params: ServoParams, imu_rate_hz: f64) -> Self {
        let body = Body::new(
            &config,
            Lever {
                forward: params.com[0],
                up: params.com[1],
            },
            Lever {
                forward: params.imu[0],
                up: params.imu[1],
            },
        );
        let gains = Gains {
            omega: std::f64::consts::TAU * params.natural_hz,
            zeta: params.damping,
            sag: params.sag,
            creep_s: params.creep_s.max(1e-3),
        };
        let state = State::settled(Joints::ZERO, &body, &gains);
        ServoHead {
            rng: Rng::new(config.seed),
            rate_hz: if imu_rate_hz.is_finite() && imu_rate_hz > 0.0 {
                imu_rate_hz
            } else {
                100.0
            },
            config,
            params,
            body,
            gains,
            state,
            reference: MinJerk::hold(Joints::ZERO),
            now: 0.0,
            next_sample: 0,
            imu: Vec::new(),
            gyro: Vec::new(),
            faults: Faults::default(),
        }
    }

    /// The simulated head's configuration (its truth included).
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The servos' parameters.
    pub fn params(&self) -> &ServoParams {
        &self.params
    }

    /// The ground truth a calibration should find.
    pub fn true_offsets(&self) -> Joints {
        self.config.offsets
    }

    /// The head's clock.
    pub fn now(&self) -> f64 {
        self.now
    }

    /// The IMU's rate (Hz).
    pub fn imu_rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The joints' true displacement now (not quantised).
    pub fn displacement(&self) -> Joints {
        self.state.x
    }

    /// The joints' rates now (rad/s).
    pub fn rates(&self) -> Joints {
        self.state.v
    }

    /// Where the reference is now (the board's commanded position).
    pub fn reference(&self) -> Joints {
        self.reference.at(self.now).0
    }

    /// What the encoders read now (quantised).
    pub fn encoders(&self) -> Joints {
        let res = self.config.encoder_resolution;
        if res > 0.0 {
            self.state.x.map(|v| (v / res).round() * res)
        } else {
            self.state.x
        }
    }

    /// Whether an injected fault has dropped the link.
    pub fn is_dropped(&self) -> bool {
        self.faults.dropped
    }

    /// Whether the reference still runs: the board's "moving". The head may still sag,
    /// ring and creep after it ends.
    pub fn is_moving(&self) -> bool {
        self.now < self.reference.end()
    }

    /// When the reference ends (the board's "done"; the past once it has).
    pub fn done_at(&self) -> f64 {
        self.reference.end()
    }

    fn sample_time(&self, k: u64) -> f64 {
        k as f64 / self.rate_hz
    }

    /// When something next happens by itself: the next IMU sample, or the end of the
    /// reference (never, once the link is dropped).
    pub fn next_event(&self) -> f64 {
        if self.faults.dropped {
            return f64::INFINITY;
        }
        let sample = self.sample_time(self.next_sample);
        if self.is_moving() {
            sample.min(self.reference.end())
        } else {
            sample
        }
    }

    /// Integrates the servos to `t` in steps of at most `step_s`.
    fn integrate_to(&mut self, t: f64) {
        let h = self.params.step_s.max(1e-5);
        while self.now < t {
            let dt = (t - self.now).min(h);
            // A hold's integral starts from the reference's end: step exactly onto it.
            let end = self.reference.end();
            let dt = if self.now < end && end < self.now + dt {
                end - self.now
            } else {
                dt
            };
            self.state = dynamics::step(
                &self.state,
                self.now,
                dt,
                &self.reference,
                &self.body,
                &self.gains,
            );
            self.now += dt;
        }
    }

    /// Advances the head to `now` (seconds), taking every IMU and gyroscope sample due on the
    /// way (at most [`MAX_BACKLOG`] of them; older ones are skipped, but the servos integrate
    /// through). A time earlier than the last is ignored.
    pub fn advance(&mut self, now: f64) -> Result<(), TimedHeadError> {
        if self.faults.dropped {
            return Err(TimedHeadError::Dropped);
        }
        if now.is_nan() || now < self.now {
            return Ok(());
        }
        let oldest = now - MAX_BACKLOG as f64 / self.rate_hz;
        loop {
            let t = self.sample_time(self.next_sample);
            if t > now {
                break;
            }
            self.next_sample += 1;
            self.integrate_to(t);
            if t < oldest || (self.faults.stall_from..self.faults.stall_until).contains(&t) {
                continue;
            }
            let (obs, gyro) = self.sample_now();
            self.imu.push((t, obs));
            self.gyro.push((t, gyro));
        }
        self.integrate_to(now);
        Ok(())
    }

    /// One IMU and gyroscope sample of the state now.
    fn sample_now(&mut self) -> (Observation, [f64; 3]) {
        let acc = dynamics::acceleration(
            &self.state,
            self.now,
            &self.reference,
            &self.body,
            &self.gains,
        );
        let g = self.config.noise.gravity;
        let feel = self.body.feel(self.state.x, self.state.v, acc, g);
        let imu = match self.config.imu {
            ImuKind::Accelerometer => {
                let s = &self.config.sources;
                let f = Vector3::from_fn(|k, _| (1.0 + s.scale[k]) * feel.force[k] + s.bias[k]);
                let f = self.config.noise.corrupt_force(&f, &mut self.rng);
                ImuReading::SpecificForce {
                    force: [f.x, f.y, f.z],
                }
            }
            ImuKind::Orientation => {
                let m = rot(Axis::Z, self.config.psi) * feel.orientation;
                ImuReading::from_matrix(&self.config.noise.corrupt_matrix(&m, &mut self.rng))
            }
        };
        let sd = self.params.gyro_std;
        let gyro = std::array::from_fn(|k| feel.rate[k] + self.rng.gaussian(sd));
        (
            Observation {
                encoders: self.encoders(),
                imu,
            },
            gyro,
        )
    }

    /// The noiseless specific force (m/s², sensor frame, error sources applied) the head's
    /// state gives now; for an orientation IMU, `g` times the up direction.
    pub fn ideal_force(&self) -> [f64; 3] {
        let acc = dynamics::acceleration(
            &self.state,
            self.now,
            &self.reference,
            &self.body,
            &self.gains,
        );
        let feel = self
            .body
            .feel(self.state.x, self.state.v, acc, self.config.noise.gravity);
        let s = &self.config.sources;
        std::array::from_fn(|k| (1.0 + s.scale[k]) * feel.force[k] + s.bias[k])
    }

    /// IMU samples taken since the last call, oldest first, each with its time.
    pub fn take_imu(&mut self) -> Vec<(f64, Observation)> {
        std::mem::take(&mut self.imu)
    }

    /// Gyroscope samples (rad/s, sensor frame) taken since the last call, at the IMU's times.
    pub fn take_gyro(&mut self) -> Vec<(f64, [f64; 3])> {
        std::mem::take(&mut self.gyro)
    }

    /// Starts a reference from where the reference is now to `target`, lasting
    /// `max |Δ| / speed` (rad/s per joint). The controller's own limits refuse a target
    /// outside them.
    pub fn start_move(&mut self, target: Joints, speed: Joints) -> Result<(), TimedHeadError> {
        if self.faults.dropped {
            return Err(TimedHeadError::Dropped);
        }
        self.config.limits.check(target)?;
        if !speed.is_finite() || speed.to_array().iter().any(|&s| s <= 0.0) {
            return Err(TimedHeadError::Speed(speed));
        }
        let from = self.reference();
        let to = match self.faults.stop_short.take() {
            Some(f) => from + (target - from) * f,
            None => target,
        };
        let d = to - from;
        let duration = (0..3)
            .map(|i| d.get(i).abs() / speed.get(i))
            .fold(0.0, f64::max);
        self.reference = MinJerk {
            from,
            to,
            start: self.now,
            duration,
        };
        self.state.integral = Joints::ZERO;
        Ok(())
    }

    /// Stops the reference where it is now (the head then settles on its own).
    pub fn stop(&mut self) -> Result<(), TimedHeadError> {
        if self.faults.dropped {
            return Err(TimedHeadError::Dropped);
        }
        if self.is_moving() {
            self.reference = MinJerk {
                start: self.now,
                ..MinJerk::hold(self.reference())
            };
        }
        Ok(())
    }

    /// Arms `fault` at time `now`, as [`crate::TimedHead::inject`] does.
    pub fn inject(&mut self, fault: Fault, now: f64) -> Result<(), FaultError> {
        check_fault(&fault)?;
        match fault {
            Fault::ImuStall { seconds } => {
                self.faults.stall_from = now;
                self.faults.stall_until = now + seconds;
            }
            Fault::StopShort { fraction } => self.faults.stop_short = Some(fraction),
            Fault::LinkDrop => self.faults.dropped = true,
            Fault::Clear => {
                self.faults.stall_until = 0.0;
                self.faults.stop_short = None;
            }
        }
        Ok(())
    }
}
