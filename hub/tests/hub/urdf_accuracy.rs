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

#[test]
fn designed_estimates_on_an_official_urdf_head_are_within_their_stated_sigma() {
    let Some(dir) = models_dir() else { return };
    let path = dir.join(ROBOTS).join("iCubGenova04/model.urdf");
    let text = std::fs::read_to_string(&path).unwrap();
    let head = Urdf::parse(&text)
        .and_then(|u| u.head_chain(&ChainSpec::default()))
        .unwrap();
    let limits = head
        .calibration_limits(MARGIN_DEG.to_radians(), MAX_OFFSET_DEG.to_radians())
        .unwrap();
    let speed = head.speed_limit(10f64.to_radians());
    let runs = live_runs();
    let ratios: Ratios = crate::live_accuracy::measure(runs, |k| {
        let sim = SimConfig {
            head: head.model,
            limits,
            encoder_resolution: TICK,
            ..SimConfig::random(7000 + k as u64, MAX_OFFSET_DEG.to_radians())
        };
        let mut description = sim_description("iCubGenova04 head", &sim, speed, 100.0);
        description.max_offset = MAX_OFFSET_DEG.to_radians();
        Pair::with(
            Pair::default_config(),
            description,
            TimedHead::new(sim, HeadTiming::default()),
        )
    });
    println!("urdf-accuracy (iCubGenova04): {ratios}");
    ratios.assert_honest(runs);
}
