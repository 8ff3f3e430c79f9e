//! The simulated head on a clock: the one timed simulator behind the bridge's `sim` link, the
//! console's offline robot and the hub's virtual-time tests. It wraps [`SimulatedHead`] for
//! the readings (so every error source of [`SimConfig`] flows through) and adds time:
//!
//! - **motion**: a move runs in a straight line in joint space, every joint at no more than
//!   its speed limit and all of them arriving together, then **settles** for
//!   [`HeadTiming::settle`] seconds (a damped overshoot of 2% of the move, so that a reading
//!   taken too early is visibly off); the head is "moving" until it has settled;
//! - **the IMU** at its rate, on a fixed grid of sample times (`k / rate`), each sample with
//!   the encoders read at the same instant (quantised to the encoder tick);
//! - **faults** for tests and demos ([`Fault`]): an IMU stall, a move that stops short, a
//!   dropped link.
//!
//! Time is an argument ([`TimedHead::advance`]); nothing here reads a clock.
//!
//! Every rest has its own noise stream, seeded from the configuration's seed and the number
//! of rests so far: the `j`-th sample after the head came to rest is the same whenever the
//! move started, so a driver whose requests arrive at different times (a page at another
//! frame rate) measures the same values at the same poses.

use crate::protocol::Fault;
use crate::rng::Rng;
use crate::{Joints, LimitError, Observation, SimConfig, SimulatedHead};

/// How the simulated head moves in time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadTiming {
    /// Seconds the head takes to come to rest after reaching its target.
    pub settle: f64,
    /// IMU samples per second.
    pub imu_rate_hz: f64,
}

impl Default for HeadTiming {
    /// The iCub's: 0.3 s settling, a 100 Hz IMU.
    fn default() -> Self {
        HeadTiming {
            settle: 0.3,
            imu_rate_hz: 100.0,
        }
    }
}

/// IMU samples generated at most by one [`TimedHead::advance`]: an advance after a long
/// pause skips the older ones (a real IMU driver's buffer is bounded too).
pub const MAX_BACKLOG: usize = 200;

/// Settling after a `stop` lasts at most this long (seconds).
const STOP_SETTLE_S: f64 = 0.1;

/// Why the timed head refused a command.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimedHeadError {
    /// The target lies outside the simulated controller's own limits.
    #[error("{0}")]
    Limit(#[from] LimitError),
    /// A speed that is not positive and finite on every joint.
    #[error("bad speed {0}: every joint's speed must be positive and finite")]
    Speed(Joints),
    /// The link was dropped by an injected fault: nothing works any more.
    #[error("simulated link drop")]
    Dropped,
}

/// A fault whose parameters make no sense.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid fault: {0}")]
pub struct FaultError(pub String);

/// Checks a fault's parameters (the same checks [`TimedHead::inject`] makes).
pub fn check_fault(fault: &Fault) -> Result<(), FaultError> {
    match *fault {
        Fault::ImuStall { seconds }
            if !(seconds.is_finite() && seconds > 0.0 && seconds <= 3600.0) =>
        {
            Err(FaultError("seconds must be within (0, 3600]".into()))
        }
        Fault::StopShort { fraction }
            if !(fraction.is_finite() && (0.0..=1.0).contains(&fraction)) =>
        {
            Err(FaultError("fraction must be within [0, 1]".into()))
        }
        _ => Ok(()),
    }
}

/// A move in progress: where it started, where it will really end, and when.
#[derive(Clone, Copy, Debug)]
struct Trajectory {
    from: Joints,
    to: Joints,
    start: f64,
    duration: f64,
    settle: f64,
}

impl Trajectory {
    /// The true encoder displacement at time `t`: linear travel, then a decaying overshoot
    /// of 2% of the move while it settles.
    fn position(&self, t: f64) -> Joints {
        let s = t - self.start;
        if s < self.duration {
            let a = if self.duration > 0.0 {
                (s / self.duration).max(0.0)
            } else {
                1.0
            };
            return self.from + (self.to - self.from) * a;
        }
        let u = s - self.duration;
        if u >= self.settle || self.settle <= 0.0 {
            return self.to;
        }
        let decay = (-5.0 * u / self.settle).exp() * (1.0 - u / self.settle);
        let wobble = (u / self.settle * 3.0 * std::f64::consts::TAU).cos();
        self.to + (self.to - self.from) * (0.02 * decay * wobble)
    }

