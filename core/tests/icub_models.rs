//! headcal's chain against the official iCub models (`icub-models` 3.2.0 on PyPI, CC-BY-SA
//! 4.0), which `scripts/setup.sh` fetches into a cache; nothing of them is committed here.
//!
//! For every model with a neck chain to a head IMU, headcal's [`HeadModel`] predicts the
//! IMU's orientation and up direction to 1e-9 of a plain forward kinematics of the URDF's
//! joint tree written below (its own XML walk, nalgebra's Euler angles and axis-angle
//! rotations: nothing of `headcal_core::urdf`), at random neck and torso angles. Every
//! model has the paper's form (within the 1.5708 of the older models), and every method
//! recovers the offsets of a simulated head built from an official URDF exactly without
//! noise, inside that URDF's own limits.
//!
//! Where the models are: `$HEADCAL_ICUB_MODELS`, else
//! `${XDG_CACHE_HOME:-$HOME/.cache}/headcal/icub-models-3.2.0`. Absent, the tests skip with
//! a message, unless `HEADCAL_E2E_REQUIRED=1` (CI), where they fail.
#![cfg(not(target_arch = "wasm32"))]

use headcal_core::rng::Rng;
use headcal_core::sim::{self, SimConfig, SimulatedHead};
use headcal_core::urdf::{ChainSpec, Urdf};
use headcal_core::{Calibration, HeadModel, ImuKind, Joints, Method, MethodConfig, NoiseModel};
use nalgebra::Vector3;
use std::collections::BTreeMap;

use headcal_testkit::icub::{PlainFk, ROBOTS, models, models_dir};

const NECK: [&str; 3] = ["neck_pitch", "neck_roll", "neck_yaw"];
const TORSO: [&str; 3] = ["torso_pitch", "torso_roll", "torso_yaw"];

