//! The extended measurement model: what a pose's averaged reading should be for a full
//! parameter vector, its Jacobian with respect to every parameter, and the normal equations
//! and Fisher information built from them.

use super::PARAMETERS;
use crate::kinematics::{Axis, rot, rot_derivative};
use crate::{HeadModel, ImuKind, Joints, NoiseModel, PoseMeasurement};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// A square matrix over every parameter slot.
pub type M15 = SMatrix<f64, PARAMETERS, PARAMETERS>;
/// A vector over every parameter slot.
pub type V15 = SVector<f64, PARAMETERS>;
/// One pose's reading: the specific force (first 3 entries) or `GRS` row-major (9 entries).
pub type Reading = SVector<f64, 9>;
/// The reading's Jacobian with respect to every parameter slot.
pub type ReadingJacobian = SMatrix<f64, 9, PARAMETERS>;

/// One pose as the extended estimator sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct ExtendedPose {
    /// The mean encoder displacement at the pose (radians).
    pub encoders: Joints,
    /// Mean specific force (m/s², entries 0-2) or mean `GRS` row-major (entries 0-8).
    pub value: Reading,
    /// Samples averaged.
    pub samples: f64,
}

/// Why a pose cannot be used by the extended model.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PoseError {
    /// An accelerometer pose without its mean specific force (recorded before the force was
    /// kept, or of the wrong kind): bias and scale need the force, not only its direction.
    #[error("an accelerometer pose lacks its mean specific force")]
    NoForce,
    /// An orientation pose without its mean matrix.
    #[error("an orientation pose lacks its mean matrix")]
    NoMatrix,
}

/// The measurement model over every parameter slot, for one head and IMU.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExtendedModel {
    /// The chain: the joint axes, the IMU's mount `3RS` and the base `0RB`.
    pub head: HeadModel,
    /// What the IMU reports, and so which entries of the reading are used.
    pub kind: ImuKind,
    /// Magnitude of gravity assumed (m/s²). A local gravity off by a fraction is absorbed by
    /// the scale, when the scale is estimated.
    pub gravity: f64,
    /// Inverse variance of one entry of one sample (per component of the force, or per entry
    /// of the matrix).
    pub sample_weight: f64,
}

/// `ROTz(z) · ROTx(x) · ROTy(y)` and its derivatives with respect to x, y, z.
fn mount_rotation(m: [f64; 3]) -> (Matrix3<f64>, [Matrix3<f64>; 3]) {
    let (rx, ry, rz) = (rot(Axis::X, m[0]), rot(Axis::Y, m[1]), rot(Axis::Z, m[2]));
    let full = rz * rx * ry;
    (
        full,
        [
            rz * rot_derivative(Axis::X, m[0]) * ry,
            rz * rx * rot_derivative(Axis::Y, m[1]),
            rot_derivative(Axis::Z, m[2]) * rx * ry,
        ],
    )
}

/// `C = ROTx(roll) · ROTy(pitch)` and its derivatives with respect to pitch and roll.
fn chest_rotation(pitch: f64, roll: f64) -> (Matrix3<f64>, [Matrix3<f64>; 2]) {
    let (rx, ry) = (rot(Axis::X, roll), rot(Axis::Y, pitch));
    (
        rx * ry,
        [
            rx * rot_derivative(Axis::Y, pitch),
            rot_derivative(Axis::X, roll) * ry,
        ],
    )
}

fn flatten(m: &Matrix3<f64>) -> Reading {
    Reading::from_fn(|i, _| m[(i / 3, i % 3)])
}

impl ExtendedModel {
    /// The model of `head` with an IMU of `kind` under `noise`.
    pub fn new(head: HeadModel, kind: ImuKind, noise: &NoiseModel) -> Self {
        let var = match kind {
            ImuKind::Orientation => noise.orientation_variance,
            ImuKind::Accelerometer => noise.accel_std.powi(2),
        };
        ExtendedModel {
            head,
            kind,
            gravity: noise.gravity,
            sample_weight: 1.0 / var.max(1e-24),
        }
    }

    /// Entries of a reading: 3 (force) or 9 (matrix).
    pub fn rows(&self) -> usize {
        match self.kind {
            ImuKind::Orientation => 9,
            ImuKind::Accelerometer => 3,
        }
    }

    /// The predicted reading at encoders `e` for parameters `x`.
    pub fn predict(&self, x: &V15, e: Joints) -> Reading {
        let q = e + Joints::new(x[0], x[1], x[2]);
        let a = self.head.body_sensor_rotation(q);
        let (m, _) = mount_rotation([x[3], x[4], x[5]]);
        let (c, _) = chest_rotation(x[12], x[13]);
        match self.kind {
            ImuKind::Orientation => flatten(&(rot(Axis::Z, x[14]) * c * a * m)),
            ImuKind::Accelerometer => {
                let u = m.transpose() * a.transpose() * c.transpose() * Vector3::z();
                let mut r = Reading::zeros();
                for k in 0..3 {
                    r[k] = (1.0 + x[9 + k]) * self.gravity * u[k] + x[6 + k];
                }
                r
            }
        }
    }

