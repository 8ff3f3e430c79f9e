//! The extended estimator: weighted nonlinear least squares over every pose for the selected
//! parameters (the others held at given values), with optional Gaussian priors, solved by
//! Levenberg-Marquardt; its covariance, and a refusal when the poses cannot identify what
//! was asked.

use super::model::{ExtendedModel, ExtendedPose, M15, Normal, V15};
use super::{Identifiability, PARAMETERS, Parameter, Prior, split_vector};
use crate::Joints;
use serde::{Deserialize, Serialize};

/// What to estimate and how.
#[derive(Clone, Debug, PartialEq)]
pub struct FitOptions {
    /// Which slots are estimated; the others stay at the start's values.
    pub free: [bool; PARAMETERS],
    /// Gaussian priors on any slots, added to the information.
    pub priors: Vec<Prior>,
    /// Levenberg-Marquardt iterations before giving up.
    pub max_iterations: usize,
}

impl FitOptions {
    /// Estimates the slots marked `free`, with no priors and 200 iterations at most.
    pub fn new(free: [bool; PARAMETERS]) -> Self {
        FitOptions {
            free,
            priors: Vec::new(),
            max_iterations: 200,
        }
    }

    fn free_parameters(&self) -> Vec<Parameter> {
        (0..PARAMETERS)
            .filter(|&i| self.free[i])
            .map(Parameter::at)
            .collect()
    }
}

/// The extended estimate with its uncertainty.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExtendedEstimate {
    /// Every slot's value (the fixed ones as given), in slot order.
    pub values: [f64; PARAMETERS],
    /// The slots estimated.
    pub free: Vec<Parameter>,
    /// 1-sigma of every estimated slot (0 for fixed ones), from the inverse information
    /// (priors included).
    pub sigma: [f64; PARAMETERS],
    /// The offsets `theta0` (the head's zero, radians), every nuisance marginalised.
    pub offsets: Joints,
    /// The offsets' covariance (rad², rows and columns tilt, swing, pan).
    pub offsets_covariance: [[f64; 3]; 3],
    /// Weighted sum of squared residuals at the optimum (priors excluded).
    pub chi_square: f64,
    /// Residual count minus estimated parameters.
    pub dof: usize,
    /// Levenberg-Marquardt iterations taken.
    pub iterations: usize,
    /// What the poses could and could not tell apart, at the optimum.
    pub identifiability: Identifiability,
}

impl ExtendedEstimate {
    /// Every slot's value as the parameter vector.
    pub fn vector(&self) -> V15 {
        V15::from_column_slice(&self.values)
    }

    /// 1-sigma of each offset.
    pub fn offsets_sigma(&self) -> Joints {
        Joints::new(self.sigma[0], self.sigma[1], self.sigma[2])
    }

    /// The error sources part of the estimate.
    pub fn sources(&self) -> super::ErrorSources {
        split_vector(&self.vector()).1
    }
}

/// Why the extended estimator gives no estimate. None is the caller's bug; they describe the
/// data or the design.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FitError {
    /// No pose at all.
    #[error("no poses to estimate from")]
    NoPoses,
    /// The poses cannot separate some of the parameters asked for.
    #[error("the poses cannot identify the parameters asked for: {}", .0.summary())]
    NotIdentifiable(Identifiability),
    /// The iteration produced a non-finite value.
    #[error("the estimate diverged to a non-finite value")]
    NonFinite,
    /// A pose lacks what the model needs.
    #[error(transparent)]
    Pose(#[from] super::model::PoseError),
}

fn add_priors(n: &mut Normal, x: &V15, priors: &[Prior]) {
    for p in priors {
        let i = p.parameter.index();
        let w = 1.0 / (p.sigma * p.sigma);
        let d = x[i] - p.mean;
        n.cost += w * d * d;
        n.h[(i, i)] += w;
        n.g[i] += w * d;
    }
}

fn prior_cost(x: &V15, priors: &[Prior]) -> f64 {
    priors
        .iter()
        .map(|p| ((x[p.parameter.index()] - p.mean) / p.sigma).powi(2))
        .sum()
}

/// Levenberg-Marquardt from `start` for the free slots of `options`.
pub fn estimate_extended(
    model: &ExtendedModel,
    poses: &[ExtendedPose],
    start: &V15,
    options: &FitOptions,
) -> Result<ExtendedEstimate, FitError> {
    if poses.is_empty() {
        return Err(FitError::NoPoses);
    }
    let free = options.free_parameters();
    let normal = |x: &V15, cost_only: bool| {
        let mut n = model.normal(x, poses, &options.free, cost_only);
        if cost_only {
            n.cost += prior_cost(x, &options.priors);
        } else {
            add_priors(&mut n, x, &options.priors);
        }
        n
    };
    let mut x = *start;
    let mut n = normal(&x, false);
    let first = Identifiability::of(&n.h, &free);
    if !first.identifiable() {
        return Err(FitError::NotIdentifiable(first));
    }
    let mut lambda = 1e-4;
    let mut it = 0;
    while it < options.max_iterations {
        it += 1;
        let mut a = n.h;
        for i in 0..PARAMETERS {
            a[(i, i)] += lambda * n.h[(i, i)].max(1e-12);
        }
        let Some(delta) = a.cholesky().map(|c| c.solve(&(-n.g))) else {
            lambda *= 10.0;
            if lambda > 1e12 {
                break;
            }
            continue;
        };
        let candidate = x + delta;
        let cost = normal(&candidate, true).cost;
        if cost.is_finite() && cost <= n.cost {
            let decrease = n.cost - cost;
            x = candidate;
            n = normal(&x, false);
            lambda = (lambda / 5.0).max(1e-15);
            if delta.norm() <= 1e-15 * (1.0 + x.norm()) || decrease <= 1e-18 * (1.0 + n.cost) {
                break;
            }
        } else {
            lambda *= 4.0;
            if lambda > 1e12 {
                break;
            }
        }
    }
    if !(x.iter().all(|v| v.is_finite()) && n.cost.is_finite()) {
        return Err(FitError::NonFinite);
    }
    x[14] = crate::experiment::wrap_angle(x[14]);
    let n = normal(&x, false);
    let identifiability = Identifiability::of(&n.h, &free);
    if !identifiability.identifiable() {
        return Err(FitError::NotIdentifiable(identifiability));
    }
    let cov = covariance(&n.h).ok_or_else(|| FitError::NotIdentifiable(identifiability.clone()))?;
    let mut sigma = [0.0; PARAMETERS];
    for p in &free {
        let i = p.index();
        sigma[i] = cov[(i, i)].max(0.0).sqrt();
    }
    let mut oc = [[0.0; 3]; 3];
    for (r, row) in oc.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = cov[(r, c)];
        }
    }
    let data_cost = n.cost - prior_cost(&x, &options.priors);
    let mut values = [0.0; PARAMETERS];
    values.copy_from_slice(x.as_slice());
    Ok(ExtendedEstimate {
        values,
        offsets: Joints::new(x[0], x[1], x[2]),
        offsets_covariance: oc,
        sigma,
        chi_square: data_cost.max(0.0),
        dof: n.residuals.saturating_sub(free.len()),
        iterations: it,
        free,
        identifiability,
    })
}

/// The inverse of an information matrix, `None` when it is not positive definite.
pub(crate) fn covariance(h: &M15) -> Option<M15> {
    let inv = h.cholesky()?.inverse();
    inv.iter().all(|v| v.is_finite()).then_some(inv)
}
