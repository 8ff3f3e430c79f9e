//! The neck chain, the IMU's reading as a function of the joints, and analytic Jacobians.
//!
//! A [`HeadModel`] is any chain of three serial revolute joints with an IMU at its end, in
//! product-of-exponentials form: each joint's axis is a unit vector in the *base* frame (the
//! link the neck is mounted on, e.g. the iCub's `chest`) with every joint at zero, so any
//! fixed rotations between the joints of a URDF fold into the axes and the mount. The base
//! frame's orientation with respect to gravity is [`HeadModel::base`].

mod axis;
mod shape;

pub use axis::{Axis, AxisError, JointAxis};
pub use shape::{ChainShapeError, PAPER_FORM_TOLERANCE};

use crate::Joints;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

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

/// A chain of three serial revolute joints (tilt, swing, pan) with an IMU at its end.
///
/// `0R3(q) = 0RB · ROT(a1, tilt) · ROT(a2, swing) · ROT(a3, pan)`, the head frame `{3}` in
/// the level body frame `{0}`, where `a1..a3` ([`HeadModel::axes`]) are the joints' axes in
/// the base frame `{B}` at zero and `0RB` ([`HeadModel::base`]) is the base frame's
/// orientation with respect to gravity; `{3}` coincides with `{B}` at zero. The IMU reports
/// `GRS = ROTz(psi) · 0R3(q) · 3RS` (paper eq. 4, with `{B}` = `{0}` in the paper).
///
/// The paper's own methods (systematic, Broyden) need its form: three orthogonal joints,
/// the last vertical at zero ([`HeadModel::paper_form`]). The default is the paper's iCub.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeadModel {
    /// Axis of each joint in chain order (tilt, swing, pan), a unit vector in the base frame
    /// at zero. The paper's iCub: `["y", "x", "z"]`; written `"-x"` or `[x, y, z]` otherwise.
    pub axes: [JointAxis; 3],
    /// `3RS`, the sensor's orientation in the head frame (= the base frame at zero),
    /// row-major. The paper's iCub: `ROTz(pi)`.
    pub mount: [[f64; 3]; 3],
    /// `0RB`, the base frame's orientation in the level body frame `{0}` (Z up), row-major:
    /// its third row is the up direction in the base frame. Identity when the base is
    /// level (the paper). From a URDF: the root link's +z (REP 103) carried to the base link.
    #[serde(default = "identity_rows")]
    pub base: [[f64; 3]; 3],
}

fn identity_rows() -> [[f64; 3]; 3] {
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
}

/// A rotation matrix as rows.
pub fn matrix_rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = m[(r, c)];
        }
    }
    out
}

fn is_rotation(m: &Matrix3<f64>) -> bool {
    m.iter().all(|v| v.is_finite())
        && (m.transpose() * m - Matrix3::identity()).norm() < 1e-6
        && (m.determinant() - 1.0).abs() < 1e-6
}

impl Default for HeadModel {
    fn default() -> Self {
        HeadModel::icub()
    }
}