    fn end(&self) -> f64 {
        self.start + self.duration + self.settle
    }
}

/// Injected faults in force.
#[derive(Clone, Copy, Debug, Default)]
struct Faults {
    /// No IMU samples in `[stall_from, stall_until)`.
    stall_from: f64,
    stall_until: f64,
    /// The next move stops after this fraction of its way.
    stop_short: Option<f64>,
    /// Every advance and command fails from now on.
    dropped: bool,
}

/// The simulated head on a clock (see the module docs).
#[derive(Clone, Debug)]
pub struct TimedHead {
    head: SimulatedHead,
    timing: HeadTiming,
    now: f64,
    /// Index of the next IMU sample on the grid `k / rate`.
    next_sample: u64,
    trajectory: Option<Trajectory>,
    imu: Vec<(f64, Observation)>,
    faults: Faults,
    /// Rests begun so far (the start counts as the first); seeds each rest's noise.
    rests: u64,
}

impl TimedHead {
    /// The head `config` describes, at rest at encoder zero at time 0. A rate that is not
    /// positive and finite is taken as 100 Hz; a negative or non-finite settle as none.
    pub fn new(config: SimConfig, timing: HeadTiming) -> Self {
        let rate = if timing.imu_rate_hz.is_finite() && timing.imu_rate_hz > 0.0 {
            timing.imu_rate_hz
        } else {
            100.0
        };
        let settle = if timing.settle.is_finite() && timing.settle > 0.0 {
            timing.settle
        } else {
            0.0
        };
        TimedHead {
            head: SimulatedHead::new(config),
            timing: HeadTiming {
                settle,
                imu_rate_hz: rate,
            },
            now: 0.0,
            next_sample: 0,
            trajectory: None,
            imu: Vec::new(),
            faults: Faults::default(),
            rests: 1,
        }
    }

    /// The simulated head's configuration (its truth included).
    pub fn config(&self) -> &SimConfig {
        self.head.config()
    }

    /// The head's motion, settling and IMU timing.
    pub fn timing(&self) -> HeadTiming {
        self.timing
    }

    /// The ground truth a calibration should find.
    pub fn true_offsets(&self) -> Joints {
        self.head.true_offsets()
    }

    /// The head's clock: the time of the last [`advance`](Self::advance).
    pub fn now(&self) -> f64 {
        self.now
    }

    /// What the encoders read now (quantised).
    pub fn encoders(&self) -> Joints {
        self.head.encoders()
    }

    /// Whether an injected fault has dropped the link.
    pub fn is_dropped(&self) -> bool {
        self.faults.dropped
    }

    /// Whether a move is in progress, settling included.
    pub fn is_moving(&self) -> bool {
        self.trajectory.is_some()
    }

    /// When something next happens by itself: the next IMU sample, or the end of a move
    /// (never, once the link is dropped). A driver that advances to each such time in turn sees every change when it happens.
    pub fn next_event(&self) -> f64 {
        if self.faults.dropped {
            return f64::INFINITY;
        }
        let sample = self.sample_time(self.next_sample);
        match self.trajectory {
            Some(tr) => sample.min(tr.end()),
            None => sample,
        }
    }

    /// The time of grid sample `k`, exact for integer rates.
    fn sample_time(&self, k: u64) -> f64 {
        k as f64 / self.timing.imu_rate_hz
    }

