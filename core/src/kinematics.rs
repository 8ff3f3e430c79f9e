//! The neck chain, the IMU's reading as a function of the joints, and analytic Jacobians.

use crate::Joints;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// A principal axis of a joint frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub fn unit(self) -> Vector3<f64> {
        match self {
            Axis::X => Vector3::x(),
            Axis::Y => Vector3::y(),
            Axis::Z => Vector3::z(),
        }
    }
}

/// `ROTa(theta)`: right-handed rotation by `theta` about `axis`.
pub fn rot(axis: Axis, theta: f64) -> Matrix3<f64> {
    let (s, c) = theta.sin_cos();
    match axis {
        Axis::X => Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c),
        Axis::Y => Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c),
        Axis::Z => Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
    }
}

/// `d ROTa(theta) / d theta = [a]x · ROTa(theta)`.
pub fn rot_derivative(axis: Axis, theta: f64) -> Matrix3<f64> {
    skew(&axis.unit()) * rot(axis, theta)
}

/// The cross-product matrix: `skew(a) · b = a × b`.
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// A chain of three serial, orthogonal rotation joints with an IMU at its end.
///
/// The paper's method holds for any such chain: the axes' order and the sensor mount are
/// configuration. The default is the iCub neck of the paper.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeadModel {
    /// Axis of each joint, in chain order (tilt, swing, pan). iCub: `[Y, X, Z]`.
    pub axes: [Axis; 3],
    /// `3RS`, the sensor's orientation in the head frame, row-major. iCub: `ROTz(pi)`.
    pub mount: [[f64; 3]; 3],
}

impl Default for HeadModel {
    fn default() -> Self {
        HeadModel::icub()
    }
}

impl HeadModel {
    /// The paper's iCub head: `0R3 = ROTy(t)·ROTx(s)·ROTz(p)`, `3RS = ROTz(pi)`.
    pub fn icub() -> Self {
        HeadModel {
            axes: [Axis::Y, Axis::X, Axis::Z],
            mount: [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]],
        }
    }

    /// A model with the given axes and a mount given as a rotation matrix.
    pub fn new(axes: [Axis; 3], mount: Matrix3<f64>) -> Self {
        let mut m = [[0.0; 3]; 3];
        for (r, row) in m.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = mount[(r, c)];
            }
        }
        HeadModel { axes, mount: m }
    }

    pub fn mount_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| self.mount[r][c])
    }

    /// Whether the axes are pairwise orthogonal in sequence and the mount is a rotation.
    pub fn is_valid(&self) -> bool {
        let m = self.mount_matrix();
        let orthonormal = (m.transpose() * m - Matrix3::identity()).norm() < 1e-6;
        orthonormal
            && (m.determinant() - 1.0).abs() < 1e-6
            && self.axes[0] != self.axes[1]
            && self.axes[1] != self.axes[2]
    }

    /// `0R3(q)`: the head's orientation in the body frame at true joint angles `q`.
    pub fn head_rotation(&self, q: Joints) -> Matrix3<f64> {
        let a = self.axes;
        rot(a[0], q.tilt) * rot(a[1], q.swing) * rot(a[2], q.pan)
    }

    /// `0R3(q)` and its three partial derivatives with respect to the joints.
    pub fn head_rotation_with_jacobian(&self, q: Joints) -> (Matrix3<f64>, [Matrix3<f64>; 3]) {
        let a = self.axes;
        let r = [rot(a[0], q.tilt), rot(a[1], q.swing), rot(a[2], q.pan)];
        let d = [
            rot_derivative(a[0], q.tilt),
            rot_derivative(a[1], q.swing),
            rot_derivative(a[2], q.pan),
        ];
        let full = r[0] * r[1] * r[2];
        (
            full,
            [d[0] * r[1] * r[2], r[0] * d[1] * r[2], r[0] * r[1] * d[2]],
        )
    }

    /// `GRS = ROTz(psi) · 0R3(q) · 3RS`: what an orientation IMU reports (paper eq. 4).
    pub fn sensor_rotation(&self, q: Joints, psi: f64) -> Matrix3<f64> {
        rot(Axis::Z, psi) * self.head_rotation(q) * self.mount_matrix()
    }

    /// `0R3(q) · 3RS`: the sensor's orientation in the body frame (psi = 0).
    pub fn body_sensor_rotation(&self, q: Joints) -> Matrix3<f64> {
        self.head_rotation(q) * self.mount_matrix()
    }

    /// The body-frame sensor orientation and its partial derivatives w.r.t. the joints.
    pub fn body_sensor_rotation_with_jacobian(
        &self,
        q: Joints,
    ) -> (Matrix3<f64>, [Matrix3<f64>; 3]) {
        let m = self.mount_matrix();
        let (r, d) = self.head_rotation_with_jacobian(q);
        (r * m, [d[0] * m, d[1] * m, d[2] * m])
    }

    /// Row 3 of `GRS` as a vector: the up direction in the sensor frame. Independent of psi.
    pub fn up_in_sensor(&self, q: Joints) -> Vector3<f64> {
        self.body_sensor_rotation(q).row(2).transpose()
    }

    /// The up direction in the sensor frame and its Jacobian (columns: d/dtilt, dswing, dpan).
    pub fn up_in_sensor_with_jacobian(&self, q: Joints) -> (Vector3<f64>, Matrix3<f64>) {
        let (r, d) = self.body_sensor_rotation_with_jacobian(q);
        let up = r.row(2).transpose();
        let jac = Matrix3::from_columns(&[
            d[0].row(2).transpose(),
            d[1].row(2).transpose(),
            d[2].row(2).transpose(),
        ]);
        (up, jac)
    }

    /// The up direction that the sensor reads when the head is at its zero pose.
    pub fn upright_up_in_sensor(&self) -> Vector3<f64> {
        self.up_in_sensor(Joints::ZERO)
    }

    /// The up direction in the head frame `{3}` seen through the mount from a sensor reading.
    pub fn up_in_head(&self, up_sensor: &Vector3<f64>) -> Vector3<f64> {
        self.mount_matrix() * up_sensor
    }

    /// The closed-loop residual: the first two components of the up direction in the head
    /// frame, zero exactly when the head is upright (for the default chain, minus the
    /// paper's `(r31, r32)`, eqs 5-6, so Newton and Broyden take identical steps).
    pub fn upright_residual(&self, up_sensor: &Vector3<f64>) -> [f64; 2] {
        let h = self.up_in_head(up_sensor);
        [h.x, h.y]
    }

    /// The residual predicted at true angles `q`, and its 2x2 Jacobian with respect to the
    /// first two joints (rows: residual components; columns: d/dtilt, d/dswing).
    pub fn upright_residual_with_jacobian(&self, q: Joints) -> ([f64; 2], [[f64; 2]; 2]) {
        let m = self.mount_matrix();
        let (up, jac) = self.up_in_sensor_with_jacobian(q);
        let h = m * up;
        let jh = m * jac;
        (
            [h.x, h.y],
            [[jh[(0, 0)], jh[(0, 1)]], [jh[(1, 0)], jh[(1, 1)]]],
        )
    }
}

