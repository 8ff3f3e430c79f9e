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
}
