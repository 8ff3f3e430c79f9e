//! broyden-safe on a real robot's IMU (issue 18, point 5): with the automatic (extended)
//! model its secant steps drive the head toward upright and the extended fit over the same
//! samples gives the zero and its sigma; a refusal comes before anything moves.

// The servo head is a physics simulation at 1 ms steps: its suites run natively (in wasm its
// noise draws differ through libm, and the runs are long for a browser page).
#![cfg(not(target_arch = "wasm32"))]

use headcal_core::experiment::servo::{Driving, ServoCase, case_config, case_head, run_servo};
use headcal_core::extended::ErrorSources;
use headcal_core::presets::ImuPreset;
use headcal_core::procedure::ChainCheckConfig;
use headcal_core::servo::ServoPreset;
use headcal_core::{Calibration, Method, Verdict};
#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

fn misaligned(case: ServoCase, seed: u64) -> headcal_core::SimConfig {
    let d = 1f64.to_radians();
    headcal_core::SimConfig {
        sources: ErrorSources {
            mount: [d * 0.8, d * 0.6, 0.0],
            bias: [0.05, -0.05, 0.05],
            scale: [0.0; 3],
        },
        ..case_head(case, seed)
    }
}

#[test]
fn broyden_safe_with_the_automatic_model_finds_the_zero_of_a_misaligned_biased_bno055() {
    for servo in ServoPreset::ALL {
        let case = ServoCase {
            servo,
            sources: true,
        };
        for seed in 0..2 {
            let mut config = case_config(Method::BroydenSafe, true, Driving::Gate);
            config.preset = Some(ImuPreset::Bno055);
            assert!(!config.model.is_paper());
            let o = run_servo(Method::BroydenSafe, &config, misaligned(case, seed), servo);
            let ratio = o.sigma_ratio.expect("an estimate and its sigma");
            eprintln!(
                "{servo} seed {seed}: {ratio:.2} sigma, {:.1} s, {} moves: {:?}",
                o.report.robot_seconds, o.report.moves, o.report.verdict
            );
            // Issue 18's bar for a single run: never "converged" beyond 4 sigma (3 sigma in
            // 99% of runs is the statistics' job, docs/benchmarks.md).
            assert!(ratio < 4.0, "{servo} seed {seed}: {ratio:.2} sigma");
            assert!(o.report.model.is_some(), "the extended model's report");
            // The loop's words say what it did on the extended model: it steers toward the
            // IMU's upright and the extended fit gives the offsets; it blames nothing.
            let said = format!("{:?}", o.report.verdict);
            assert!(
                !said.contains("Jacobian does not match"),
                "{servo} seed {seed}: {said}"
            );
            assert!(said.contains("extended fit"), "{servo} seed {seed}: {said}");
            assert!(
                !matches!(
                    o.report.verdict,
                    Verdict::Misfit { .. } | Verdict::Failed { .. }
                ),
                "{:?}",
                o.report.verdict
            );
        }
    }
}

#[test]
fn a_method_that_cannot_fit_the_model_is_refused_before_anything_moves() {
    let mut config = case_config(Method::Broyden, true, Driving::Gate);
    config.chain_check = ChainCheckConfig {
        enabled: true,
        ..ChainCheckConfig::default()
    };
    let mut cal = Calibration::new(Method::Broyden, config);
    // Not one command: no sample, no chain-check probe, no move.
    assert_eq!(cal.poll_command(), None);
    assert!(cal.is_finished());
    let report = cal.report().expect("a report");
    assert_eq!(report.moves, 0);
    let Verdict::Failed { reason } = &report.verdict else {
        panic!("{:?}", report.verdict)
    };
    assert!(
        reason.starts_with("refused: broyden fits the paper's three offsets only"),
        "{reason}"
    );
}
