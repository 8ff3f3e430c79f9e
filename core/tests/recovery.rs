//! With no noise, every method recovers random offsets within ±30 degrees.

use headcal_core::sim::{self, SimConfig, SimulatedHead};
use headcal_core::{Calibration, Method, MethodConfig, NoiseModel};

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

#[test]
fn every_method_recovers_offsets_exactly_without_noise() {
    for method in Method::ALL {
        for seed in 0..20 {
            let sim_config = SimConfig {
                noise: NoiseModel::none(),
                ..SimConfig::random(seed, 30f64.to_radians())
            };
            let truth = sim_config.offsets;
            let config = MethodConfig {
                noise: NoiseModel::paper(),
                ..MethodConfig::default()
            };
            let mut head = SimulatedHead::new(sim_config);
            let mut cal = Calibration::new(method, config);
            let report = sim::run(&mut cal, &mut head);
            let est = report.offsets.unwrap_or_else(|| {
                panic!("{method} seed {seed}: no estimate: {:?}", report.verdict)
            });
            let err = (est - truth).max_abs();
            println!(
                "{method} seed {seed}: err {err:.2e} moves {} verdict {:?}",
                report.moves, report.verdict
            );
            assert!(
                err < 1e-9,
                "{method} seed {seed}: error {err:e}, truth {truth}, estimate {est}"
            );
            assert!(
                report.verdict.is_success(),
                "{method} seed {seed}: {:?}",
                report.verdict
            );
        }
    }
}
