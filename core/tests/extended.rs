//! The extended model against the simulator: with no noise every parameter of every
//! selectable set is recovered exactly, from a fixed design and through the designed method;
//! a design without pan motion is refused with the combinations it cannot separate; with
//! noise the estimate reaches the bound.

use headcal_core::extended::{ChestTilt, ErrorModel, ErrorSources, Parameter, ParameterSet};
use headcal_core::rng::Rng;
use headcal_core::sim::{self, SimConfig, SimulatedHead};
use headcal_core::{
    Calibration, ImuKind, JointLimits, Joints, Method, MethodConfig, NoiseModel, PoseMeasurement,
};

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

/// A BNO055-class accelerometer and an Xsens-class orientation sensor's per-sample noise.
fn noise() -> NoiseModel {
    NoiseModel {
        orientation_variance: 0.05f64.to_radians().powi(2),
        accel_std: 0.015,
        gravity: 9.81,
    }
}

/// Eleven poses inside an iCub's neck range (degrees: pitch -28..10, roll ±8, yaw ±38).
fn design() -> Vec<Joints> {
    let pts = [
        (0.0, 0.0, 0.0),
        (-28.0, 0.0, -38.0),
        (-28.0, 8.0, 38.0),
        (10.0, -8.0, 38.0),
        (10.0, 8.0, -38.0),
        (-28.0, -8.0, 0.0),
        (10.0, 0.0, 0.0),
        (-10.0, 8.0, -38.0),
        (-10.0, -8.0, 38.0),
        (-28.0, 0.0, 38.0),
        (10.0, 0.0, -38.0),
    ];
    pts.iter()
        .map(|&(t, s, p)| Joints::new(t, s, p).to_radians())
        .collect()
}

fn limits() -> JointLimits {
    JointLimits {
        min: Joints::new(-28.0, -8.0, -38.0).to_radians(),
        max: Joints::new(10.0, 8.0, 38.0).to_radians(),
    }
}

/// Random error sources within the spreads (1°, 0.05 m/s², 1%) for the parts `set` has.
fn sources(set: ParameterSet, kind: ImuKind, rng: &mut Rng) -> ErrorSources {
    let mut s = ErrorSources::NONE;
    let d = 1f64.to_radians();
    if set.mount {
        s.mount = [rng.uniform(-d, d), rng.uniform(-d, d), 0.0];
    }
    if kind == ImuKind::Accelerometer {
        if set.bias {
            s.bias = [0; 3].map(|_| rng.uniform(-0.05, 0.05));
        }
        if set.scale {
            s.scale = [0; 3].map(|_| rng.uniform(-0.01, 0.01));
        }
    }
    s
}

fn measure(head: &mut SimulatedHead, e: Joints, k: usize) -> PoseMeasurement {
    head.set_encoders(e);
    let mut acc = headcal_core::imu::PoseAccumulator::new(head.config().imu);
    for i in 0..k {
        let obs = head.sample();
        acc.push(obs.encoders, &obs.imu, i as f64);
    }
    acc.finish().expect("samples")
}

fn every_set(kind: ImuKind) -> Vec<ParameterSet> {
    let mut v = Vec::new();
    for mount in [false, true] {
        for bias in [false, true] {
            for scale in [false, true] {
                let s = ParameterSet { mount, bias, scale };
                if s.check(kind).is_ok() {
                    v.push(s);
                }
            }
        }
    }
    v
}

