//! The stillness gate on the servo-level head (issue 18, point 2): a soft servo still rings
//! after "done"; sampling at a fixed 0.3 s biases the poses and the estimate, the gate does
//! not, and the robot-seconds it waits are reported.

// The servo head is a physics simulation at 1 ms steps: its suites run natively (in wasm its
// noise draws differ through libm, and the runs are long for a browser page).
#![cfg(not(target_arch = "wasm32"))]

use headcal_core::experiment::servo::{Driving, ServoCase, case_config, case_head, run_servo};
use headcal_core::procedure::StillnessConfig;
use headcal_core::servo::{ServoHead, ServoPreset, run_with};
use headcal_core::{Calibration, Method, Verdict};
#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

const SOFT: ServoCase = ServoCase {
    servo: ServoPreset::Soft,
    sources: false,
};

/// The largest |error| / sigma of a designed run on the soft head (paper model, no IMU error
/// sources: only the servo's motion can bias it).
fn designed_ratio(driving: Driving, seed: u64) -> (f64, f64) {
    let config = case_config(Method::Designed, false, driving);
    let o = run_servo(Method::Designed, &config, case_head(SOFT, seed), SOFT.servo);
    (o.sigma_ratio.expect("an estimate"), o.report.wait_seconds())
}

#[test]
fn on_the_soft_servo_the_gate_keeps_the_designed_estimate_within_3_sigma() {
    for seed in 0..3 {
        let (ratio, waited) = designed_ratio(Driving::Gate, seed);
        assert!(ratio < 3.0, "seed {seed}: {ratio:.2} sigma");
        assert!(waited > 0.0, "the gate waited (reported in robot-seconds)");
    }
}

#[test]
fn sampling_03_s_after_done_biases_broyden_safe_on_the_soft_servo_and_the_gate_does_not() {
    // broyden-safe's small secant steps ring the soft head the most (issue 18: 1.2° wrong).
    // Sigma from the IMU's noise alone (the encoders' tick left out of it), so the bias the
    // ringing leaves stands out against it.
    let ratio = |driving: Driving, seed: u64| {
        let mut config = case_config(Method::BroydenSafe, false, driving);
        config.encoder_tick = 0.0;
        run_servo(
            Method::BroydenSafe,
            &config,
            case_head(SOFT, seed),
            SOFT.servo,
        )
        .sigma_ratio
        .expect("an estimate")
    };
    let old: Vec<f64> = (0..3)
        .map(|s| ratio(Driving::FixedSettle(0.3), s))
        .collect();
    let gated: Vec<f64> = (0..3).map(|s| ratio(Driving::Gate, s)).collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(mean(&old) > 4.0, "the old way: {old:?}");
    assert!(
        mean(&gated) < 0.6 * mean(&old),
        "gated {gated:?} vs old {old:?}"
    );
}

#[test]
fn a_head_that_keeps_moving_fails_with_what_moved_before_a_result() {
    // The gate is told the gyroscope is 20 times quieter than it is: it never sees the head
    // as still, and says so.
    let mut config = case_config(Method::Designed, false, Driving::Gate);
    config.stillness = StillnessConfig {
        gyro_std: ServoPreset::Soft.params().gyro_std / 20.0,
        max_rate: 0.0,
        timeout_s: 2.0,
        ..StillnessConfig::on()
    };
    let mut head = ServoHead::new(case_head(SOFT, 1), SOFT.servo.params(), 100.0);
    let mut cal = Calibration::new(Method::Designed, config.clone());
    let report = run_with(&mut cal, &mut head, config.timing.speed, 0.0, |_| {});
    let Verdict::Failed { reason } = &report.verdict else {
        panic!("{:?}", report.verdict)
    };
    assert!(reason.contains("did not come to rest"), "{reason}");
    assert!(
        reason.contains("moving: the gyroscope's spread"),
        "{reason}"
    );
    assert!(reason.contains("still: the accelerometer"), "{reason}");
    assert!(report.offsets.is_none() && report.moves == 0, "{report:?}");
}

#[test]
fn on_the_stiff_servo_the_gate_costs_next_to_nothing() {
    let stiff = ServoCase {
        servo: ServoPreset::Stiff,
        sources: false,
    };
    let config = case_config(Method::Designed, false, Driving::Gate);
    let o = run_servo(Method::Designed, &config, case_head(stiff, 2), stiff.servo);
    let poses = o.report.poses.len() as f64;
    assert!(
        o.report.wait_seconds() < 0.05 * poses,
        "{}",
        o.report.wait_seconds()
    );
}

#[test]
fn on_the_soft_servo_a_correct_estimate_converges_though_the_head_sags_at_its_zero() {
    // Issue 18, point 3: the soft head sags 0.4-1° at the estimated zero; the final check
    // compares with the model at the encoders reached, not with upright.
    for seed in 0..3 {
        let config = case_config(Method::Designed, false, Driving::Gate);
        let o = run_servo(Method::Designed, &config, case_head(SOFT, seed), SOFT.servo);
        let ratio = o.sigma_ratio.expect("an estimate");
        assert!(ratio < 3.0, "seed {seed}: {ratio:.2}");
        assert!(o.converged(), "seed {seed}: {:?}", o.report.verdict);
    }
}
