//! Pose design: choose the next probe pose, inside the joint limits, that shrinks the
//! Cramér-Rao bound the most (greedy A-optimal design on the current estimate).

use super::crb::fisher_information;
use super::lm::marginal_covariance;
use super::model::MeasurementModel;
use crate::{JointLimits, Joints};
use nalgebra::Matrix4;

/// A grid of `levels` values per joint spanning the limits (`levels >= 2`).
pub fn design_candidates(limits: &JointLimits, levels: usize) -> Vec<Joints> {
    let levels = levels.max(2);
    // Clamped: with asymmetric limits the last level can round one ulp past `hi`, and the
    // procedure then refuses its own move.
    let at = |i: usize, lo: f64, hi: f64| {
        (lo + (hi - lo) * i as f64 / (levels - 1) as f64).clamp(lo, hi)
    };
    let mut out = Vec::with_capacity(levels.pow(3));
    for i in 0..levels {
        for j in 0..levels {
            for k in 0..levels {
                out.push(Joints::new(
                    at(i, limits.min.tilt, limits.max.tilt),
                    at(j, limits.min.swing, limits.max.swing),
                    at(k, limits.min.pan, limits.max.pan),
                ));
            }
        }
    }
    out
}

/// Greedy sequential design over a fixed candidate set.
#[derive(Clone, Debug)]
pub struct PoseDesigner {
    model: MeasurementModel,
    candidates: Vec<Joints>,
}

impl PoseDesigner {
    /// A designer over a grid of `levels` values per joint spanning `limits` (`levels >= 2`).
    pub fn new(model: MeasurementModel, limits: &JointLimits, levels: usize) -> Self {
        PoseDesigner {
            model,
            candidates: design_candidates(limits, levels),
        }
    }

    /// The candidate poses (encoder displacements, radians) the designer picks from.
    pub fn candidates(&self) -> &[Joints] {
        &self.candidates
    }

    /// The candidate that minimises the trace of the bound once added to `visited`
    /// (`(encoders, weight)` pairs), assuming the offsets are `guess`.
    pub fn next(&self, guess: Joints, visited: &[(Joints, f64)], weight: f64) -> Joints {
        let base = fisher_information(&self.model, guess, visited)
            + Matrix4::identity() * (1e-6 * weight.max(1e-12));
        let mut best = (f64::INFINITY, self.candidates[0]);
        for &c in &self.candidates {
            let f = base + fisher_information(&self.model, guess, &[(c, weight)]);
            let score = marginal_covariance(&f).map_or(f64::INFINITY, |cov| cov.trace());
            if score < best.0 {
                best = (score, c);
            }
        }
        best.1
    }
}
