//! Estimation from the poses a method visited: the model-based least-squares estimator that
//! reaches the Cramér-Rao bound, the bound itself, the paper's pan equations and pose design.

mod crb;
mod design;
mod lm;
mod model;
mod pan;
mod solver;

pub use crb::{cramer_rao_bound, fisher_information};
pub use design::{PoseDesigner, design_candidates};
pub use lm::{LmOptions, estimate_offsets};
pub use model::{MeasurementModel, PoseData};
pub use pan::{pan_least_squares, pan_sigma, paper_pan};
pub use solver::{LeastSquares, levenberg_marquardt};

use crate::Joints;
use crate::rng::Rng;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The IMU's noise: what the simulator injects and what estimators and the bound assume.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoiseModel {
    /// Variance added to every entry of the orientation matrix, per sample (paper: 0.0034).
    pub orientation_variance: f64,
    /// Standard deviation of each specific-force component, per sample (m/s²).
    pub accel_std: f64,
    /// Magnitude of gravity (m/s²).
    pub gravity: f64,
}

impl NoiseModel {
    /// The paper's noise: variance 0.0034 per matrix entry. The accelerometer's noise is set to
    /// give the same variance on the normalised up direction.
    pub fn paper() -> Self {
        let gravity = 9.81;
        NoiseModel {
            orientation_variance: 0.0034,
            accel_std: 0.0034f64.sqrt() * gravity,
            gravity,
        }
    }

    /// No noise at all (exact-recovery tests).
    pub fn none() -> Self {
        NoiseModel {
            orientation_variance: 0.0,
            accel_std: 0.0,
            gravity: 9.81,
        }
    }

    /// Variance of one entry of a single sample's reading as the estimator sees it.
    pub fn entry_variance(&self, kind: crate::ImuKind) -> f64 {
        match kind {
            crate::ImuKind::Orientation => self.orientation_variance,
            crate::ImuKind::Accelerometer => (self.accel_std / self.gravity).powi(2),
        }
    }

    /// A matrix with independent Gaussian noise on every entry (the paper's model).
    pub fn corrupt_matrix(&self, m: &Matrix3<f64>, rng: &mut Rng) -> Matrix3<f64> {
        let sd = self.orientation_variance.sqrt();
        m.map(|v| v + rng.gaussian(sd))
    }

    /// A specific force with independent Gaussian noise on every component.
    pub fn corrupt_force(&self, f: &Vector3<f64>, rng: &mut Rng) -> Vector3<f64> {
        f.map(|v| v + rng.gaussian(self.accel_std))
    }
}

impl Default for NoiseModel {
    fn default() -> Self {
        NoiseModel::paper()
    }
}

/// The model-based estimate of the offsets, with its uncertainty.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Start-up offsets `theta0` (true = encoder + offset).
    pub offsets: Joints,
    /// The body's azimuth, when the full matrix was used.
    pub psi: Option<f64>,
    /// Covariance of the offsets (psi marginalised), row-major, rad².
    pub covariance: [[f64; 3]; 3],
    /// 1-sigma per joint: the square roots of the covariance's diagonal.
    pub sigma: Joints,
    /// Weighted sum of squared residuals at the optimum (chi-square under the noise model).
    pub chi_square: f64,
    /// Degrees of freedom: residual count minus parameter count.
    pub dof: usize,
    /// Levenberg-Marquardt iterations taken.
    pub iterations: usize,
}

impl Estimate {
    /// Chi-square per degree of freedom: about 1 when the model and noise model hold.
    pub fn fit_ratio(&self) -> f64 {
        if self.dof == 0 {
            f64::NAN
        } else {
            self.chi_square / self.dof as f64
        }
    }
}

/// Why there is no estimate. None of these is the caller's bug: they describe the data.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EstimateError {
    /// Fewer poses than the parameters need.
    #[error("too few poses: {got} (need at least {need})")]
    TooFewPoses {
        /// Poses given.
        got: usize,
        /// Poses needed.
        need: usize,
    },
    /// The poses do not determine every offset (e.g. pan with no tilt anywhere).
    #[error(
        "the poses do not determine the offsets (information matrix condition {condition:.1e})"
    )]
    NotIdentifiable {
        /// The information matrix's condition number (largest over smallest eigenvalue).
        condition: f64,
    },
    /// The iteration produced a non-finite value.
    #[error("the estimate diverged to a non-finite value")]
    NonFinite,
}

pub(crate) fn matrix_to_rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
        [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
        [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
    ]
}
