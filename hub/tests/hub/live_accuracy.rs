//! Issue 13, point 9: live estimates are as good as they say. Calibrations run through the
//! hub (the bridge's rules: moves at the speed limit, settling, samples at rest, the 100 Hz
//! IMU, the 0.087° encoder tick) on virtual time, against the simulated iCub head, each with
//! its own truth; the error of each estimate is compared with the sigma it reports.
//!
//! `HEADCAL_LIVE_RUNS=N cargo test -p headcal-hub --release --test hub live_accuracy -- --nocapture`
//! prints the figures for N runs (default 100).

use crate::pair::Pair;
use crate::pair::calibrate::calibrate_with;
use headcal_core::protocol::ServerMessage;
use headcal_core::{Joints, Method, MethodConfig};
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

/// The figures of a number of runs, per joint.
#[derive(Clone, Copy, Debug, Default)]
pub struct Ratios {
    runs: usize,
    z2: [f64; 3],
    e2: [f64; 3],
    s2: [f64; 3],
    worst: [f64; 3],
}

impl Ratios {
    fn add(&mut self, err: Joints, sigma: Joints) {
        for i in 0..3 {
            let z = err.get(i) / sigma.get(i);
            self.z2[i] += z * z;
            self.e2[i] += err.get(i).powi(2);
            self.s2[i] += sigma.get(i).powi(2);
            self.worst[i] = self.worst[i].max(z.abs());
        }
        self.runs += 1;
    }

    /// RMS(error/sigma) per joint.
    pub fn ratio(&self) -> [f64; 3] {
        self.z2.map(|z| (z / self.runs.max(1) as f64).sqrt())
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
        let n = self.runs.max(1) as f64;
        let deg = |v: [f64; 3]| v.map(|x| (x / n).sqrt().to_degrees());
        let (e, s, r, w) = (deg(self.e2), deg(self.s2), self.ratio(), self.worst);
        let se = r.map(|r| r / (2.0 * n).sqrt());
        write!(
            f,
            "{} designed runs, 10 samples/pose: RMS error {:.3}/{:.3}/{:.3} deg, RMS sigma {:.3}/{:.3}/{:.3} deg, RMS(error/sigma) {:.2}/{:.2}/{:.2} (± {:.2}/{:.2}/{:.2}), worst |error|/sigma {:.1}/{:.1}/{:.1}",
            self.runs,
            e[0],
            e[1],
            e[2],
            s[0],
            s[1],
            s[2],
            r[0],
            r[1],
            r[2],
            se[0],
            se[1],
            se[2],
            w[0],
            w[1],
            w[2]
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
        ratios.add(found - truth, sigma);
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
