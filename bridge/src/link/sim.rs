//! The `sim` link: the core's [`TimedHead`] (the one timed simulated head: moves at the
//! speed limit, settling, the IMU at its rate, encoder quantisation) on the bridge's clock.
//! Faults can be injected through a [`FaultHandle`] so tests can see what the bridge does
//! when a robot misbehaves.

use super::{HeadLink, LinkError};
use crate::robot::RobotConfig;
use headcal_core::protocol::{Fault, RobotDescription};
use headcal_core::timed_head::{FaultError, TimedHeadError, check_fault};
use headcal_core::{HeadTiming, Joints, Observation, SimConfig, TimedHead};
use std::sync::{Arc, Mutex};

/// Injects faults into a running [`SimLink`] from the robot thread's shell: each is checked
/// at once and takes effect at the link's next poll or move, as of the time it was injected.
#[derive(Clone, Debug, Default)]
pub struct FaultHandle(Arc<Mutex<Vec<(Fault, f64)>>>);

impl FaultHandle {
    /// Arms `fault` at robot time `now`: an IMU stall covers the samples from `now` on, even
    /// those the link generates at its next poll.
    pub fn inject(&self, fault: Fault, now: f64) -> Result<(), FaultError> {
        check_fault(&fault)?;
        self.0
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push((fault, now));
        Ok(())
    }

    fn take(&self) -> Vec<(Fault, f64)> {
        std::mem::take(&mut *self.0.lock().unwrap_or_else(|p| p.into_inner()))
    }
}

/// The simulated robot on the bridge's clock.
pub struct SimLink {
    head: TimedHead,
    description: RobotDescription,
    faults: FaultHandle,
}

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
        let timing = HeadTiming {
            settle: config.settle_s,
            imu_rate_hz: config.imu.rate_hz,
        };
        let faults = FaultHandle::default();
        let link = SimLink {
            head: TimedHead::new(sim.clone(), timing),
            description: config.description("sim"),
            faults: faults.clone(),
        };
        (link, faults, sim)
    }

    /// Applies the faults injected since the last call.
    fn arm_faults(&mut self) {
        for (fault, at) in self.faults.take() {
            // Checked when injected: cannot fail here.
            let _ = self.head.inject(fault, at);
        }
    }
}

fn link_error(e: TimedHeadError) -> LinkError {
    match e {
        TimedHeadError::Dropped => LinkError::Disconnected(e.to_string()),
        other => LinkError::Refused(other.to_string()),
    }
}

impl HeadLink for SimLink {
    fn description(&self) -> RobotDescription {
        self.description.clone()
    }

    fn poll(&mut self, now: f64) -> Result<(), LinkError> {
        self.arm_faults();
        self.head.advance(now).map_err(link_error)
    }

    fn take_imu(&mut self) -> Vec<(f64, Observation)> {
        self.head.take_imu()
    }

    fn encoders(&self) -> Joints {
        self.head.encoders()
    }

    fn start_move(&mut self, target: Joints, speed: Joints) -> Result<(), LinkError> {
        self.arm_faults();
        self.head.start_move(target, speed).map_err(link_error)
    }

    fn is_moving(&self) -> bool {
        self.head.is_moving()
    }

    fn stop(&mut self) -> Result<(), LinkError> {
        self.head.stop().map_err(link_error)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_take_effect_as_of_their_injection() {
        // The paper's simulated head: room for the 0.4 rad move (a real iCub has less).
        let (mut l, f, _) = SimLink::new(&RobotConfig::paper_sim());
        l.poll(0.0).unwrap();
        l.take_imu();
        f.inject(Fault::ImuStall { seconds: 0.5 }, 0.405).unwrap();
        l.poll(0.8).unwrap();
        assert_eq!(
            l.take_imu().len(),
            40,
            "samples up to the injection are kept"
        );
        f.inject(Fault::StopShort { fraction: 0.5 }, 1.0).unwrap();
        l.start_move(Joints::new(0.4, 0.0, 0.0), Joints::splat(1.0))
            .unwrap();
        assert!(l.is_moving());
        l.poll(5.0).unwrap();
        assert!((l.encoders().tilt - 0.2).abs() < 0.002);
        assert!(matches!(
            l.start_move(Joints::new(1.5, 0.0, 0.0), Joints::splat(1.0)),
            Err(LinkError::Refused(_))
        ));
        assert!(
            f.inject(Fault::ImuStall { seconds: f64::NAN }, 1.0)
                .is_err()
        );
        f.inject(Fault::LinkDrop, 5.0).unwrap();
        assert!(matches!(l.poll(5.1), Err(LinkError::Disconnected(_))));
    }
}
