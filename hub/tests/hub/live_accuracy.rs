//! Issue 13, point 9: live estimates are as good as they say. Calibrations run through the
//! hub (the bridge's rules: moves at the speed limit, settling, samples at rest, the 100 Hz
//! IMU, the 0.087° encoder tick) on virtual time, against the simulated iCub head, each with
//! its own truth; the error of each estimate is compared with the sigma it reports.
//!
//! `HEADCAL_LIVE_RUNS=N cargo test -p headcal-hub --release --test hub live_accuracy -- --nocapture`
//! prints the figures for N runs (default 100).

use crate::pair::Pair;
use crate::pair::calibrate::calibrate;
use headcal_core::protocol::ServerMessage;
use headcal_core::{Joints, Method};

#[test]
fn live_designed_estimates_are_within_their_stated_sigma() {
    let runs: usize = std::env::var("HEADCAL_LIVE_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100);
    let (mut z2, mut e2, mut s2) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    let mut worst = [0.0f64; 3];
    for k in 0..runs {
        let mut p = Pair::new(Pair::default_config(), 5000 + k as u64);
        let ServerMessage::Hello { robot, .. } = p.join(1, true) else {
            panic!("hello")
        };
        let report = calibrate(&mut p, 1, &robot, Method::Designed, 10);
        let truth = p.robot.head().true_offsets();
        let (Some(found), Some(sigma)) = (report.offsets, report.sigma) else {
            panic!("run {k}: no estimate: {:?}", report.verdict)
        };
        let err: Joints = found - truth;
        for i in 0..3 {
            let z = err.get(i) / sigma.get(i);
            z2[i] += z * z;
            e2[i] += err.get(i).powi(2);
            s2[i] += sigma.get(i).powi(2);
            worst[i] = worst[i].max(z.abs());
        }
    }
    let n = runs as f64;
    let deg = |v: f64| (v / n).sqrt().to_degrees();
    let ratio: Vec<f64> = z2.iter().map(|z| (z / n).sqrt()).collect();
    println!(
        "live-accuracy: {runs} designed runs, 10 samples/pose: RMS error {:.3}/{:.3}/{:.3} deg, RMS sigma {:.3}/{:.3}/{:.3} deg, RMS(error/sigma) {:.2}/{:.2}/{:.2}, worst |error|/sigma {:.1}/{:.1}/{:.1}",
        deg(e2[0]),
        deg(e2[1]),
        deg(e2[2]),
        deg(s2[0]),
        deg(s2[1]),
        deg(s2[2]),
        ratio[0],
        ratio[1],
        ratio[2],
        worst[0],
        worst[1],
        worst[2]
    );
    for (i, r) in ratio.iter().enumerate() {
        assert!(
            *r <= 1.2,
            "joint {i}: RMS(error/sigma) {r:.2} over {runs} runs: the stated sigma is too small"
        );
    }
}
