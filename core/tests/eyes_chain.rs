//! The eye chain against iKin's DH numbers, transcribed here a second time from
//! icub-main `src/libraries/iKin/src/iKinFwd.cpp` (commit 24c1a003, lines 2574-2682), and
//! its derivatives against finite differences.

use headcal_core::eyes::chain::{EyeChain, point_derivative};
use headcal_core::eyes::{Eye, HeadAngles, HeadVersion};
use nalgebra::{Matrix4, Vector3};

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

const H: f64 = std::f64::consts::FRAC_PI_2;

/// Rows `A, D, alpha, offset` of the right eye, version 2.x (lines 2595-2602).
const RIGHT_V2: [[f64; 4]; 8] = [
    [0.032, 0.0, H, 0.0],
    [0.0, -0.0055, H, -H],
    [0.0, -0.2233, -H, -H],
    [0.0095, 0.0, H, H],
    [0.0, 0.0, -H, -H],
    [-0.0509, 0.08205, -H, H],
    [0.0, 0.034, -H, 0.0],
    [0.0, 0.0, H, -H],
];

/// Rows of the left eye, version 1 (lines 2631-2638).
const LEFT_V1: [[f64; 4]; 8] = [
    [0.032, 0.0, H, 0.0],
    [0.0, -0.0055, H, -H],
    [0.00231, -0.1933, -H, -H],
    [0.033, 0.0, H, H],
    [0.0, 0.001, -H, -H],
    [-0.054, 0.0825, -H, H],
    [0.0, -0.034, -H, 0.0],
    [0.0, 0.0, H, -H],
];

/// Rows of the left eye, version 3 (lines 2672-2679); its `H0` differs (lines 2666-2671).
const LEFT_V3: [[f64; 4]; 8] = [
    [0.0725, 0.0, -H, 0.0],
    [0.0, 0.0, H, -H],
    [-0.00486151, -0.26377, -H, std::f64::consts::PI],
    [0.0095, 0.0, H, H],
    [0.0, 0.0, -H, -H],
    [-0.0509, 0.08205, -H, H],
    [0.0, -0.034, -H, 0.0],
    [0.0, 0.0, H, -H],
];

/// A plain product of DH matrices: rotz(θ) · transz(d) · transx(a) · rotx(α).
fn naive(rows: &[[f64; 4]; 8], h0: Matrix4<f64>, q: [f64; 8]) -> Matrix4<f64> {
    let mut h = h0;
    for (r, qi) in rows.iter().zip(q) {
        let t = qi + r[3];
        let rz = Matrix4::new(
            t.cos(),
            -t.sin(),
            0.0,
            0.0,
            t.sin(),
            t.cos(),
            0.0,
            0.0,
            0.0,
            0.0,
            1.0,
            0.0,
            0.0,
            0.0,
            0.0,
            1.0,
        );
        let tz = Matrix4::new_translation(&Vector3::new(0.0, 0.0, r[1]));
        let tx = Matrix4::new_translation(&Vector3::new(r[0], 0.0, 0.0));
        let rx = Matrix4::new_rotation(Vector3::x() * r[2]);
        h = h * rz * tz * tx * rx;
    }
    h
}

fn h0_v2() -> Matrix4<f64> {
    Matrix4::new(
        0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    )
}

fn h0_v3() -> Matrix4<f64> {
    Matrix4::new(
        0.0, 0.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    )
}

fn angles() -> HeadAngles {
    HeadAngles {
        neck: [0.2, -0.15, 0.3],
        tilt: -0.1,
        version: 0.25,
        vergence: 0.12,
    }
}

fn close(a: &Matrix4<f64>, b: &Matrix4<f64>) -> bool {
    (a - b).abs().max() < 1e-12
}

