//! The `sim` link: the core's [`SimulatedHead`] on real time. Moves follow straight-line
//! trajectories in joint space at the configured speed limit (every joint arrives at once),
//! then a short damped oscillation while the head settles; the IMU is sampled at its rate with
//! the configured noise, and the encoders are quantised. Faults can be injected through a
//! [`FaultHandle`] so tests can see what the bridge does when a robot misbehaves.

use super::{HeadLink, LinkError};
use crate::robot::RobotConfig;
use headcal_core::protocol::{Fault, RobotDescription};
use headcal_core::{Joints, Observation, SimConfig, SimulatedHead};
use std::sync::{Arc, Mutex};

/// Pending faults, shared between the link and whoever injects them.
#[derive(Debug, Default)]
struct Faults {
    /// No IMU samples in `[imu_stall_from, imu_stall_until)` (robot time).
    imu_stall_from: f64,
    imu_stall_until: f64,
    /// The next move stops after this fraction of its way.
    stop_short: Option<f64>,
    /// Every poll fails from now on.
    link_dropped: bool,
}

/// Injects faults into a running [`SimLink`] from another thread.
#[derive(Clone, Debug, Default)]
pub struct FaultHandle(Arc<Mutex<Faults>>);

/// A fault whose parameters make no sense.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid fault: {0}")]
pub struct FaultError(pub String);

