//! The model-based methods' use of the extended model: the estimate from every pose (started
//! from the paper model's global estimate), its bound, and the check at the estimated zero.

use super::MethodConfig;
use crate::estimate::EstimateError;
use crate::extended::{
    ErrorSources, ExtendedEstimate, ExtendedModel, ExtendedPose, FitError, FitOptions, ModelError,
    PARAMETERS, Parameter, V15, estimate_extended, full_vector, offsets_bound,
};
use crate::{Joints, PoseMeasurement};

/// Why the extended estimate is missing.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ExtendedError {
    /// The configuration asks for what the IMU cannot give.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The paper model's estimate, the start, failed.
    #[error("no start for the extended model: {0}")]
    Start(#[from] EstimateError),
    /// The extended fit failed (e.g. the poses cannot identify the parameters).
    #[error(transparent)]
    Fit(#[from] FitError),
}

/// Chi-square per degree of freedom under which a warm start's fit is accepted as global.
const WARM_FIT_RATIO: f64 = 3.0;

impl MethodConfig {
    /// The extended measurement model for this head, IMU and noise.
    pub fn extended_model(&self) -> ExtendedModel {
        ExtendedModel::new(self.head, self.imu, &self.noise)
    }

    /// The slots the configured model estimates.
    pub fn free_slots(&self) -> [bool; PARAMETERS] {
        self.model.set.mask(self.imu)
    }

    /// The full parameter vector for `offsets` and `psi`, every error source at its prior
    /// mean (0 without priors) and the chest as configured.
    pub fn start_vector(&self, offsets: Joints, psi: Option<f64>) -> V15 {
        let mut x = full_vector(
            offsets,
            &ErrorSources::NONE,
            self.model.chest.tilt(),
            psi.unwrap_or(0.0),
        );
        for p in &self.model.priors {
            if !p.parameter.is_offset() && p.parameter != Parameter::Azimuth {
                x[p.parameter.index()] = p.mean;
            }
        }
        x
    }

    /// `(encoders, samples)` of every pose.
    pub fn visited(poses: &[PoseMeasurement]) -> Vec<(Joints, f64)> {
        poses
            .iter()
            .map(|p| (p.encoders, p.samples.max(1) as f64))
            .collect()
    }

    /// `(encoders, effective samples)` of every pose: what each is worth to the estimators
    /// once the encoders' tick is counted ([`MethodConfig::effective_samples`]).
    pub fn visited_effective(&self, poses: &[PoseMeasurement]) -> Vec<(Joints, f64)> {
        poses
            .iter()
            .map(|p| (p.encoders, self.effective_samples(p.samples)))
            .collect()
    }

    /// The extended estimate from every pose: from `warm` if its fit is as good as the noise
    /// allows, else (also) from the paper model's global estimate with no error sources.
    pub fn extended_estimate(
        &self,
        poses: &[PoseMeasurement],
        warm: Option<&V15>,
    ) -> Result<ExtendedEstimate, ExtendedError> {
        self.model.check(self.imu)?;
        let model = self.extended_model();
        let data: Vec<ExtendedPose> = poses
            .iter()
            .map(|m| {
                model.pose(m).map(|p| ExtendedPose {
                    samples: self.effective_samples(m.samples),
                    ..p
                })
            })
            .collect::<Result<_, _>>()
            .map_err(FitError::from)?;
        let options = FitOptions {
            priors: self.model.priors.clone(),
            ..FitOptions::new(self.free_slots())
        };
        let mut best: Option<ExtendedEstimate> = None;
        if let Some(w) = warm {
            match estimate_extended(&model, &data, w, &options) {
                Ok(e) => {
                    if e.dof > 0 && e.chi_square <= WARM_FIT_RATIO * e.dof as f64 {
                        return Ok(e);
                    }
                    best = Some(e);
                }
                Err(e @ FitError::NotIdentifiable(_)) => return Err(e.into()),
                Err(_) => {}
            }
        }
        let start = self.model_estimate(poses, None);
        let global = match start {
            Ok(s) => estimate_extended(
                &model,
                &data,
                &self.start_vector(s.offsets, s.psi),
                &options,
            )
            .map_err(ExtendedError::from),
            Err(e) => Err(e.into()),
        };
        match (best, global) {
            (Some(b), Ok(g)) => Ok(if g.chi_square < b.chi_square { g } else { b }),
            (Some(b), Err(_)) => Ok(b),
            (None, r) => r,
        }
    }

    /// The Cramér-Rao bound's 1-sigma on the offsets for `poses` at the parameters `x`
    /// (every estimated nuisance marginalised, priors included).
    pub fn extended_bound(&self, x: &V15, poses: &[PoseMeasurement]) -> Option<Joints> {
        let c = offsets_bound(
            &self.extended_model(),
            &self.free_slots(),
            x,
            &self.visited_effective(poses),
            &self.model.priors,
        )?;
        Some(Joints::new(
            c[(0, 0)].sqrt(),
            c[(1, 1)].sqrt(),
            c[(2, 2)].sqrt(),
        ))
    }
}