#[test]
fn the_chain_is_ikins_dh_product() {
    let q = angles();
    let cases = [
        (
            HeadVersion::V2,
            Eye::Right,
            RIGHT_V2,
            h0_v2(),
            q.version - q.vergence / 2.0,
        ),
        (
            HeadVersion::V1,
            Eye::Left,
            LEFT_V1,
            h0_v2(),
            q.version + q.vergence / 2.0,
        ),
        (
            HeadVersion::V3,
            Eye::Left,
            LEFT_V3,
            h0_v3(),
            q.version + q.vergence / 2.0,
        ),
    ];
    for (version, eye, rows, h0, pan) in cases {
        let chain = EyeChain::new(version, eye);
        let c = chain.camera(&q);
        let mut got = Matrix4::identity();
        got.fixed_view_mut::<3, 3>(0, 0).copy_from(&c.rotation);
        got.fixed_view_mut::<3, 1>(0, 3).copy_from(&c.translation);
        let want = naive(
            &rows,
            h0,
            [0.0, 0.0, 0.0, q.neck[0], q.neck[1], q.neck[2], q.tilt, pan],
        );
        assert!(close(&got, &want), "{version:?} {eye:?}\n{got}\n{want}");
    }
}

#[test]
fn the_version_parses_as_ikin_compares_it() {
    assert_eq!(HeadVersion::parse("1.0").unwrap(), HeadVersion::V1);
    assert_eq!(HeadVersion::parse("2.5").unwrap(), HeadVersion::V2);
    assert_eq!(HeadVersion::parse("2.8").unwrap(), HeadVersion::V2_8);
    assert_eq!(HeadVersion::parse("2.10").unwrap(), HeadVersion::V2_10);
    assert_eq!(HeadVersion::parse("2.1").unwrap(), HeadVersion::V2);
    assert_eq!(HeadVersion::parse("3.0").unwrap(), HeadVersion::V3);
    assert!(HeadVersion::parse("two").is_err());
}

#[test]
fn at_zero_the_eyes_look_forward_68_mm_apart() {
    // iCub root frame: x backward, y right, z up (the iCub's documented convention).
    for version in [
        HeadVersion::V1,
        HeadVersion::V2,
        HeadVersion::V2_10,
        HeadVersion::V3,
    ] {
        let q = HeadAngles::default();
        let l = EyeChain::new(version, Eye::Left).camera(&q);
        let r = EyeChain::new(version, Eye::Right).camera(&q);
        let baseline = r.translation - l.translation;
        assert!(
            (baseline - Vector3::new(0.0, 0.068, 0.0)).norm() < 1e-9,
            "{version:?} {baseline}"
        );
        for c in [l, r] {
            let optical = c.rotation.column(2).into_owned();
            let down = c.rotation.column(1).into_owned();
            assert!(
                (optical - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-9,
                "{version:?}"
            );
            assert!(
                (down - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9,
                "{version:?}"
            );
        }
    }
}

#[test]
fn vergence_turns_the_eyes_towards_each_other() {
    let q = HeadAngles {
        vergence: 0.2,
        ..HeadAngles::default()
    };
    let l = EyeChain::new(HeadVersion::V2, Eye::Left).camera(&q);
    let r = EyeChain::new(HeadVersion::V2, Eye::Right).camera(&q);
    // The left eye's optical axis turns right (+y), the right eye's left (-y).
    assert!(l.rotation[(1, 2)] > 0.09, "{}", l.rotation);
    assert!(r.rotation[(1, 2)] < -0.09, "{}", r.rotation);
}

#[test]
fn point_derivatives_match_finite_differences() {
    let p = Vector3::new(-0.6, 0.05, 0.4);
    for version in [HeadVersion::V1, HeadVersion::V2, HeadVersion::V3] {
        for eye in Eye::BOTH {
            let chain = EyeChain::new(version, eye);
            let q = angles();
            let k = chain.kinematics(&q);
            let at = |q: &HeadAngles| chain.camera(q).apply_inverse(&p);
            let h = 1e-6;
            let bump = |j: usize, s: f64| {
                let mut q = q;
                match j {
                    0..=2 => q.neck[j] += s,
                    3 => q.tilt += s,
                    _ => q.version += s, // pan moves with version one-for-one
                }
                q
            };
            for j in 0..5 {
                let fd = (at(&bump(j, h)) - at(&bump(j, -h))) / (2.0 * h);
                let an = point_derivative(&k.camera, &k.axes[j], &p);
                assert!(
                    (fd - an).norm() < 1e-7,
                    "{version:?} {eye:?} joint {j}: {fd} {an}"
                );
            }
        }
    }
}
