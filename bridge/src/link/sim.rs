//! The `sim` link: the core's [`TimedHead`] (the one timed simulated head: moves at the
//! speed limit, settling, the IMU at its rate, encoder quantisation) on the bridge's clock.
//! Faults can be injected through a [`FaultHandle`] so tests can see what the bridge does
//! when a robot misbehaves.
//!
//! With `[imu] preset`, the head has that IMU's error sources: its misalignment, and for an
//! accelerometer its bias and scale, drawn from `[sim] seed` within the preset's spreads
//! (unless `[sim] sources` gives them or `[sim] draw_sources = false`), and the chest's tilt
//! `[sim] chest` (level by default): a realistic head, whose zero the paper's three-offset
//! model gets wrong by about the misalignment (see `docs/robot-config.md`).

use super::{HeadLink, LinkError};
use crate::robot::RobotConfig;
use headcal_core::extended::ErrorSources;
use headcal_core::protocol::{Fault, RobotDescription};
use headcal_core::rng::Rng;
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

/// The simulated IMU's error sources: `[sim] sources` if given, else drawn from the seed
/// within the preset's spreads (with a preset and `draw_sources`), else none.
pub fn sim_sources(config: &RobotConfig) -> ErrorSources {
    if let Some(s) = config.sim.sources {
        return s;
    }
    match config.imu.preset {
        Some(p) if config.sim.draw_sources => {
            // Its own stream of the seed: the truth's offsets stay those of the same seed
            // without a preset.
            p.spec()
                .spreads
                .draw(&mut Rng::derive(config.sim.seed, 0x50_75_72_63))
        }
        _ => ErrorSources::NONE,
    }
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
        sim.sources = sim_sources(config);
        sim.chest = config.sim.chest.unwrap_or_default();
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
    fn a_preset_gives_the_head_its_error_sources_seeded_or_as_written() {
        let parse = |t: &str| RobotConfig::parse(t, "t").unwrap();
        let bno = parse("[imu]\npreset = \"bno055\"\n[sim]\nseed = 4\n");
        let (_, _, truth) = SimLink::new(&bno);
        let s = truth.sources;
        assert!(
            s.mount[0] != 0.0 && s.bias[2] != 0.0 && s.scale[1] != 0.0,
            "{s:?}"
        );
        assert!(s.mount[..2].iter().all(|m| m.abs() <= 1f64.to_radians()));
        assert!(s.bias.iter().all(|b| b.abs() <= 0.05) && s.mount[2] == 0.0);
        assert_eq!(SimLink::new(&bno).2.sources, s, "seeded");
        let other = parse("[imu]\npreset = \"bno055\"\n[sim]\nseed = 5\n");
        assert_ne!(SimLink::new(&other).2.sources, s);
        // Without a preset, the paper's perfect IMU; with draw_sources off, too.
        assert_eq!(SimLink::new(&parse("")).2.sources, ErrorSources::NONE);
        let off = parse("[imu]\npreset = \"bno055\"\n[sim]\ndraw_sources = false\n");
        assert_eq!(SimLink::new(&off).2.sources, ErrorSources::NONE);
        let given = parse(
            "[sim]\nsources = { mount = [0.01, -0.02, 0.0], bias = [0.0, 0.0, 0.03] }\nchest = { pitch = 0.01, roll = -0.005 }\n",
        );
        let (_, _, t) = SimLink::new(&given);
        assert_eq!(t.sources.mount, [0.01, -0.02, 0.0]);
        assert_eq!(t.sources.bias, [0.0, 0.0, 0.03]);
        assert_eq!((t.chest.pitch, t.chest.roll), (0.01, -0.005));
        assert!(RobotConfig::parse("[sim]\nsources = { mount = [1.0, 0.0, 0.0] }\n", "t").is_err());
        assert!(RobotConfig::parse("[sim]\nchest = { pitch = 0.9, roll = 0.0 }\n", "t").is_err());
    }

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