#[test]
fn every_official_model_predicts_the_imu_as_its_own_kinematics_do() {
    let Some(dir) = models_dir() else { return };
    let all = models(&dir);
    assert_eq!(all.len(), 16, "icub-models 3.2.0 has 16 model.urdf");
    let mut rng = Rng::new(9);
    let mut checked = Vec::new();
    let mut overall: f64 = 0.0;
    for (name, text) in &all {
        let fk = PlainFk::new(text);
        if !NECK.iter().all(|j| fk.has_joint(j)) {
            // The hand and wrist models have no neck.
            assert!(
                Urdf::parse(text)
                    .unwrap()
                    .head_chain(&ChainSpec::default())
                    .is_err()
            );
            continue;
        }
        let urdf = Urdf::parse(text).unwrap_or_else(|e| panic!("{name}: {e}"));
        let head = urdf
            .head_chain(&ChainSpec::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let imu = if fk.has("head_imu_0") {
            "head_imu_0"
        } else {
            "imu_frame"
        };
        assert_eq!(head.imu_link, imu, "{name}");
        assert_eq!(head.model.paper_form(), Ok(()), "{name}");
        let mut worst: f64 = 0.0;
        for _ in 0..50 {
            let q = Joints::new(
                rng.uniform(-3.0, 3.0),
                rng.uniform(-3.0, 3.0),
                rng.uniform(-3.0, 3.0),
            );
            let angles: BTreeMap<&str, f64> = NECK.into_iter().zip(q.to_array()).collect();
            let r = fk.rotation(imu, &angles);
            let up = r.transpose() * Vector3::z();
            worst = worst.max((head.model.up_in_sensor(q) - up).norm());
            worst = worst.max((head.model.body_sensor_rotation(q) - r).norm());
        }
        assert!(worst < 1e-9, "{name}: {worst:e}");
        overall = overall.max(worst);
        // At torso angles given in the configuration.
        for _ in 0..10 {
            let torso = [0, 1, 2].map(|_| rng.uniform(-0.5, 0.5));
            let spec = ChainSpec {
                base_angles: TORSO.iter().map(|t| t.to_string()).zip(torso).collect(),
                ..ChainSpec::default()
            };
            let tilted = urdf.head_chain(&spec).unwrap();
            let q = Joints::new(
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
            );
            let mut angles: BTreeMap<&str, f64> = NECK.into_iter().zip(q.to_array()).collect();
            angles.extend(TORSO.into_iter().zip(torso));
            let up = fk.rotation(imu, &angles).transpose() * Vector3::z();
            let e = (tilted.model.up_in_sensor(q) - up).norm();
            assert!(e < 1e-9, "{name} at torso {torso:?}: {e:e}");
            overall = overall.max(e);
        }
        checked.push(name.clone());
    }
    assert_eq!(checked.len(), 14, "the whole iCubs: {checked:?}");
    eprintln!(
        "checked {} official models, largest difference from their kinematics {overall:.1e}: {checked:?}",
        checked.len()
    );
}

#[test]
fn no_official_model_is_the_papers_chain() {
    let Some(dir) = models_dir() else { return };
    for (name, text) in models(&dir) {
        let Ok(head) = Urdf::parse(&text)
            .unwrap()
            .head_chain(&ChainSpec::default())
        else {
            continue;
        };
        let paper = HeadModel::icub();
        let q = Joints::new(0.3, 0.0, 0.0);
        // Same up direction at zero would still not be the same chain: tilt moves it
        // differently (or the mount differs).
        let differ = (head.model.up_in_sensor(q) - paper.up_in_sensor(q)).norm();
        assert!(
            differ > 0.1,
            "{name}: the paper's chain predicts this model ({differ})"
        );
    }
}

fn recover_exactly(
    model: HeadModel,
    limits: headcal_core::JointLimits,
    name: &str,
    seed: u64,
    tolerance: f64,
) {
    let mut rng = Rng::new(seed);
    let mut worst: f64 = 0.0;
    for method in Method::ALL {
        for imu in [ImuKind::Orientation, ImuKind::Accelerometer] {
            let offsets = Joints::new(
                rng.uniform(-0.08, 0.08),
                rng.uniform(-0.08, 0.08),
                rng.uniform(-0.08, 0.08),
            );
            let sim_config = SimConfig {
                head: model,
                offsets,
                psi: rng.uniform(-3.0, 3.0),
                imu,
                noise: NoiseModel::none(),
                limits,
                ..SimConfig::default()
            };
            // The estimators assume a noise of 1e-5 per entry (none would make the final
            // check's threshold exactly zero); the simulated head has none.
            let assumed = NoiseModel {
                orientation_variance: 1e-10,
                accel_std: 1e-5 * 9.81,
                gravity: 9.81,
            };
            let config = MethodConfig {
                head: model,
                limits,
                imu,
                noise: assumed,
                ..MethodConfig::default()
            };
            let mut head = SimulatedHead::new(sim_config);
            let mut cal = Calibration::new(method, config);
            let mut outside = None;
            let report = sim::run_with(&mut cal, &mut head, &Default::default(), |e| {
                if let headcal_core::Event::Iteration(it) = e
                    && let Some(t) = it.next
                    && limits.check(t).is_err()
                {
                    outside = Some(t);
                }
            });
            assert_eq!(outside, None, "{name} {method}: a move outside the limits");
            let est = report
                .offsets
                .unwrap_or_else(|| panic!("{name} {method} {imu:?}: {:?}", report.verdict));
            // Exact for orthogonal chains; the models that write pi/2 as 1.5708 are
            // orthogonal to 4e-6, which the paper's 6-coefficient fit sees as model error.
            let err = (est - offsets).max_abs();
            worst = worst.max(err);
            assert!(
                err < tolerance,
                "{name} {method} {imu:?}: {est} vs {offsets}"
            );
            assert!(
                report.verdict.is_success(),
                "{name} {method}: {:?}",
                report.verdict
            );
        }
    }
    eprintln!("{name}: every method within {worst:.1e} rad of the true offsets");
}

#[test]
fn every_method_recovers_a_urdf_head_exactly_inside_its_limits() {
    let Some(dir) = models_dir() else { return };
    // Exact for the models that write pi/2 exactly; iCubGenova03 writes 1.5708, which makes
    // its chain orthogonal only to about 4e-6 rad: the paper's 6-coefficient fit sees that
    // as model error.
    for (i, (robot, tolerance)) in [
        ("iCubGazeboV2_5", 1e-9),
        ("iCubGazeboV2_7", 1e-9),
        ("iCubGenova03", 1e-4),
    ]
    .into_iter()
    .enumerate()
    {
        let text =
            std::fs::read_to_string(dir.join(ROBOTS).join(robot).join("model.urdf")).unwrap();
        let head = Urdf::parse(&text)
            .unwrap()
            .head_chain(&ChainSpec::default())
            .unwrap();
        let limits = head
            .calibration_limits(2f64.to_radians(), 5f64.to_radians())
            .unwrap();
        recover_exactly(head.model, limits, robot, 40 + i as u64, tolerance);
    }
}

/// Every method inside the iCub's range (the official v2.5 head, its limits shrunk by 7
/// degrees), 5 degrees of offsets, a MEMS accelerometer (0.015 m/s² per sample), 10 samples
/// per pose: every pose inside the limits; systematic, broyden-safe and designed converge
/// (their final check at 3.5 sigma may fail by chance: at most 1 run in 20 here), the
/// paper's unsafeguarded Broyden in most runs; tilt and swing within half a degree; pan too
/// for the model-based methods (the paper's eqs 29-31 take pan from the start pose, which a
/// 5-degree offset leaves nearly upright: their pan is off by degrees, as measured below).
#[test]
fn every_method_converges_inside_the_icubs_range_with_a_real_accelerometer() {
    let Some(dir) = models_dir() else { return };
    let text = std::fs::read_to_string(dir.join(ROBOTS).join("iCubGazeboV2_5/model.urdf")).unwrap();
    let head = Urdf::parse(&text)
        .unwrap()
        .head_chain(&ChainSpec::default())
        .unwrap();
    let limits = head
        .calibration_limits(2f64.to_radians(), 5f64.to_radians())
        .unwrap();
    let noise = NoiseModel {
        orientation_variance: 0.0034,
        accel_std: 0.015,
        gravity: 9.81,
    };
    let loose = headcal_core::JointLimits {
        min: limits.min - Joints::splat(1e-12),
        max: limits.max + Joints::splat(1e-12),
    };
    let runs = 20;
    let mut rng = Rng::new(77);
    for method in Method::ALL {
        let (mut converged, mut worst, mut worst_pan) = (0, 0.0f64, 0.0f64);
        for _ in 0..runs {
            let m = 5f64.to_radians();
            let offsets = Joints::new(rng.uniform(-m, m), rng.uniform(-m, m), rng.uniform(-m, m));
            let sim_config = SimConfig {
                head: head.model,
                offsets,
                psi: rng.uniform(-3.0, 3.0),
                imu: ImuKind::Accelerometer,
                noise,
                limits,
                seed: rng.next_u64(),
                ..SimConfig::default()
            };
            let config = MethodConfig {
                head: head.model,
                limits,
                imu: ImuKind::Accelerometer,
                noise,
                samples_per_pose: 10,
                ..MethodConfig::default()
            };
            let mut sim_head = SimulatedHead::new(sim_config);
            let report = sim::run(&mut Calibration::new(method, config), &mut sim_head);
            for p in &report.poses {
                assert!(loose.check(p.encoders).is_ok(), "{method}: {}", p.encoders);
            }
            if !report.verdict.is_success() {
                continue;
            }
            converged += 1;
            let err = report.offsets.unwrap() - offsets;
            worst = worst.max(err.tilt.abs()).max(err.swing.abs());
            worst_pan = worst_pan.max(err.pan.abs());
        }
        eprintln!(
            "{method}: {converged} of {runs} converged inside the iCub's range; worst error tilt/swing {:.3} deg, pan {:.3} deg",
            worst.to_degrees(),
            worst_pan.to_degrees()
        );
        let least = if method == Method::Broyden {
            15
        } else {
            runs - 1
        };
        assert!(converged >= least, "{method}: {converged} of {runs}");
        assert!(worst < 0.5f64.to_radians(), "{method}: {worst}");
        if matches!(method, Method::BroydenSafe | Method::Designed) {
            assert!(worst_pan < 0.5f64.to_radians(), "{method}: pan {worst_pan}");
        }
    }
}
