//! The model-based estimator: weighted nonlinear least squares over every pose, solved by
//! Levenberg-Marquardt from a global grid start, with the covariance of the result.
//!
//! With the paper's Gaussian noise this is the maximum-likelihood estimator, which reaches the
//! Cramér-Rao bound once the noise is small against the model's curvature.

use super::model::{MeasurementModel, PoseData};
use super::solver::{self, LeastSquares};
use super::{Estimate, EstimateError, matrix_to_rows};
use crate::Joints;
use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, Vector4};

/// Tuning of the estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LmOptions {
    /// Half-width of the box of offsets searched for a start (radians). The paper assumes
    /// every start-up angle below 30 degrees (0.52 rad).
    pub prior_half_width: f64,
    /// Spacing of the start grid (radians).
    pub grid_step: f64,
    /// A warm start (e.g. the previous estimate); the grid is searched too unless `grid` is off.
    pub initial: Option<Joints>,
    /// Whether to search the grid for a start.
    pub grid: bool,
    /// Levenberg-Marquardt iterations per start before giving up.
    pub max_iterations: usize,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            prior_half_width: 0.7,
            grid_step: 0.14,
            initial: None,
            grid: true,
            max_iterations: 100,
        }
    }
}

impl LmOptions {
    /// Starts from `initial` only: cheap tracking of an estimate pose by pose.
    pub fn warm(initial: Joints) -> Self {
        LmOptions {
            initial: Some(initial),
            grid: false,
            ..LmOptions::default()
        }
    }
}

/// Estimates the offsets (and psi, with the full matrix) from every pose.
pub fn estimate_offsets(
    model: &MeasurementModel,
    poses: &[PoseData],
    options: &LmOptions,
) -> Result<Estimate, EstimateError> {
    let need = 2;
    if poses.len() < need {
        return Err(EstimateError::TooFewPoses {
            got: poses.len(),
            need,
        });
    }
    let mut best: Option<(Vector4<f64>, f64, usize)> = None;
    let mut starts: Vec<Joints> = Vec::new();
    if let Some(init) = options.initial {
        starts.push(init);
    }
    // A warm start whose fit is as good as the noise allows is the global minimum for all
    // practical purposes (a wrong basin leaves residuals far above the noise): skip the grid.
    let dof = (poses.len() * model.residuals_per_pose()).saturating_sub(model.parameter_count());
    let mut need_grid = options.grid || starts.is_empty();
    if let (true, Some(init)) = (need_grid, options.initial) {
        if let Some(found) = refine(model, poses, init, options) {
            if dof > 0 && found.1 <= WARM_FIT_RATIO * dof as f64 {
                need_grid = false;
            }
            best = Some(found);
        }
        starts.clear();
    }
    if need_grid {
        starts.extend(grid_starts(model, poses, options, 2));
    }
    for s in starts {
        let Some(found) = refine(model, poses, s, options) else {
            continue;
        };
        if best.as_ref().is_none_or(|b| found.1 < b.1) {
            best = Some(found);
        }
    }
    let (x, cost, iterations) = best.ok_or(EstimateError::NonFinite)?;
    let normal = model.normal(&x, poses, false);
    let covariance = marginal_covariance(&normal.h)?;
    let offsets = Joints::new(x[0], x[1], x[2]);
    Ok(Estimate {
        offsets,
        psi: model
            .full_matrix
            .then(|| crate::experiment::wrap_angle(x[3])),
        covariance: matrix_to_rows(&covariance),
        sigma: Joints::new(
            covariance[(0, 0)].sqrt(),
            covariance[(1, 1)].sqrt(),
            covariance[(2, 2)].sqrt(),
        ),
        chi_square: cost,
        dof: normal.residuals.saturating_sub(model.parameter_count()),
        iterations,
    })
}