impl HeadModel {
    /// The paper's iCub head: `0R3 = ROTy(t)·ROTx(s)·ROTz(p)`, `3RS = ROTz(pi)`, a level base.
    /// No official iCub model has this chain (see docs/robot-model.md): a real iCub's comes
    /// from its URDF ([`crate::urdf`]).
    pub fn icub() -> Self {
        HeadModel {
            axes: [Axis::Y.into(), Axis::X.into(), Axis::Z.into()],
            mount: [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]],
            base: identity_rows(),
        }
    }

    /// A model with the given axes (principal [`Axis`] or any [`JointAxis`]), a mount given
    /// as a rotation matrix, and a level base.
    pub fn new<A: Into<JointAxis>>(axes: [A; 3], mount: Matrix3<f64>) -> Self {
        HeadModel {
            axes: axes.map(Into::into),
            mount: matrix_rows(&mount),
            base: identity_rows(),
        }
    }

    /// The same model on a base oriented by `base` (`0RB`) with respect to gravity.
    pub fn with_base(self, base: Matrix3<f64>) -> Self {
        HeadModel {
            base: matrix_rows(&base),
            ..self
        }
    }

    /// `3RS`, the IMU's orientation in the head frame `{3}`, as a matrix.
    pub fn mount_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| self.mount[r][c])
    }

    /// `0RB`, the base frame's orientation with respect to gravity.
    pub fn base_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| self.base[r][c])
    }

    /// The up direction in the base frame (the third row of `0RB`).
    pub fn up_in_base(&self) -> Vector3<f64> {
        Vector3::from(self.base[2])
    }

    /// Each joint's axis in the level body frame `{0}` at zero.
    pub fn level_axes(&self) -> [Vector3<f64>; 3] {
        let b = self.base_matrix();
        self.axes.map(|a| b * a.unit())
    }

    /// Each joint's axis in the level body frame `{0}` at true joint angles `q` (each moved
    /// by the joints before it).
    pub fn level_axes_at(&self, q: Joints) -> [Vector3<f64>; 3] {
        let r = self.joint_rotations(q);
        let b = self.base_matrix();
        let u = self.axes.map(|a| a.unit());
        [b * u[0], b * r[0] * u[1], b * r[0] * r[1] * u[2]]
    }

    /// Whether the mount and the base are rotations and no two consecutive axes are parallel
    /// (so every joint moves the head differently from its neighbour).
    pub fn is_valid(&self) -> bool {
        let distinct = |i: usize| self.axes[i].unit().cross(&self.axes[i + 1].unit()).norm() > 1e-6;
        is_rotation(&self.mount_matrix())
            && is_rotation(&self.base_matrix())
            && distinct(0)
            && distinct(1)
    }

    /// The joints' rotations `ROT(a_i, q_i)` in chain order.
    fn joint_rotations(&self, q: Joints) -> [Matrix3<f64>; 3] {
        let q = q.to_array();
        [0, 1, 2].map(|i| self.axes[i].rotation(q[i]))
    }

    /// `0R3(q)`: the head's orientation in the level body frame at true joint angles `q`.
    pub fn head_rotation(&self, q: Joints) -> Matrix3<f64> {
        let r = self.joint_rotations(q);
        self.base_matrix() * r[0] * r[1] * r[2]
    }

    /// `0R3(q)` and its three partial derivatives with respect to the joints.
    pub fn head_rotation_with_jacobian(&self, q: Joints) -> (Matrix3<f64>, [Matrix3<f64>; 3]) {
        let b = self.base_matrix();
        let r = self.joint_rotations(q);
        let k = self.axes.map(|a| skew(&a.unit()));
        let br0 = b * r[0];
        let br01 = br0 * r[1];
        let full = br01 * r[2];
        (
            full,
            [
                b * k[0] * r[0] * r[1] * r[2],
                br0 * k[1] * r[1] * r[2],
                br01 * k[2] * r[2],
            ],
        )
    }

    /// `GRS = ROTz(psi) · 0R3(q) · 3RS`: what an orientation IMU reports (paper eq. 4).
    pub fn sensor_rotation(&self, q: Joints, psi: f64) -> Matrix3<f64> {
        rot(Axis::Z, psi) * self.head_rotation(q) * self.mount_matrix()
    }

    /// `0R3(q) · 3RS`: the sensor's orientation in the level body frame (psi = 0).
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
    /// frame, written on the level axes the head has at zero (`0RB · up_in_head`), zero
    /// exactly when the head is upright, i.e. when it sees up as it does at zero. For a level
    /// base, the first two components of `up_in_head`; for the paper's chain, minus the
    /// paper's `(r31, r32)`, eqs 5-6, so Newton and Broyden take identical steps.
    pub fn upright_residual(&self, up_sensor: &Vector3<f64>) -> [f64; 2] {
        let h = self.base_matrix() * self.up_in_head(up_sensor);
        [h.x, h.y]
    }

    /// The residual predicted at true angles `q`, and its 2x2 Jacobian with respect to the
    /// first two joints (rows: residual components; columns: d/dtilt, d/dswing).
    pub fn upright_residual_with_jacobian(&self, q: Joints) -> ([f64; 2], [[f64; 2]; 2]) {
        let bm = self.base_matrix() * self.mount_matrix();
        let (up, jac) = self.up_in_sensor_with_jacobian(q);
        let h = bm * up;
        let jh = bm * jac;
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

    fn general_model(rng: &mut Rng) -> HeadModel {
        let mut axis = || {
            JointAxis::new(Vector3::new(
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
            ))
            .unwrap()
        };
        let axes = [axis(), axis(), axis()];
        HeadModel::new(axes, rot(Axis::Y, 0.7) * rot(Axis::X, -1.2))
            .with_base(rot(Axis::X, 1.1) * rot(Axis::Z, 0.4))
    }

    #[test]
    fn general_chains_jacobians_match_finite_differences() {
        let mut rng = Rng::new(4);
        let h = 1e-6;
        for _ in 0..20 {
            let model = general_model(&mut rng);
            let q = random_joints(&mut rng, 2.0);
            let (_, jac) = model.up_in_sensor_with_jacobian(q);
            let (_, d) = model.body_sensor_rotation_with_jacobian(q);
            let (_, jr) = model.upright_residual_with_jacobian(q);
            for j in 0..3 {
                let mut a = q.to_array();
                let mut b = q.to_array();
                a[j] += h;
                b[j] -= h;
                let (qa, qb) = (Joints::from_array(a), Joints::from_array(b));
                let fd =
                    (model.body_sensor_rotation(qa) - model.body_sensor_rotation(qb)) / (2.0 * h);
                assert!((fd - d[j]).norm() < 1e-8, "matrix jacobian joint {j}");
                let fd_up = (model.up_in_sensor(qa) - model.up_in_sensor(qb)) / (2.0 * h);
                assert!(
                    (fd_up - jac.column(j)).norm() < 1e-8,
                    "up jacobian joint {j}"
                );
                if j < 2 {
                    let ra = model.upright_residual(&model.up_in_sensor(qa));
                    let rb = model.upright_residual(&model.up_in_sensor(qb));
                    for k in 0..2 {
                        assert!(((ra[k] - rb[k]) / (2.0 * h) - jr[k][j]).abs() < 1e-8);
                    }
                }
            }
        }
    }

    #[test]
    fn the_base_rotation_is_where_gravity_enters() {
        let mut rng = Rng::new(5);
        let model = general_model(&mut rng);
        let q = random_joints(&mut rng, 1.0);
        // Up in the sensor: the level frame's z carried through base, joints and mount.
        let r = model.base_matrix()
            * model.axes[0].rotation(q.tilt)
            * model.axes[1].rotation(q.swing)
            * model.axes[2].rotation(q.pan)
            * model.mount_matrix();
        assert!((model.up_in_sensor(q) - r.transpose() * Vector3::z()).norm() < 1e-14);
        // Upright exactly at zero, whatever the base.
        let r0 = model.upright_residual(&model.upright_up_in_sensor());
        assert!(r0[0].abs() < 1e-14 && r0[1].abs() < 1e-14);
        assert!(
            (model.up_in_base() - model.base_matrix().transpose() * Vector3::z()).norm() < 1e-15
        );
        // The same chain written in the level frame (axes B·a, mount B·M) is the same model.
        let b = model.base_matrix();
        let level = HeadModel::new(
            model.level_axes().map(|a| JointAxis::new(a).unwrap()),
            b * model.mount_matrix(),
        );
        assert!((level.sensor_rotation(q, 0.3) - model.sensor_rotation(q, 0.3)).norm() < 1e-13);
    }

    #[test]
    fn old_wire_form_reads_with_a_level_base() {
        let m: HeadModel =
            serde_json::from_str(r#"{"axes":["y","x","z"],"mount":[[-1,0,0],[0,-1,0],[0,0,1]]}"#)
                .unwrap();
        assert_eq!(m, HeadModel::icub());
        let back: HeadModel = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
        assert_eq!(back, m);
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
