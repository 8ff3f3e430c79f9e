//! Issue 13, point 9: live estimates are as good as they say. Calibrations run through the
//! hub (the bridge's rules: moves at the speed limit, settling, samples at rest, the 100 Hz
//! IMU, the 0.087° encoder tick) on virtual time, against the simulated iCub head, each with
//! its own truth; the error of each estimate is compared with the sigma it reports.
//!
//! `HEADCAL_LIVE_RUNS=N cargo test -p headcal-hub --release --test hub live_accuracy -- --nocapture`
//! prints the figures for N runs (default 100).

use crate::pair::Pair;
use crate::pair::calibrate::calibrate_with;
use headcal_core::experiment::SigmaCheck;
use headcal_core::protocol::ServerMessage;
use headcal_core::{Method, MethodConfig};
use std::fmt;

/// RMS(error/sigma) within this range on every joint: the stated sigma is honest (the
/// spread of an RMS over 100 runs is about 1/sqrt(200) = 7%, so a true 1.0 stays well
/// inside).
pub const HONEST: std::ops::RangeInclusive<f64> = 0.8..=1.2;

/// The runs to measure: `HEADCAL_LIVE_RUNS`, default 100.
pub fn live_runs() -> usize {
    std::env::var("HEADCAL_LIVE_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100)
}

/// The figures of a number of designed runs (the core's [`SigmaCheck`]), with this suite's
/// verdict.
#[derive(Clone, Copy, Debug, Default)]
pub struct Ratios(pub SigmaCheck);

impl Ratios {
    /// RMS(error/sigma) per joint.
    pub fn ratio(&self) -> [f64; 3] {
        self.0.ratio()
    }

    /// Fails unless every joint's RMS(error/sigma) is within [`HONEST`].
    pub fn assert_honest(&self, runs: usize) {
        for (i, r) in self.ratio().iter().enumerate() {
            assert!(
                HONEST.contains(r),
                "joint {i}: RMS(error/sigma) {r:.2} over {runs} runs, outside [0.8, 1.2]: the stated sigma is {}",
                if *r > 1.0 { "too small" } else { "too large" }
            );
        }
    }
}

impl fmt::Display for Ratios {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} designed runs, 10 samples/pose: {}",
            self.0.runs(),
            self.0
        )
    }
}

/// Runs `runs` designed calibrations (10 samples per pose) as the bridge's client runs them
/// (`MethodConfig::for_robot`: the robot's description, the chain check first), the `k`-th
/// on the pair `make(k)` builds, and sums their errors against the sigma each reports.
pub fn measure(runs: usize, mut make: impl FnMut(usize) -> Pair) -> Ratios {
    let mut ratios = Ratios::default();
    for k in 0..runs {
        let mut p = make(k);
        let ServerMessage::Hello { robot, .. } = p.join(1, true) else {
            panic!("hello")
        };
        let config = MethodConfig::for_robot(&robot, 10);
        let report = calibrate_with(&mut p, 1, Method::Designed, config);
        let truth = p.robot.head().true_offsets();
        let (Some(found), Some(sigma)) = (report.offsets, report.sigma) else {
            panic!("run {k}: no estimate: {:?}", report.verdict)
        };
        ratios.0.add(found - truth, sigma);
    }
    ratios
}

#[test]
fn live_designed_estimates_are_within_their_stated_sigma() {
    let runs = live_runs();
    let ratios = measure(runs, |k| Pair::new(Pair::default_config(), 5000 + k as u64));
    println!("live-accuracy: {ratios}");
    ratios.assert_honest(runs);
}
