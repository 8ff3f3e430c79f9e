//! Property tests (native only: proptest needs OS randomness): Jacobians equal finite
//! differences for any chain (the paper's model and the extended one, every parameter),
//! rotations stay rotations, every method recovers any offsets within ±30 degrees exactly
//! without noise, and bad inputs always get their error.
#![cfg(not(target_arch = "wasm32"))]

use headcal_core::kinematics::{paper_r31_r32, rot};
use headcal_core::sim::{self, SimConfig, SimulatedHead};
use headcal_core::{
    Axis, Calibration, HeadModel, ImuKind, ImuReading, JointAxis, Joints, Method, MethodConfig,
    NoiseModel, Validation,
};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

fn angle(half: f64) -> impl Strategy<Value = f64> {
    -half..half
}

fn joints(half: f64) -> impl Strategy<Value = Joints> {
    (angle(half), angle(half), angle(half)).prop_map(|(a, b, c)| Joints::new(a, b, c))
}

fn principal_chain() -> impl Strategy<Value = HeadModel> {
    let axes = prop_oneof![
        Just([Axis::Y, Axis::X, Axis::Z]),
        Just([Axis::X, Axis::Y, Axis::Z]),
        Just([Axis::Z, Axis::Y, Axis::X]),
        Just([Axis::Y, Axis::Z, Axis::X]),
    ];
    (axes, angle(3.1), angle(1.5), angle(3.1)).prop_map(|(axes, a, b, c)| {
        HeadModel::new(axes, rot(Axis::Z, a) * rot(Axis::Y, b) * rot(Axis::X, c))
    })
}

/// Any chain a URDF can give: axes in any direction (not parallel to their neighbour), any
/// mount, any base orientation.
fn general_chain() -> impl Strategy<Value = HeadModel> {
    let axis = prop::array::uniform3(-1.0f64..1.0)
        .prop_filter("a direction", |v| Vector3::from(*v).norm() > 0.1)
        .prop_map(|v| JointAxis::new(Vector3::from(v)).unwrap());
    (
        [axis.clone(), axis.clone(), axis],
        prop::array::uniform3(-3.1f64..3.1),
        prop::array::uniform3(-3.1f64..3.1),
    )
        .prop_map(|(axes, m, b)| {
            HeadModel::new(
                axes,
                rot(Axis::Z, m[0]) * rot(Axis::Y, m[1]) * rot(Axis::X, m[2]),
            )
            .with_base(rot(Axis::X, b[0]) * rot(Axis::Y, b[1]) * rot(Axis::Z, b[2]))
        })
        .prop_filter("consecutive axes not parallel", HeadModel::is_valid)
}

