//! The final check compares against the model at the encoders reached (issue 18, point 3).

use super::*;
use crate::presets::ImuPreset;
use crate::{ImuReading, SimConfig, SimulatedHead};
#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

fn config() -> MethodConfig {
    let spec = ImuPreset::Bno055.spec();
    MethodConfig {
        imu: spec.kind,
        noise: spec.noise,
        samples_per_pose: 100,
        ..MethodConfig::default()
    }
}

/// The noiseless mean of K samples at encoders `e` on a head with offsets `truth`.
fn pose(truth: Joints, e: Joints, k: usize) -> PoseMeasurement {
    let spec = ImuPreset::Bno055.spec();
    let mut head = SimulatedHead::new(SimConfig {
        offsets: truth,
        imu: spec.kind,
        noise: crate::NoiseModel::none(),
        ..SimConfig::default()
    });
    head.set_encoders(e);
    let reading: ImuReading = head.ideal_reading();
    PoseMeasurement {
        samples: k,
        ..PoseMeasurement::new(e, &reading, 1.0)
    }
}

#[test]
fn a_sagging_head_does_not_fail_a_correct_estimate_and_a_wrong_one_still_fails() {
    let c = config();
    let sigma = Some(Joints::splat(0.01f64.to_radians()));
    for (i, sag_deg) in [0.3f64, 0.35, 0.4, -0.4].into_iter().enumerate() {
        let truth = Joints::new(0.1, -0.05 * i as f64, 0.2);
        // Commanded the estimated zero -truth; the head sagged on tilt and swing.
        let sag = Joints::new(sag_deg, -0.5 * sag_deg, 0.0).to_radians();
        let m = pose(truth, -truth + sag, 100);
        let v = verify_verdict(&c, &m, Some(truth), sigma, "test");
        assert!(v.is_success(), "{sag_deg}°: {v:?}");
        assert!(
            v.reason().contains("compared with the model there"),
            "{v:?}"
        );
        // Upright is not the prediction there: the old check (no offsets) fails it.
        assert!(!verify_verdict(&c, &m, None, sigma, "test").is_success());
        // An estimate 0.1° off on tilt is still caught.
        let wrong = truth + Joints::new(0.1f64.to_radians(), 0.0, 0.0);
        let v = verify_verdict(&c, &m, Some(wrong), sigma, "test");
        assert!(!v.is_success(), "{sag_deg}°: {v:?}");
    }
}
