//! Honest verdicts (issue 18, point 4): a bno055-class IMU with a 1° misalignment and a
//! 0.05 m/s² bias, calibrated with the paper's three offsets only, must not be called
//! converged; the verdict says the IMU needs the extended model.

// The servo head is a physics simulation at 1 ms steps: its suites run natively (in wasm its
// noise draws differ through libm, and the runs are long for a browser page).
#![cfg(not(target_arch = "wasm32"))]

use headcal_core::experiment::servo::{Driving, ServoCase, case_config, case_head, run_servo};
use headcal_core::extended::ErrorSources;
use headcal_core::presets::ImuPreset;
use headcal_core::servo::ServoPreset;
use headcal_core::{Method, Verdict};
#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

const STIFF: ServoCase = ServoCase {
    servo: ServoPreset::Stiff,
    sources: false,
};

fn misaligned(seed: u64) -> headcal_core::SimConfig {
    let d = 1f64.to_radians();
    headcal_core::SimConfig {
        sources: ErrorSources {
            mount: [d * 0.8, d * 0.6, 0.0],
            bias: [0.05, -0.05, 0.05],
            scale: [0.0; 3],
        },
        ..case_head(STIFF, seed)
    }
}

#[test]
fn offsets_only_on_a_misaligned_biased_bno055_is_a_misfit_that_says_it_needs_the_extended_model() {
    for method in [Method::BroydenSafe, Method::Designed] {
        for seed in 0..2 {
            let mut config = case_config(method, false, Driving::Gate);
            config.preset = Some(ImuPreset::Bno055);
            let o = run_servo(method, &config, misaligned(seed), STIFF.servo);
            let ratio = o.sigma_ratio.expect("an estimate");
            // The estimate is far off (what "converged" used to claim) ...
            assert!(ratio > 4.0, "{method} seed {seed}: {ratio:.1} sigma");
            // ... and the verdict says so, and why.
            let Verdict::Misfit {
                reason,
                fit_ratio,
                needs_extended,
            } = &o.report.verdict
            else {
                panic!("{method} seed {seed}: {:?}", o.report.verdict)
            };
            assert!(*needs_extended, "{fit_ratio}");
            assert!(reason.contains("needs the extended model"), "{reason}");
            assert!(reason.contains("cannot be trusted"), "{reason}");
        }
    }
}

#[test]
fn without_a_preset_a_fit_far_above_the_noise_is_a_misfit_and_a_correct_one_is_left_alone() {
    // No preset: only the fit can tell. The bias and misalignment show in the residuals of
    // designed's spread-out poses (chi-square far above what noise and ticks give) ...
    let config = case_config(Method::Designed, false, Driving::Gate);
    for seed in 0..2 {
        let o = run_servo(Method::Designed, &config, misaligned(seed), STIFF.servo);
        let Verdict::Misfit {
            fit_ratio,
            needs_extended,
            reason,
        } = &o.report.verdict
        else {
            panic!("seed {seed}: {:?}", o.report.verdict)
        };
        assert!(
            !needs_extended && *fit_ratio > 10.0,
            "{fit_ratio}: {reason}"
        );
        assert!(
            reason.contains("an error source the model lacks"),
            "{reason}"
        );
    }
    // ... and an IMU without error sources (the three offsets are the whole model) fits
    // within the noise and the 12-bit encoders' ticks, for either method.
    for method in [Method::BroydenSafe, Method::Designed] {
        let config = case_config(method, false, Driving::Gate);
        for seed in 0..2 {
            let o = run_servo(method, &config, case_head(STIFF, seed), STIFF.servo);
            assert!(
                !matches!(o.report.verdict, Verdict::Misfit { .. }),
                "{method} seed {seed}: {:?}",
                o.report.verdict
            );
        }
    }
}
