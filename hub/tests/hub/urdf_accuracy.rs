//! Issue 13 point 9 on an official iCub URDF's head (issue 9: "a calibration of the simulated
//! head built from an official URDF ... recovers the offsets at the bound"): calibrations
//! through the hub on virtual time against the head iCubGenova04's URDF describes, with
//! the limits and speed `headcal serve --config` derives from it (the URDF's range shrunk by
//! the 2° margin and the 5° largest start-up offset, 10°/s), 0.3 s settling, the 100 Hz IMU
//! and the 0.087° encoder tick; each run has its own truth within ±5°. The error of each
//! estimate is compared with the sigma it reports.
//!
//! `HEADCAL_LIVE_RUNS=N cargo test -p headcal-hub --test hub urdf_accuracy -- --nocapture`
//! prints the figures for N runs (default 100). Skipped, saying why, without the models
//! (`scripts/setup.sh` caches them).

use crate::live_accuracy::{Ratios, live_runs};
use crate::pair::{Pair, TICK};
use headcal_core::urdf::{ChainSpec, Urdf};
use headcal_core::{HeadTiming, SimConfig, TimedHead};
use headcal_hub::sim::sim_description;
use headcal_testkit::icub::{ROBOTS, models_dir};

/// The margin and the largest start-up offset the bridge shrinks a URDF's range by.
const MARGIN_DEG: f64 = 2.0;
const MAX_OFFSET_DEG: f64 = 5.0;

/// The simulated head an official iCub model's URDF describes, as `headcal serve --robot sim
/// --config` builds it from `[model] urdf`: its chain, the limits and speed derived from the
/// URDF, 0.3 s settling, the 100 Hz IMU with the paper's noise, the 0.087° tick; the truth
/// drawn from `seed` within ±5°. `None` (after saying why) without the cached models.
pub struct UrdfHeadSim {
    head: headcal_core::urdf::UrdfHead,
    limits: headcal_core::JointLimits,
}

impl UrdfHeadSim {
    /// `robot`'s head (a folder of the models' `robots/`).
    pub fn new(robot: &str) -> Option<Self> {
        let dir = models_dir()?;
        let path = dir.join(ROBOTS).join(robot).join("model.urdf");
        let text = std::fs::read_to_string(&path).unwrap();
        let head = Urdf::parse(&text)
            .and_then(|u| u.head_chain(&ChainSpec::default()))
            .unwrap();
        let limits = head
            .calibration_limits(MARGIN_DEG.to_radians(), MAX_OFFSET_DEG.to_radians())
            .unwrap();
        Some(UrdfHeadSim { head, limits })
    }

    /// The simulated head of run `seed`: its own truth and noise stream.
    pub fn sim(&self, seed: u64) -> SimConfig {
        SimConfig {
            head: self.head.model,
            limits: self.limits,
            encoder_resolution: TICK,
            ..SimConfig::random(seed, MAX_OFFSET_DEG.to_radians())
        }
    }

    /// The hub over `sim`, described as the bridge describes this head.
    pub fn pair(&self, sim: SimConfig) -> Pair {
        let speed = self.head.speed_limit(10f64.to_radians());
        let mut description = sim_description(&self.head.robot, &sim, speed, 100.0);
        description.max_offset = MAX_OFFSET_DEG.to_radians();
        description.noise = headcal_core::NoiseModel::paper();
        Pair::with(
            Pair::default_config(),
            description,
            TimedHead::new(sim, HeadTiming::default()),
        )
    }
}

#[test]
fn designed_estimates_on_an_official_urdf_head_are_within_their_stated_sigma() {
    let Some(head) = UrdfHeadSim::new("iCubGenova04") else {
        return;
    };
    let runs = live_runs();
    let ratios: Ratios =
        crate::live_accuracy::measure(runs, |k| head.pair(head.sim(7000 + k as u64)));
    println!("urdf-accuracy (iCubGenova04): {ratios}");
    ratios.assert_honest(runs);
}