    /// The predicted reading and its Jacobian with respect to every slot (rows past
    /// [`ExtendedModel::rows`] are zero).
    pub fn predict_with_jacobian(&self, x: &V15, e: Joints) -> (Reading, ReadingJacobian) {
        let q = e + Joints::new(x[0], x[1], x[2]);
        let (a, da) = self.head.body_sensor_rotation_with_jacobian(q);
        let (m, dm) = mount_rotation([x[3], x[4], x[5]]);
        let (c, dc) = chest_rotation(x[12], x[13]);
        let mut j = ReadingJacobian::zeros();
        match self.kind {
            ImuKind::Orientation => {
                let rz = rot(Axis::Z, x[14]);
                let rc = rz * c;
                let am = a * m;
                for k in 0..3 {
                    j.set_column(k, &flatten(&(rc * da[k] * m)));
                    j.set_column(3 + k, &flatten(&(rc * a * dm[k])));
                }
                for (k, d) in dc.iter().enumerate() {
                    j.set_column(12 + k, &flatten(&(rz * d * am)));
                }
                j.set_column(14, &flatten(&(rot_derivative(Axis::Z, x[14]) * c * am)));
                (flatten(&(rc * am)), j)
            }
            ImuKind::Accelerometer => {
                let z = Vector3::z();
                let w = c.transpose() * z;
                let atw = a.transpose() * w;
                let u = m.transpose() * atw;
                let s = Vector3::new(1.0 + x[9], 1.0 + x[10], 1.0 + x[11]);
                let g = self.gravity;
                let scaled = |v: Vector3<f64>| v.component_mul(&s) * g;
                let mut put = |col: usize, v: Vector3<f64>| {
                    for r in 0..3 {
                        j[(r, col)] = v[r];
                    }
                };
                for k in 0..3 {
                    put(k, scaled(m.transpose() * da[k].transpose() * w));
                    put(3 + k, scaled(dm[k].transpose() * atw));
                    let mut unit = Vector3::zeros();
                    unit[k] = 1.0;
                    put(6 + k, unit);
                    put(9 + k, unit * (g * u[k]));
                }
                for (k, d) in dc.iter().enumerate() {
                    put(
                        12 + k,
                        scaled(m.transpose() * a.transpose() * d.transpose() * z),
                    );
                }
                let mut r = Reading::zeros();
                let f = scaled(u);
                for k in 0..3 {
                    r[k] = f[k] + x[6 + k];
                }
                (r, j)
            }
        }
    }

    /// The up direction in the sensor frame that the parameters predict at encoders `e`
    /// (for the accelerometer: the direction of the predicted force, bias and scale applied).
    pub fn predicted_up(&self, x: &V15, e: Joints) -> Vector3<f64> {
        let r = self.predict(x, e);
        match self.kind {
            ImuKind::Orientation => Vector3::new(r[6], r[7], r[8]),
            ImuKind::Accelerometer => Vector3::new(r[0], r[1], r[2]).normalize(),
        }
    }

    /// A pose measurement as the extended estimator uses it.
    pub fn pose(&self, m: &PoseMeasurement) -> Result<ExtendedPose, PoseError> {
        let mut value = Reading::zeros();
        match self.kind {
            ImuKind::Accelerometer => {
                let f = m.force.ok_or(PoseError::NoForce)?;
                for k in 0..3 {
                    value[k] = f[k];
                }
            }
            ImuKind::Orientation => {
                let o = m.orientation.ok_or(PoseError::NoMatrix)?;
                for (i, v) in o.iter().flatten().enumerate() {
                    value[i] = *v;
                }
            }
        }
        Ok(ExtendedPose {
            encoders: m.encoders,
            value,
            samples: m.samples.max(1) as f64,
        })
    }

    /// The Fisher information of every slot from `samples` samples at encoders `e`.
    pub fn information(&self, x: &V15, e: Joints, samples: f64) -> M15 {
        let (_, j) = self.predict_with_jacobian(x, e);
        j.transpose() * j * (samples * self.sample_weight)
    }

    /// The Fisher information of every slot from a design of `(encoders, samples)`.
    pub fn fisher(&self, x: &V15, design: &[(Joints, f64)]) -> M15 {
        design
            .iter()
            .fold(M15::zeros(), |f, &(e, k)| f + self.information(x, e, k))
    }