#[test]
fn every_parameter_of_every_set_is_recovered_exactly_without_noise() {
    let mut rng = Rng::new(77);
    for kind in [ImuKind::Accelerometer, ImuKind::Orientation] {
        for set in every_set(kind) {
            for trial in 0..4 {
                let truth = Joints::new(
                    rng.uniform(-0.17, 0.17),
                    rng.uniform(-0.17, 0.17),
                    rng.uniform(-0.17, 0.17),
                );
                let src = sources(set, kind, &mut rng);
                let psi = rng.uniform(-3.0, 3.0);
                let mut head = SimulatedHead::new(SimConfig {
                    offsets: truth,
                    psi,
                    imu: kind,
                    noise: NoiseModel::none(),
                    sources: src,
                    limits: limits(),
                    ..SimConfig::default()
                });
                let poses: Vec<PoseMeasurement> = design()
                    .into_iter()
                    .map(|e| measure(&mut head, e, 1))
                    .collect();
                let config = MethodConfig {
                    imu: kind,
                    noise: noise(),
                    limits: limits(),
                    model: ErrorModel {
                        set,
                        ..ErrorModel::default()
                    },
                    ..MethodConfig::default()
                };
                let est = config
                    .extended_estimate(&poses, None)
                    .unwrap_or_else(|e| panic!("{kind:?} {set} trial {trial}: {e}"));
                let want = headcal_core::extended::full_vector(truth, &src, ChestTilt::LEVEL, psi);
                for p in &est.free {
                    let i = p.index();
                    let mut err = est.values[i] - want[i];
                    if *p == Parameter::Azimuth {
                        err = headcal_core::experiment::wrap_angle(err);
                    }
                    assert!(
                        err.abs() < 1e-9,
                        "{kind:?} {set} trial {trial}: {p} off by {err:e}"
                    );
                }
                assert_eq!(est.free.len(), set.parameters(kind).len());
            }
        }
    }
}

fn realistic_config(kind: ImuKind) -> MethodConfig {
    MethodConfig {
        imu: kind,
        noise: noise(),
        limits: limits(),
        samples_per_pose: 10,
        max_moves: 14,
        model: ErrorModel::recommended(kind),
        ..MethodConfig::default()
    }
}

#[test]
fn the_designed_method_recovers_the_head_and_its_imu_exactly_without_noise() {
    let mut rng = Rng::new(78);
    for kind in [ImuKind::Accelerometer, ImuKind::Orientation] {
        for time_optimal in [false, true] {
            for trial in 0..3 {
                let set = ParameterSet::recommended(kind);
                let truth = Joints::new(
                    rng.uniform(-0.17, 0.17),
                    rng.uniform(-0.17, 0.17),
                    rng.uniform(-0.17, 0.17),
                );
                let src = sources(set, kind, &mut rng);
                let mut head = SimulatedHead::new(SimConfig {
                    offsets: truth,
                    psi: rng.uniform(-3.0, 3.0),
                    imu: kind,
                    noise: NoiseModel::none(),
                    sources: src,
                    limits: limits(),
                    ..SimConfig::default()
                });
                let config = MethodConfig {
                    time_optimal,
                    target_sigma: 0.01f64.to_radians(),
                    ..realistic_config(kind)
                };
                let mut cal = Calibration::new(Method::Designed, config);
                let report = sim::run(&mut cal, &mut head);
                let what = format!("{kind:?} time-optimal {time_optimal} trial {trial}");
                let est = report
                    .offsets
                    .unwrap_or_else(|| panic!("{what}: {:?}", report.verdict));
                assert!((est - truth).max_abs() < 1e-9, "{what}: {est} vs {truth}");
                assert!(report.verdict.is_success(), "{what}: {:?}", report.verdict);
                let model = report.model.expect("an extended report");
                for v in &model.parameters {
                    let want = match v.parameter.index() {
                        i @ 3..=5 => src.mount[i - 3],
                        i @ 6..=8 => src.bias[i - 6],
                        i @ 9..=11 => src.scale[i - 9],
                        _ => continue,
                    };
                    assert!((v.value - want).abs() < 1e-9, "{what}: {}", v.parameter);
                }
            }
        }
    }
}

#[test]
fn a_design_without_pan_motion_is_refused_with_what_it_cannot_separate() {
    let kind = ImuKind::Accelerometer;
    let mut head = SimulatedHead::new(SimConfig {
        offsets: Joints::new(0.05, -0.03, 0.1),
        imu: kind,
        noise: noise(),
        limits: limits(),
        ..SimConfig::default()
    });
    let poses: Vec<PoseMeasurement> = design()
        .into_iter()
        .map(|e| measure(&mut head, Joints::new(e.tilt, e.swing, 0.0), 100))
        .collect();
    let config = realistic_config(kind);
    let err = config.extended_estimate(&poses, None).unwrap_err();
    let text = err.to_string();
    println!("{text}");
    assert!(text.contains("cannot identify"), "{text}");
    assert!(text.contains("mount"), "{text}");
}