/// Inverts the information matrix and keeps the offsets' block (psi marginalised).
/// Refuses a matrix whose condition number (estimated from its Cholesky factor) passes 1e12.
pub(crate) fn marginal_covariance(h: &Matrix4<f64>) -> Result<Matrix3<f64>, EstimateError> {
    let chol = h.cholesky().ok_or(EstimateError::NotIdentifiable {
        condition: f64::INFINITY,
    })?;
    let l = chol.l_dirty();
    let (lo, hi) = (0..4).fold((f64::INFINITY, 0.0f64), |(lo, hi), i| {
        let d = l[(i, i)] * l[(i, i)];
        (lo.min(d), hi.max(d))
    });
    let condition = if lo > 0.0 { hi / lo } else { f64::INFINITY };
    if condition.is_nan() || condition > 1e12 {
        return Err(EstimateError::NotIdentifiable { condition });
    }
    let inv = chol.inverse();
    let c = inv.fixed_view::<3, 3>(0, 0).into_owned();
    if c.iter().all(|v| v.is_finite()) && (0..3).all(|i| c[(i, i)] > 0.0) {
        Ok(c)
    } else {
        Err(EstimateError::NotIdentifiable { condition })
    }
}

/// Chi-square per degree of freedom under which a warm start's fit is accepted as global.
const WARM_FIT_RATIO: f64 = 3.0;

/// LM from one start (psi profiled first); `None` when it diverges.
fn refine(
    model: &MeasurementModel,
    poses: &[PoseData],
    s: Joints,
    options: &LmOptions,
) -> Option<(Vector4<f64>, f64, usize)> {
    let (psi, _) = model.profile_psi(s, poses);
    let x0 = Vector4::new(s.tilt, s.swing, s.pan, psi);
    let (x, cost, it) = levenberg_marquardt(model, poses, x0, options.max_iterations);
    (cost.is_finite() && x.iter().all(|v| v.is_finite())).then_some((x, cost, it))
}

/// The neck's model over its poses as a [`LeastSquares`] problem.
struct NeckProblem<'a> {
    model: &'a MeasurementModel,
    poses: &'a [PoseData],
}

impl LeastSquares for NeckProblem<'_> {
    fn normal(&self, x: &DVector<f64>) -> (DMatrix<f64>, DVector<f64>, f64) {
        let n = self
            .model
            .normal(&Vector4::from_column_slice(x.as_slice()), self.poses, false);
        (
            DMatrix::from_column_slice(4, 4, n.h.as_slice()),
            DVector::from_column_slice(n.g.as_slice()),
            n.cost,
        )
    }

    fn cost(&self, x: &DVector<f64>) -> f64 {
        let x = Vector4::from_column_slice(x.as_slice());
        self.model.normal(&x, self.poses, true).cost
    }
}

fn levenberg_marquardt(
    model: &MeasurementModel,
    poses: &[PoseData],
    x: Vector4<f64>,
    max_iterations: usize,
) -> (Vector4<f64>, f64, usize) {
    let problem = NeckProblem { model, poses };
    let (x, cost, it) = solver::levenberg_marquardt(
        &problem,
        DVector::from_column_slice(x.as_slice()),
        max_iterations,
    );
    (Vector4::from_column_slice(x.as_slice()), cost, it)
}

/// The best few points of a grid over the offsets' prior box (psi profiled out).
fn grid_starts(
    model: &MeasurementModel,
    poses: &[PoseData],
    options: &LmOptions,
    keep: usize,
) -> Vec<Joints> {
    let w = options.prior_half_width;
    let steps = ((2.0 * w / options.grid_step).round() as usize).max(1);
    let at = |i: usize| -w + 2.0 * w * i as f64 / steps as f64;
    let mut scored: Vec<(f64, Joints)> = Vec::with_capacity((steps + 1).pow(3));
    for i in 0..=steps {
        for j in 0..=steps {
            for k in 0..=steps {
                let o = Joints::new(at(i), at(j), at(k));
                let (_, cost) = model.profile_psi(o, poses);
                scored.push((cost, o));
            }
        }
    }
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<Joints> = Vec::new();
    for (_, o) in scored {
        if out
            .iter()
            .all(|p| (*p - o).max_abs() > 2.5 * options.grid_step)
        {
            out.push(o);
            if out.len() == keep {
                break;
            }
        }
    }
    out
}