impl FaultHandle {
    /// Arms `fault` at robot time `now`: an IMU stall covers the samples from `now` on, even
    /// those the link generates at its next poll.
    pub fn inject(&self, fault: Fault, now: f64) -> Result<(), FaultError> {
        let mut f = self.0.lock().unwrap_or_else(|p| p.into_inner());
        match fault {
            Fault::ImuStall { seconds } => {
                if !(seconds.is_finite() && seconds > 0.0 && seconds <= 3600.0) {
                    return Err(FaultError("seconds must be within (0, 3600]".into()));
                }
                f.imu_stall_from = now;
                f.imu_stall_until = now + seconds;
            }
            Fault::StopShort { fraction } => {
                if !(fraction.is_finite() && (0.0..=1.0).contains(&fraction)) {
                    return Err(FaultError("fraction must be within [0, 1]".into()));
                }
                f.stop_short = Some(fraction);
            }
            Fault::LinkDrop => f.link_dropped = true,
            Fault::Clear => {
                f.imu_stall_until = 0.0;
                f.stop_short = None;
            }
        }
        Ok(())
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
    /// of 2% of the move during settling (so samples taken too early are visibly off).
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

/// The simulated robot on the bridge's clock.
pub struct SimLink {
    head: SimulatedHead,
    description: RobotDescription,
    settle: f64,
    period: f64,
    now: f64,
    next_sample: f64,
    trajectory: Option<Trajectory>,
    imu: Vec<(f64, Observation)>,
    faults: FaultHandle,
}

/// Samples generated at most per poll: a poll after a long pause does not flood the bridge
/// with a backlog (a real IMU's driver buffer is bounded too).
const MAX_BACKLOG: usize = 200;

impl SimLink {
    /// A simulated head as `config` describes it, with the truth from `config.sim`. Returns
    /// the link, the handle to inject faults, and the truth (for tests and demos).
    pub fn new(config: &RobotConfig) -> (Self, FaultHandle, SimConfig) {
        let mut sim = SimConfig::random(config.sim.seed, config.model.max_offset);
        if let Some(o) = config.sim.offsets {
            sim.offsets = o;
        }
        if let Some(psi) = config.sim.psi {
            sim.psi = psi;
        }
        sim.head = config.sim_head();
        sim.imu = config.imu.kind;
        sim.noise = config.imu.noise;
        sim.encoder_resolution = config.encoder_resolution;
        sim.limits = config.limits;
        let faults = FaultHandle::default();
        let link = SimLink {
            head: SimulatedHead::new(sim.clone()),
            description: config.description("sim"),
            settle: config.settle_s,
            period: 1.0 / config.imu.rate_hz,
            now: 0.0,
            next_sample: 0.0,
            trajectory: None,
            imu: Vec::new(),
            faults: faults.clone(),
        };
        (link, faults, sim)
    }

    fn place_at(&mut self, t: f64) {
        if let Some(tr) = self.trajectory {
            self.head.set_encoders(tr.position(t));
        }
    }
}

impl HeadLink for SimLink {
    fn description(&self) -> RobotDescription {
        self.description.clone()
    }

    fn poll(&mut self, now: f64) -> Result<(), LinkError> {
        let ((stall_from, stall_until), dropped) = {
            let f = self.faults.0.lock().unwrap_or_else(|p| p.into_inner());
            ((f.imu_stall_from, f.imu_stall_until), f.link_dropped)
        };
        if dropped {
            return Err(LinkError::Disconnected("simulated link drop".into()));
        }
        if now < self.now {
            return Ok(());
        }
        // Skip a backlog older than MAX_BACKLOG samples.
        let oldest = now - MAX_BACKLOG as f64 * self.period;
        if self.next_sample < oldest {
            self.next_sample = oldest;
        }
        while self.next_sample <= now {
            let t = self.next_sample;
            self.next_sample += self.period;
            if (stall_from..stall_until).contains(&t) {
                continue;
            }
            self.place_at(t);
            self.imu.push((t, self.head.sample()));
        }
        self.now = now;
        self.place_at(now);
        if self.trajectory.is_some_and(|tr| now >= tr.end()) {
            self.trajectory = None;
        }
        Ok(())
    }

    fn take_imu(&mut self) -> Vec<(f64, Observation)> {
        std::mem::take(&mut self.imu)
    }

    fn encoders(&self) -> Joints {
        self.head.encoders()
    }

    fn start_move(&mut self, target: Joints, speed: Joints) -> Result<(), LinkError> {
        // The simulated controller enforces its own limits too, like a real one would.
        self.description
            .limits
            .check(target)
            .map_err(|e| LinkError::Refused(e.to_string()))?;
        if !speed.is_finite() || speed.to_array().iter().any(|&s| s <= 0.0) {
            return Err(LinkError::Refused(format!("bad speed {speed}")));
        }
        let from = self.head.true_angles() - self.head.true_offsets();
        let short = self
            .faults
            .0
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .stop_short
            .take();
        let to = match short {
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
            settle: self.settle,
        });
        Ok(())
    }

    fn is_moving(&self) -> bool {
        self.trajectory.is_some()
    }

    fn stop(&mut self) -> Result<(), LinkError> {
        if let Some(tr) = self.trajectory {
            // Stop where the head is now, with a settling of its own.
            let here = tr.position(self.now);
            self.trajectory = Some(Trajectory {
                from: here,
                to: here,
                start: self.now,
                duration: 0.0,
                settle: self.settle.min(0.1),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link() -> (SimLink, FaultHandle) {
        let (l, f, _) = SimLink::new(&RobotConfig::paper_sim());
        (l, f)
    }

    #[test]
    fn moves_take_time_at_the_speed_limit_and_settle() {
        let (mut l, _) = link();
        l.poll(0.0).unwrap();
        l.start_move(Joints::new(0.5, 0.0, 0.0), Joints::splat(0.5))
            .unwrap();
        l.poll(0.5).unwrap();
        assert!(l.is_moving());
        assert!((l.encoders().tilt - 0.25).abs() < 0.01);
        l.poll(1.2).unwrap();
        assert!(l.is_moving(), "still settling");
        l.poll(1.31).unwrap();
        assert!(!l.is_moving());
        assert!((l.encoders().tilt - 0.5).abs() < 0.002);
        let imu = l.take_imu();
        assert!((130..=133).contains(&imu.len()), "{} samples", imu.len());
    }

    #[test]
    fn faults_stall_the_imu_stop_short_and_drop_the_link() {
        let (mut l, f) = link();
        l.poll(0.0).unwrap();
        l.take_imu();
        f.inject(Fault::ImuStall { seconds: 0.5 }, 0.4).unwrap();
        l.poll(0.4).unwrap();
        let before = l.take_imu().len();
        assert!(
            (39..=40).contains(&before),
            "samples before the stall are kept: {before}"
        );
        l.poll(0.8).unwrap();
        assert!(l.take_imu().is_empty());
        l.poll(1.0).unwrap();
        assert!(!l.take_imu().is_empty());
        f.inject(Fault::StopShort { fraction: 0.5 }, 1.0).unwrap();
        l.start_move(Joints::new(0.4, 0.0, 0.0), Joints::splat(1.0))
            .unwrap();
        l.poll(5.0).unwrap();
        assert!((l.encoders().tilt - 0.2).abs() < 0.002);
        assert!(
            l.start_move(Joints::new(1.5, 0.0, 0.0), Joints::splat(1.0))
                .is_err()
        );
        assert!(
            f.inject(Fault::ImuStall { seconds: f64::NAN }, 1.0)
                .is_err()
        );
        f.inject(Fault::LinkDrop, 5.0).unwrap();
        assert!(l.poll(5.1).is_err());
    }
}
