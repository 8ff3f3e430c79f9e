//! The measurement model shared by the estimator and the bound: what a pose's averaged
//! reading should be for given offsets, and its derivatives.

use crate::kinematics::{Axis, rot, rot_derivative};
use crate::{HeadModel, ImuKind, Joints, NoiseModel, PoseMeasurement};
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

/// One pose as the estimator sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseData {
    /// The mean encoder displacement at the pose (radians).
    pub encoders: Joints,
    /// The mean up direction in the sensor frame (row 3 of `GRS`, unit length up to noise).
    pub up: Vector3<f64>,
    /// The mean `GRS`, when the IMU gives the full matrix.
    pub orientation: Option<Matrix3<f64>>,
    /// Inverse variance of one entry of the averaged reading (samples / per-sample variance).
    pub weight: f64,
}

impl PoseData {
    /// Weights a measurement by its sample count under the noise model.
    pub fn from_measurement(m: &PoseMeasurement, noise: &NoiseModel, kind: ImuKind) -> Self {
        let var = noise.entry_variance(kind).max(1e-12);
        PoseData {
            encoders: m.encoders,
            up: m.up_vector(),
            orientation: m.orientation_matrix(),
            weight: m.samples.max(1) as f64 / var,
        }
    }
}

/// Which part of the reading the model fits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasurementModel {
    /// The chain: the joint axes, the IMU's mount `3RS` and the base `0RB`.
    pub head: HeadModel,
    /// Fit the full matrix with the azimuth `psi` as a nuisance parameter (needs every pose to
    /// carry an orientation); otherwise fit row 3 (the up direction) only.
    pub full_matrix: bool,
}

/// Normal equations of the weighted least-squares problem at one parameter point.
/// Parameters: `[tilt0, swing0, pan0, psi]`; without the full matrix, psi is decoupled.
pub(crate) struct Normal {
    pub h: Matrix4<f64>,
    pub g: Vector4<f64>,
    pub cost: f64,
    pub residuals: usize,
}

impl MeasurementModel {
    /// Parameters estimated: the three offsets, and `psi` with the full matrix.
    pub fn parameter_count(&self) -> usize {
        if self.full_matrix { 4 } else { 3 }
    }

    /// Residuals each pose contributes: nine entries of `GRS`, or the up direction's three.
    pub fn residuals_per_pose(&self) -> usize {
        if self.full_matrix { 9 } else { 3 }
    }

    /// Weighted cost and normal equations at offsets `x[0..3]` and azimuth `x[3]`.
    pub(crate) fn normal(
        &self,
        x: &Vector4<f64>,
        poses: &[PoseData],
        want_cost_only: bool,
    ) -> Normal {
        let offsets = Joints::new(x[0], x[1], x[2]);
        let mut h = Matrix4::zeros();
        let mut g = Vector4::zeros();
        let mut cost = 0.0;
        for p in poses {
            let q = p.encoders + offsets;
            if self.full_matrix {
                let m = p.orientation.expect("full-matrix model needs orientations");
                let rz = rot(Axis::Z, x[3]);
                if want_cost_only {
                    let r = m - rz * self.head.body_sensor_rotation(q);
                    cost += p.weight * r.norm_squared();
                    continue;
                }
                let (a, da) = self.head.body_sensor_rotation_with_jacobian(q);
                let r = m - rz * a;
                cost += p.weight * r.norm_squared();
                // d(prediction)/dx; the residual's derivative is its negative.
                let cols = [
                    rz * da[0],
                    rz * da[1],
                    rz * da[2],
                    rot_derivative(Axis::Z, x[3]) * a,
                ];
                for i in 0..4 {
                    g[i] -= p.weight * cols[i].dot(&r);
                    for j in i..4 {
                        let v = p.weight * cols[i].dot(&cols[j]);
                        h[(i, j)] += v;
                        if i != j {
                            h[(j, i)] += v;
                        }
                    }
                }
            } else {
                let (up, jac) = self.head.up_in_sensor_with_jacobian(q);
                let r = p.up - up;
                cost += p.weight * r.norm_squared();
                if want_cost_only {
                    continue;
                }
                let jtj = jac.transpose() * jac * p.weight;
                let jtr = jac.transpose() * r * p.weight;
                for i in 0..3 {
                    g[i] -= jtr[i];
                    for j in 0..3 {
                        h[(i, j)] += jtj[(i, j)];
                    }
                }
            }
        }
        if !self.full_matrix {
            h[(3, 3)] = 1.0;
        }
        Normal {
            h,
            g,
            cost,
            residuals: poses.len() * self.residuals_per_pose(),
        }
    }

    /// The azimuth that best explains the poses for given offsets (closed form), and the cost.
    pub(crate) fn profile_psi(&self, offsets: Joints, poses: &[PoseData]) -> (f64, f64) {
        if !self.full_matrix {
            let x = Vector4::new(offsets.tilt, offsets.swing, offsets.pan, 0.0);
            return (0.0, self.normal(&x, poses, true).cost);
        }
        // minimise sum w |M - Rz(psi) A|^2  <=>  maximise tr(Rz(psi)^T C), C = sum w M A^T.
        let mut c = Matrix3::zeros();
        let mut constant = 0.0;
        for p in poses {
            let m = p.orientation.expect("full-matrix model needs orientations");
            let a = self.head.body_sensor_rotation(p.encoders + offsets);
            c += m * a.transpose() * p.weight;
            constant += p.weight * (m.norm_squared() + 3.0);
        }
        let psi = (c[(1, 0)] - c[(0, 1)]).atan2(c[(0, 0)] + c[(1, 1)]);
        let tr =
            psi.cos() * (c[(0, 0)] + c[(1, 1)]) + psi.sin() * (c[(1, 0)] - c[(0, 1)]) + c[(2, 2)];
        (psi, (constant - 2.0 * tr).max(0.0))
    }
}