/// The paper's eqs 5-6 written out for the default chain: `(r31, r32)` of `GRS`.
pub fn paper_r31_r32(q: Joints) -> (f64, f64) {
    let (st, ct) = q.tilt.sin_cos();
    let (ss, _cs) = q.swing.sin_cos();
    let (sp, cp) = q.pan.sin_cos();
    (st * cp - ct * ss * sp, -st * sp - ct * ss * cp)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    fn random_joints(rng: &mut Rng, half: f64) -> Joints {
        Joints::new(
            rng.uniform(-half, half),
            rng.uniform(-half, half),
            rng.uniform(-half, half),
        )
    }

    #[test]
    fn paper_equations_5_and_6_equal_the_matrix_entries() {
        let model = HeadModel::icub();
        let mut rng = Rng::new(1);
        for _ in 0..200 {
            let q = random_joints(&mut rng, 1.5);
            let psi = rng.uniform(-3.1, 3.1);
            let g = model.sensor_rotation(q, psi);
            let (r31, r32) = paper_r31_r32(q);
            assert!((g[(2, 0)] - r31).abs() < 1e-12);
            assert!((g[(2, 1)] - r32).abs() < 1e-12);
            assert!((g[(2, 2)] - q.tilt.cos() * q.swing.cos()).abs() < 1e-12);
        }
    }

    #[test]
    fn rotations_stay_rotations() {
        let model = HeadModel::icub();
        let mut rng = Rng::new(2);
        for _ in 0..200 {
            let g = model.sensor_rotation(random_joints(&mut rng, 3.0), rng.uniform(-3.0, 3.0));
            assert!((g.transpose() * g - Matrix3::identity()).norm() < 1e-12);
            assert!((g.determinant() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn jacobians_match_finite_differences() {
        let mut rng = Rng::new(3);
        let h = 1e-6;
        for axes in [
            [Axis::Y, Axis::X, Axis::Z],
            [Axis::Z, Axis::Y, Axis::X],
            [Axis::X, Axis::Z, Axis::Y],
        ] {
            let model = HeadModel::new(axes, rot(Axis::X, 0.3) * rot(Axis::Z, 2.0));
            for _ in 0..50 {
                let q = random_joints(&mut rng, 1.2);
                let (_, jac) = model.up_in_sensor_with_jacobian(q);
                let (_, d) = model.body_sensor_rotation_with_jacobian(q);
                for j in 0..3 {
                    let mut a = q.to_array();
                    let mut b = q.to_array();
                    a[j] += h;
                    b[j] -= h;
                    let fd = (model.body_sensor_rotation(Joints::from_array(a))
                        - model.body_sensor_rotation(Joints::from_array(b)))
                        / (2.0 * h);
                    assert!((fd - d[j]).norm() < 1e-8, "matrix jacobian joint {j}");
                    let fd_up = (model.up_in_sensor(Joints::from_array(a))
                        - model.up_in_sensor(Joints::from_array(b)))
                        / (2.0 * h);
                    assert!(
                        (fd_up - jac.column(j)).norm() < 1e-8,
                        "row-3 jacobian joint {j}"
                    );
                }
            }
        }
    }

    #[test]
    fn residual_is_minus_paper_r31_r32_and_zero_when_upright() {
        let model = HeadModel::icub();
        let q = Joints::new(0.3, -0.2, 0.7);
        let (r31, r32) = paper_r31_r32(q);
        let r = model.upright_residual(&model.up_in_sensor(q));
        assert!((r[0] + r31).abs() < 1e-12 && (r[1] + r32).abs() < 1e-12);
        let r0 = model.upright_residual(&model.up_in_sensor(Joints::new(0.0, 0.0, 1.1)));
        assert!(r0[0].abs() < 1e-12 && r0[1].abs() < 1e-12);
    }
}
