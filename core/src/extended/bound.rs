//! The planner's view of the bound: the inverse information, updated pose by pose in
//! closed form (Woodbury's identity and the determinant lemma), and whether the data alone
//! identify every parameter yet.

use super::model::M15;
use super::{PARAMETERS, Parameter};
use nalgebra::{Matrix3, SMatrix};

/// One sample's information at a candidate, as a factor `U` with `I = U Uᵀ`.
pub(super) type Factor = SMatrix<f64, PARAMETERS, 9>;

/// The bound's state during planning: the inverse information (design prior included
/// while needed), and the data's own information, which must identify every free slot
/// before a plan may count as done (the estimator refuses otherwise).
#[derive(Clone)]
pub(super) struct Bound {
    pub cov: M15,
    pub data: M15,
    pub identified: bool,
}

/// What adding some samples at a candidate would do.
pub(super) struct After {
    /// The offsets' variances.
    pub variance: [f64; 3],
    /// `ln det(I + k Uᵀ C U)`: the drop of the log-determinant of the whole covariance
    /// (every parameter), the D-optimal criterion.
    pub log_det_gain: f64,
}

impl Bound {
    pub fn new(info: &M15, data: M15, parameters: &[Parameter]) -> Option<Self> {
        let cov = info.cholesky()?.inverse();
        let identified = identified(&data, parameters);
        cov.iter().all(|v| v.is_finite()).then_some(Bound {
            cov,
            data,
            identified,
        })
    }

    pub fn offsets_variance(&self) -> [f64; 3] {
        [self.cov[(0, 0)], self.cov[(1, 1)], self.cov[(2, 2)]]
    }

    /// The effect of adding `k` samples with factor `u` (Woodbury, determinant lemma).
    pub fn after(&self, u: &Factor, k: f64) -> After {
        let g = self.cov * u;
        let s = u.transpose() * g;
        let mut a = s;
        for i in 0..9 {
            a[(i, i)] += 1.0 / k;
        }
        let Some(chol) = a.cholesky() else {
            return After {
                variance: self.offsets_variance(),
                log_det_gain: 0.0,
            };
        };
        let l = chol.l_dirty();
        let log_det_gain = (0..9).map(|i| (k * l[(i, i)] * l[(i, i)]).ln()).sum();
        let inv = chol.inverse();
        let top = g.fixed_rows::<3>(0).into_owned();
        let reduce: Matrix3<f64> = top * inv * top.transpose();
        let v = self.offsets_variance();
        After {
            variance: [
                v[0] - reduce[(0, 0)],
                v[1] - reduce[(1, 1)],
                v[2] - reduce[(2, 2)],
            ],
            log_det_gain,
        }
    }

    /// Whether the data would identify every free slot after adding `k` samples at `u`.
    pub fn identified_after(&self, u: &Factor, k: f64, parameters: &[Parameter]) -> bool {
        self.identified || identified(&(self.data + u * u.transpose() * k), parameters)
    }

    /// Adds `k` samples with factor `u` for good.
    pub fn add(&mut self, u: &Factor, k: f64, parameters: &[Parameter]) {
        let g = self.cov * u;
        let mut a = u.transpose() * g;
        for i in 0..9 {
            a[(i, i)] += 1.0 / k;
        }
        if let Some(inv) = a.cholesky().map(|c| c.inverse()) {
            self.cov -= g * inv * g.transpose();
            self.cov = (self.cov + self.cov.transpose()) * 0.5;
        }
        self.data += u * u.transpose() * k;
        if !self.identified {
            self.identified = identified(&self.data, parameters);
        }
    }
}

/// Whether `info` identifies every one of `parameters` (the estimator's own test). A
/// Cholesky factor of the scaled matrix rules out most non-identifiable cases cheaply: its
/// smallest pivot is never below the smallest eigenvalue.
pub(super) fn identified(info: &M15, parameters: &[Parameter]) -> bool {
    let mut scaled = *info;
    let d: Vec<f64> = (0..PARAMETERS).map(|i| info[(i, i)]).collect();
    let top = parameters.iter().map(|p| d[p.index()]).fold(0.0, f64::max);
    let mut on = [false; PARAMETERS];
    for p in parameters {
        let i = p.index();
        if !(d[i].is_finite() && d[i] > super::identify::NOT_SEPARABLE * top) {
            return false;
        }
        on[i] = true;
    }
    for i in 0..PARAMETERS {
        for j in 0..PARAMETERS {
            scaled[(i, j)] = match (on[i], on[j]) {
                (true, true) => info[(i, j)] / (d[i] * d[j]).sqrt(),
                _ => f64::from(i == j),
            };
        }
    }
    let Some(chol) = scaled.cholesky() else {
        return false;
    };
    let l = chol.l_dirty();
    if (0..PARAMETERS).any(|i| l[(i, i)] * l[(i, i)] < super::identify::NOT_SEPARABLE) {
        return false;
    }
    super::Identifiability::of(info, parameters).identifiable()
}
