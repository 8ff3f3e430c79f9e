//! The pan offset once tilt and swing are known: the paper's eqs 29-31 from one pose, and the
//! weighted least-squares version over every pose that Section III-C suggests.

use crate::kinematics::skew;
use crate::{HeadModel, Joints};
use nalgebra::{Matrix2, Vector2, Vector3};

/// The paper's eqs 29-31, literally: pan from `(r31, r32)` of `GRS` at the start pose, for
/// the default chain, given the tilt and swing offsets. `None` when `a = sin(tilt)` is zero
/// (pan is then unobservable from this pose).
pub fn paper_pan(tilt0: f64, swing0: f64, r31: f64, r32: f64) -> Option<f64> {
    let a = tilt0.sin();
    let b = -tilt0.cos() * swing0.sin();
    if a.abs() < 1e-12 || !(a * a + b * b).is_finite() {
        return None;
    }
    let sp = (b * r31 - a * r32) / (a * a + b * b);
    let cp = (r31 - b * sp) / a;
    Some(sp.atan2(cp))
}

/// Weighted least squares for `(cos p0, sin p0)` over poses `(encoders, up, weight)`, for any
/// chain: the up direction is affine in `(cos, sin)` of the last joint's true angle. With one
/// pose of the default chain at zero encoders it equals [`paper_pan`].
pub fn pan_least_squares(
    head: &HeadModel,
    tilt0: f64,
    swing0: f64,
    poses: &[(Joints, Vector3<f64>, f64)],
) -> Option<f64> {
    let axis = head.axes[2].unit();
    let mount_t = head.mount_matrix().transpose();
    let mut ata = Matrix2::zeros();
    let mut atb = Vector2::zeros();
    for (e, up, w) in poses {
        let q12 = Joints::new(e.tilt + tilt0, e.swing + swing0, 0.0);
        // u: up in the frame before the last joint; up_sensor = M^T R3(p)^T u.
        let u = head.head_rotation(q12).transpose() * Vector3::z();
        let par = axis * axis.dot(&u);
        let perp = u - par;
        let cross = skew(&axis) * u;
        // R3(p)^T u = par + cos p * perp - sin p * cross, with p = p0 + e_pan.
        let (se, ce) = e.pan.sin_cos();
        let x = mount_t * (perp * ce - cross * se); // coefficient of cos p0
        let y = mount_t * (-perp * se - cross * ce); // coefficient of sin p0
        let b = up - mount_t * par;
        let a = nalgebra::Matrix3x2::from_columns(&[x, y]);
        ata += a.transpose() * a * *w;
        atb += a.transpose() * b * *w;
    }
    let sol = ata.try_inverse()? * atb;
    (sol.norm() > 1e-12 && sol.iter().all(|v| v.is_finite())).then(|| sol.y.atan2(sol.x))
}

/// The pan offset's 1-sigma (radians) from poses `(encoders, weight)` with tilt and swing
/// known, `weight` being samples / per-sample entry variance: one over the square root of
/// the information `sum weight * |d up / d pan|^2`. Only the part of the up direction off the
/// pan axis turns with pan, so a head that is upright at every pose (up along the pan axis)
/// gives no information: the result is then infinite. A lower bound on a real estimate's
/// sigma (tilt and swing are not exactly known).
pub fn pan_sigma(head: &HeadModel, tilt0: f64, swing0: f64, poses: &[(Joints, f64)]) -> f64 {
    let axis = head.axes[2].unit();
    let info: f64 = poses
        .iter()
        .map(|(e, w)| {
            let q12 = Joints::new(e.tilt + tilt0, e.swing + swing0, 0.0);
            let u = head.head_rotation(q12).transpose() * Vector3::z();
            let perp = u - axis * axis.dot(&u);
            w * perp.norm_squared()
        })
        .sum();
    if info > 0.0 && info.is_finite() {
        1.0 / info.sqrt()
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::paper_r31_r32;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    #[test]
    fn least_squares_pan_equals_the_paper_on_one_pose_and_recovers_truth() {
        let head = HeadModel::icub();
        let truth = Joints::new(0.4, -0.3, 0.45);
        let (r31, r32) = paper_r31_r32(truth);
        let p = paper_pan(truth.tilt, truth.swing, r31, r32).unwrap();
        assert!((p - truth.pan).abs() < 1e-12);
        let up = head.up_in_sensor(truth);
        let ls = pan_least_squares(&head, truth.tilt, truth.swing, &[(Joints::ZERO, up, 1.0)]);
        assert!((ls.unwrap() - truth.pan).abs() < 1e-12);
        let e = Joints::new(-0.2, 0.1, 0.3);
        let up2 = head.up_in_sensor(truth + e);
        let ls2 = pan_least_squares(
            &head,
            truth.tilt,
            truth.swing,
            &[(e, up2, 2.0), (Joints::ZERO, up, 1.0)],
        );
        assert!((ls2.unwrap() - truth.pan).abs() < 1e-12);
    }

    #[test]
    fn pan_sigma_grows_without_bound_as_the_head_comes_upright() {
        let head = HeadModel::icub();
        let at = |tilt: f64| pan_sigma(&head, tilt, 0.0, &[(Joints::ZERO, 100.0)]);
        // Off the pan axis by sin(tilt): sigma = 1 / (sqrt(100) * sin(tilt)).
        assert!((at(0.5) - 1.0 / (10.0 * 0.5f64.sin())).abs() < 1e-9);
        assert!(at(0.5) < at(0.05) && at(0.05) < at(0.005));
        assert!(at(0.0).is_infinite());
        // More poses, more information.
        let two = pan_sigma(
            &head,
            0.5,
            0.0,
            &[(Joints::ZERO, 100.0), (Joints::ZERO, 100.0)],
        );
        assert!((two - at(0.5) / 2f64.sqrt()).abs() < 1e-9);
    }
}