    /// Advances the head to `now` (seconds): moves and settles, and takes every IMU sample
    /// due on the way (at most [`MAX_BACKLOG`] of them; older ones are skipped). A time
    /// earlier than the last is ignored: the clock never runs back.
    pub fn advance(&mut self, now: f64) -> Result<(), TimedHeadError> {
        if self.faults.dropped {
            return Err(TimedHeadError::Dropped);
        }
        if now.is_nan() || now < self.now {
            return Ok(());
        }
        let oldest = now - MAX_BACKLOG as f64 / self.timing.imu_rate_hz;
        if self.sample_time(self.next_sample) < oldest {
            self.next_sample = (oldest * self.timing.imu_rate_hz).ceil().max(0.0) as u64;
        }
        loop {
            let t = self.sample_time(self.next_sample);
            if t > now {
                break;
            }
            self.next_sample += 1;
            self.settle_by(t);
            if (self.faults.stall_from..self.faults.stall_until).contains(&t) {
                continue;
            }
            self.place_at(t);
            self.imu.push((t, self.head.sample()));
        }
        self.settle_by(now);
        self.place_at(now);
        self.now = now;
        Ok(())
    }

    /// Ends a move that has settled by `t`; the rest that begins gets its own noise stream.
    fn settle_by(&mut self, t: f64) {
        if let Some(tr) = self.trajectory
            && t >= tr.end()
        {
            self.head.set_encoders(tr.to);
            self.trajectory = None;
            self.rests += 1;
            let seed = self.config().seed;
            self.head.reseed(Rng::derive(seed, self.rests).next_u64());
        }
    }

    fn place_at(&mut self, t: f64) {
        if let Some(tr) = self.trajectory {
            self.head.set_encoders(tr.position(t));
        }
    }

    /// IMU samples taken since the last call, oldest first, each with its time.
    pub fn take_imu(&mut self) -> Vec<(f64, Observation)> {
        std::mem::take(&mut self.imu)
    }

    /// Starts a move from where the head is now to `target` at no more than `speed` (rad/s
    /// per joint). The simulated controller enforces its own limits, like a real one.
    pub fn start_move(&mut self, target: Joints, speed: Joints) -> Result<(), TimedHeadError> {
        if self.faults.dropped {
            return Err(TimedHeadError::Dropped);
        }
        self.config().limits.check(target)?;
        if !speed.is_finite() || speed.to_array().iter().any(|&s| s <= 0.0) {
            return Err(TimedHeadError::Speed(speed));
        }
        let from = self.head.true_angles() - self.head.true_offsets();
        let to = match self.faults.stop_short.take() {
            Some(f) => from + (target - from) * f,
            None => target,
        };
        let delta = to - from;
        let duration = (0..3)
            .map(|i| delta.get(i).abs() / speed.get(i))
            .fold(0.0, f64::max);
        self.trajectory = Some(Trajectory {
            from,
            to,
            start: self.now,
            duration,
            settle: self.timing.settle,
        });
        Ok(())
    }

    /// Stops where the head is now, with a short settling of its own. At rest: nothing.
    pub fn stop(&mut self) -> Result<(), TimedHeadError> {
        if self.faults.dropped {
            return Err(TimedHeadError::Dropped);
        }
        if let Some(tr) = self.trajectory {
            let here = tr.position(self.now);
            self.trajectory = Some(Trajectory {
                from: here,
                to: here,
                start: self.now,
                duration: 0.0,
                settle: self.timing.settle.min(STOP_SETTLE_S),
            });
        }
        Ok(())
    }

    /// Arms `fault` at time `now`: an IMU stall covers the samples from `now` on, even those
    /// the next [`advance`](Self::advance) generates.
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

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    fn head() -> TimedHead {
        let config = SimConfig {
            encoder_resolution: 0.087f64.to_radians(),
            ..SimConfig::default()
        };
        TimedHead::new(config, HeadTiming::default())
    }

