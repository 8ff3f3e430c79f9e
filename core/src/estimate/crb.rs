//! The Cramér-Rao bound: the smallest covariance any unbiased estimator can reach from the
//! given poses under the noise model.

use super::EstimateError;
use super::lm::marginal_covariance;
use super::model::{MeasurementModel, PoseData};
use crate::Joints;
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

/// Fisher information of `[tilt0, swing0, pan0, psi]` for poses `(encoders, weight)` at the
/// true `offsets`, where `weight` is samples / per-sample entry variance. It does not depend
/// on psi (rotating the whole world about the vertical changes no inner product).
pub fn fisher_information(
    model: &MeasurementModel,
    offsets: Joints,
    poses: &[(Joints, f64)],
) -> Matrix4<f64> {
    let data: Vec<PoseData> = poses
        .iter()
        .map(|&(encoders, weight)| PoseData {
            encoders,
            up: Vector3::z(),
            orientation: model.full_matrix.then(Matrix3::identity),
            weight,
        })
        .collect();
    let x = Vector4::new(offsets.tilt, offsets.swing, offsets.pan, 0.0);
    model.normal(&x, &data, false).h
}

/// The bound on the offsets' covariance (psi marginalised as a nuisance parameter).
pub fn cramer_rao_bound(
    model: &MeasurementModel,
    offsets: Joints,
    poses: &[(Joints, f64)],
) -> Result<Matrix3<f64>, EstimateError> {
    marginal_covariance(&fisher_information(model, offsets, poses))
}
