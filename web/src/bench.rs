//! The core's step time, the same workload natively and in wasm: `n` designed-pose
//! calibrations on the simulated head (10 samples per pose). Callers time it.

use headcal_core::sim::{self, SimConfig, SimulatedHead};
use headcal_core::{Calibration, Method, MethodConfig};

/// Runs the workload; returns the iterations (poses) processed.
pub fn calibrations(n: usize) -> usize {
    let mut its = 0;
    for seed in 0..n as u64 {
        let sim = SimConfig::random(seed + 1, 30f64.to_radians());
        let config = MethodConfig {
            samples_per_pose: 10,
            limits: sim.limits,
            ..MethodConfig::default()
        };
        let mut head = SimulatedHead::new(sim);
        let mut c = Calibration::new(Method::Designed, config);
        its += sim::run(&mut c, &mut head).iterations;
    }
    its
}