fn chain() -> impl Strategy<Value = HeadModel> {
    prop_oneof![principal_chain(), general_chain()]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn jacobians_equal_central_differences(model in chain(), q in joints(1.4)) {
        let h = 1e-6;
        let (_, jac) = model.up_in_sensor_with_jacobian(q);
        let (_, rj) = model.upright_residual_with_jacobian(q);
        let (_, dm) = model.body_sensor_rotation_with_jacobian(q);
        for j in 0..3 {
            let mut a = q.to_array();
            let mut b = q.to_array();
            a[j] += h;
            b[j] -= h;
            let (qa, qb) = (Joints::from_array(a), Joints::from_array(b));
            let fd = (model.up_in_sensor(qa) - model.up_in_sensor(qb)) / (2.0 * h);
            prop_assert!((fd - jac.column(j)).norm() < 1e-7);
            let fdm = (model.body_sensor_rotation(qa) - model.body_sensor_rotation(qb)) / (2.0 * h);
            prop_assert!((fdm - dm[j]).norm() < 1e-7);
            if j < 2 {
                let ra = model.upright_residual(&model.up_in_sensor(qa));
                let rb = model.upright_residual(&model.up_in_sensor(qb));
                for k in 0..2 {
                    prop_assert!(((ra[k] - rb[k]) / (2.0 * h) - rj[k][j]).abs() < 1e-7);
                }
            }
        }
    }

    #[test]
    fn sensor_rotations_stay_rotations(model in chain(), q in joints(3.1), psi in angle(3.1)) {
        let g = model.sensor_rotation(q, psi);
        prop_assert!((g.transpose() * g - Matrix3::identity()).norm() < 1e-12);
        prop_assert!((g.determinant() - 1.0).abs() < 1e-12);
        prop_assert!((model.up_in_sensor(q) - g.row(2).transpose()).norm() < 1e-12);
    }

    #[test]
    fn equations_5_and_6_are_row_3(q in joints(3.1), psi in angle(3.1)) {
        let g = HeadModel::icub().sensor_rotation(q, psi);
        let (r31, r32) = paper_r31_r32(q);
        prop_assert!((g[(2, 0)] - r31).abs() < 1e-12 && (g[(2, 1)] - r32).abs() < 1e-12);
    }

    #[test]
    fn bad_readings_always_get_an_error(
        m in prop::array::uniform9(-5.0f64..5.0),
        poison in 0usize..9,
        kind in 0u8..3,
    ) {
        let v = Validation::default();
        let mut matrix = [[0.0; 3]; 3];
        for (i, x) in m.iter().enumerate() {
            matrix[i / 3][i % 3] = *x;
        }
        match kind {
            0 => {
                matrix[poison / 3][poison % 3] = f64::NAN;
                let r = ImuReading::Orientation { matrix };
                prop_assert!(v.check(&r).is_err());
            }
            1 => {
                let r = ImuReading::Orientation { matrix };
                let mm = Matrix3::from_fn(|r, c| matrix[r][c]);
                let far = (mm.transpose() * mm - Matrix3::identity()).norm() > 0.9
                    || !(0.4..=1.6).contains(&mm.determinant());
                prop_assert_eq!(v.check(&r).is_err(), far);
            }
            _ => {
                let force = [m[0], m[1], m[2] * 0.1];
                let norm = (force[0].powi(2) + force[1].powi(2) + force[2].powi(2)).sqrt();
                let r = ImuReading::SpecificForce { force };
                prop_assert_eq!(v.check(&r).is_ok(), (7.0..=12.5).contains(&norm));
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn extended_jacobians_equal_central_differences_for_every_parameter(
        model in chain(),
        e in joints(1.2),
        offsets in joints(0.6),
        small in prop::array::uniform8(-0.1f64..0.1),
        bias in prop::array::uniform3(-0.3f64..0.3),
        psi in angle(3.1),
        accelerometer in any::<bool>(),
    ) {
        use headcal_core::extended::{ChestTilt, ErrorSources, ExtendedModel, PARAMETERS, full_vector};
        let kind = if accelerometer { ImuKind::Accelerometer } else { ImuKind::Orientation };
        let m = ExtendedModel::new(model, kind, &NoiseModel::paper());
        let sources = ErrorSources {
            mount: [small[0], small[1], small[2]],
            bias,
            scale: [small[3] * 0.3, small[4] * 0.3, small[5] * 0.3],
        };
        let chest = ChestTilt { pitch: small[6], roll: small[7] };
        let x = full_vector(offsets, &sources, chest, psi);
        let (value, j) = m.predict_with_jacobian(&x, e);
        prop_assert!((value - m.predict(&x, e)).norm() < 1e-12);
        let h = 1e-6;
        for c in 0..PARAMETERS {
            let (mut a, mut b) = (x, x);
            a[c] += h;
            b[c] -= h;
            let fd = (m.predict(&a, e) - m.predict(&b, e)) / (2.0 * h);
            prop_assert!(
                (fd - j.column(c)).norm() < 1e-6 * (1.0 + j.column(c).norm()),
                "{:?} slot {}: {} vs {}", kind, c, fd, j.column(c)
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn every_method_recovers_any_offsets_within_30_degrees(
        offsets in joints(30f64.to_radians()),
        psi in angle(3.1),
        accelerometer in any::<bool>(),
    ) {
        let imu = if accelerometer { ImuKind::Accelerometer } else { ImuKind::Orientation };
        for method in Method::ALL {
            let sim_config = SimConfig { offsets, psi, imu, noise: NoiseModel::none(), ..SimConfig::default() };
            let config = MethodConfig { imu, ..MethodConfig::default() };
            let mut head = SimulatedHead::new(sim_config);
            let mut cal = Calibration::new(method, config);
            let report = sim::run(&mut cal, &mut head);
            let est = report.offsets.expect("an estimate");
            prop_assert!((est - offsets).max_abs() < 1e-9, "{} {:?}: {} vs {}", method, imu, est, offsets);
            prop_assert!(report.verdict.is_success());
        }
    }
}