    #[test]
    fn moves_take_time_at_the_speed_limit_and_settle() {
        let mut h = head();
        h.advance(0.0).unwrap();
        h.start_move(Joints::new(0.5, 0.1, 0.0), Joints::new(0.5, 0.05, 1.0))
            .unwrap();
        // Swing is the slow joint: 0.1 rad at 0.05 rad/s is 2 s, and tilt takes as long.
        h.advance(1.0).unwrap();
        assert!(h.is_moving());
        assert!((h.encoders().tilt - 0.25).abs() < 0.002, "{}", h.encoders());
        h.advance(2.25).unwrap();
        assert!(h.is_moving(), "still settling");
        h.advance(2.31).unwrap();
        assert!(!h.is_moving());
        // At rest the encoders read the target, quantised to the tick.
        let tick = 0.087f64.to_radians();
        assert!((h.encoders().tilt - 0.5).abs() <= tick / 2.0 + 1e-12);
        assert_eq!(h.encoders().tilt / tick, (h.encoders().tilt / tick).round());
        let imu = h.take_imu();
        assert_eq!(imu.len(), 232, "100 Hz from 0 to 2.31 s");
        assert!(
            imu.windows(2)
                .all(|w| (w[1].0 - w[0].0 - 0.01).abs() < 1e-9)
        );
        assert!(
            h.start_move(Joints::new(1.5, 0.0, 0.0), Joints::splat(1.0))
                .is_err()
        );
        assert!(
            h.start_move(Joints::ZERO, Joints::new(1.0, 0.0, 1.0))
                .is_err()
        );
    }

    #[test]
    fn every_rest_draws_the_same_noise_whenever_the_move_started() {
        // The same two moves, started at different times: the samples after each rest are
        // the same values.
        let at_rest = |start: f64| {
            let mut h = head();
            h.advance(start).unwrap();
            h.take_imu();
            h.start_move(Joints::new(0.2, 0.0, 0.0), Joints::splat(0.5))
                .unwrap();
            while h.is_moving() {
                h.advance(h.next_event()).unwrap();
            }
            let rest = h.now();
            h.take_imu();
            h.advance(rest + 0.1).unwrap();
            h.take_imu().into_iter().map(|(_, o)| o).collect::<Vec<_>>()
        };
        let a = at_rest(0.503);
        let b = at_rest(1.777);
        assert_eq!(a.len(), b.len());
        assert_eq!(a, b);
        assert_ne!(a[0], a[1], "noise varies from sample to sample");
    }

    #[test]
    fn a_stop_freezes_the_head_where_it_is() {
        let mut h = head();
        h.start_move(Joints::new(0.6, 0.0, 0.0), Joints::splat(0.5))
            .unwrap();
        h.advance(0.4).unwrap();
        h.stop().unwrap();
        h.advance(0.6).unwrap();
        assert!(!h.is_moving());
        assert!((h.encoders().tilt - 0.2).abs() < 0.002, "{}", h.encoders());
    }

    #[test]
    fn faults_stall_the_imu_stop_short_and_drop_the_link() {
        let mut h = head();
        h.advance(0.0).unwrap();
        h.take_imu();
        h.inject(Fault::ImuStall { seconds: 0.5 }, 0.405).unwrap();
        h.advance(0.405).unwrap();
        let before = h.take_imu().len();
        assert_eq!(before, 40, "samples before the stall are kept");
        h.advance(0.8).unwrap();
        assert!(h.take_imu().is_empty());
        h.advance(1.0).unwrap();
        assert_eq!(h.take_imu().len(), 10, "0.91 to 1.00 s");
        h.inject(Fault::StopShort { fraction: 0.5 }, 1.0).unwrap();
        h.start_move(Joints::new(0.4, 0.0, 0.0), Joints::splat(1.0))
            .unwrap();
        h.advance(5.0).unwrap();
        assert!((h.encoders().tilt - 0.2).abs() < 0.002);
        assert!(
            h.inject(Fault::ImuStall { seconds: f64::NAN }, 1.0)
                .is_err()
        );
        assert!(h.inject(Fault::StopShort { fraction: 2.0 }, 1.0).is_err());
        h.inject(Fault::LinkDrop, 5.0).unwrap();
        assert_eq!(h.advance(5.1), Err(TimedHeadError::Dropped));
        assert!(h.stop().is_err());
    }

    #[test]
    fn a_long_pause_skips_old_samples() {
        let mut h = head();
        h.advance(60.0).unwrap();
        let imu = h.take_imu();
        assert_eq!(imu.len(), MAX_BACKLOG + 1);
        assert!((imu.last().unwrap().0 - 60.0).abs() < 1e-9);
        h.advance(30.0).unwrap();
        assert!(h.take_imu().is_empty(), "the clock never runs back");
    }
}