    /// Weighted cost and normal equations at `x`; slots not in `free` are held (their rows
    /// and columns are the identity, so they do not move and do not couple).
    pub(crate) fn normal(
        &self,
        x: &V15,
        poses: &[ExtendedPose],
        free: &[bool; PARAMETERS],
        want_cost_only: bool,
    ) -> Normal {
        let rows = self.rows();
        let mut h = M15::zeros();
        let mut g = V15::zeros();
        let mut cost = 0.0;
        for p in poses {
            let w = p.samples * self.sample_weight;
            if want_cost_only {
                let r = p.value - self.predict(x, p.encoders);
                cost += w * r.rows(0, rows).norm_squared();
                continue;
            }
            let (pred, mut j) = self.predict_with_jacobian(x, p.encoders);
            let r = p.value - pred;
            cost += w * r.rows(0, rows).norm_squared();
            for (c, on) in free.iter().enumerate() {
                if !on {
                    j.column_mut(c).fill(0.0);
                }
            }
            h += j.transpose() * j * w;
            g -= j.transpose() * r * w;
        }
        for (c, on) in free.iter().enumerate() {
            if !on {
                h[(c, c)] = 1.0;
                g[c] = 0.0;
            }
        }
        Normal {
            h,
            g,
            cost,
            residuals: poses.len() * rows,
        }
    }
}

/// Normal equations of the weighted least-squares problem at one point.
pub(crate) struct Normal {
    pub h: M15,
    pub g: V15,
    pub cost: f64,
    pub residuals: usize,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::extended::{ChestTilt, ErrorSources, full_vector};
    use crate::rng::Rng;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    fn random_x(rng: &mut Rng) -> V15 {
        let mut s = ErrorSources::NONE;
        for i in 0..3 {
            s.mount[i] = rng.uniform(-0.05, 0.05);
            s.bias[i] = rng.uniform(-0.1, 0.1);
            s.scale[i] = rng.uniform(-0.02, 0.02);
        }
        let o = Joints::new(
            rng.uniform(-0.5, 0.5),
            rng.uniform(-0.5, 0.5),
            rng.uniform(-0.5, 0.5),
        );
        let c = ChestTilt {
            pitch: rng.uniform(-0.1, 0.1),
            roll: rng.uniform(-0.1, 0.1),
        };
        full_vector(o, &s, c, rng.uniform(-3.0, 3.0))
    }

    #[test]
    fn no_error_sources_is_the_papers_model() {
        let head = HeadModel::icub();
        let mut rng = Rng::new(5);
        for kind in [ImuKind::Orientation, ImuKind::Accelerometer] {
            let model = ExtendedModel::new(head, kind, &NoiseModel::paper());
            for _ in 0..50 {
                let o = Joints::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), 0.3);
                let e = Joints::new(rng.uniform(-1.0, 1.0), 0.2, rng.uniform(-1.0, 1.0));
                let psi = rng.uniform(-3.0, 3.0);
                let x = full_vector(o, &ErrorSources::NONE, ChestTilt::LEVEL, psi);
                let r = model.predict(&x, e);
                let g = head.sensor_rotation(e + o, psi);
                match kind {
                    ImuKind::Orientation => assert!((r - flatten(&g)).norm() < 1e-12),
                    ImuKind::Accelerometer => {
                        let up = head.up_in_sensor(e + o) * 9.81;
                        assert!((Vector3::new(r[0], r[1], r[2]) - up).norm() < 1e-12);
                    }
                }
            }
        }
    }

    #[test]
    fn jacobian_matches_central_differences_for_every_slot() {
        let mut rng = Rng::new(6);
        let h = 1e-6;
        for kind in [ImuKind::Orientation, ImuKind::Accelerometer] {
            let model = ExtendedModel::new(HeadModel::icub(), kind, &NoiseModel::paper());
            for _ in 0..30 {
                let x = random_x(&mut rng);
                let e = Joints::new(rng.uniform(-0.7, 0.7), rng.uniform(-0.4, 0.4), 0.6);
                let (_, j) = model.predict_with_jacobian(&x, e);
                for c in 0..PARAMETERS {
                    let (mut a, mut b) = (x, x);
                    a[c] += h;
                    b[c] -= h;
                    let fd = (model.predict(&a, e) - model.predict(&b, e)) / (2.0 * h);
                    let scale = 1.0 + j.column(c).norm();
                    assert!(
                        (fd - j.column(c)).norm() < 1e-6 * scale,
                        "{kind:?} slot {c}: {} vs {}",
                        fd,
                        j.column(c)
                    );
                }
            }
        }
    }

    #[test]
    fn chest_pitch_is_the_tilt_offsets_twin_and_mount_z_the_pans() {
        let model = ExtendedModel::new(
            HeadModel::icub(),
            ImuKind::Accelerometer,
            &NoiseModel::paper(),
        );
        let mut rng = Rng::new(7);
        for _ in 0..20 {
            let x = random_x(&mut rng);
            let e = Joints::new(0.3, -0.1, 0.5);
            let mut a = x;
            a[0] += 0.01;
            a[12] -= 0.01;
            assert!((model.predict(&a, e) - model.predict(&x, e)).norm() < 1e-12);
            let mut b = x;
            b[2] += 0.01;
            b[5] -= 0.01;
            assert!((model.predict(&b, e) - model.predict(&x, e)).norm() < 1e-12);
        }
    }
}
