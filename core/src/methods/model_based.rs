//! Pieces shared by the model-based methods: the estimate tracked pose by pose, and the
//! designed probe pose that shrinks the bound the most.

use super::{MethodConfig, PlanEstimate};
use crate::estimate::PoseDesigner;
use crate::{Joints, PoseMeasurement};

/// Candidate grid levels per joint for pose design.
const DESIGN_LEVELS: usize = 5;

/// The model-based estimate over every pose so far, kept warm between poses.
#[derive(Clone, Debug, Default)]
pub(crate) struct ModelTracker {
    estimate: Option<PlanEstimate>,
}

impl ModelTracker {
    /// Re-estimates from every pose: from the previous estimate only (cheap) unless `global`
    /// or there is none yet, then from a grid over the prior box too.
    pub fn update(&mut self, config: &MethodConfig, poses: &[PoseMeasurement], global: bool) {
        if poses.len() < 2 {
            return;
        }
        let warm = self.estimate.as_ref().map(|e| e.offsets);
        let result = match (global, warm) {
            (false, Some(w)) => config.tracked_estimate(poses, w),
            _ => config.model_estimate(poses, warm),
        };
        if let Ok(e) = result {
            self.estimate = Some(PlanEstimate::from(&e));
        }
    }

    pub fn estimate(&self) -> Option<&PlanEstimate> {
        self.estimate.as_ref()
    }

    /// Whether every joint's 1-sigma is already within the configured target.
    pub fn precise_enough(&self, config: &MethodConfig) -> bool {
        self.estimate
            .as_ref()
            .and_then(|e| e.sigma)
            .is_some_and(|s| s.max_abs() <= config.target_sigma)
    }
}

/// Greedy A-optimal probe poses inside the joint limits.
#[derive(Clone, Debug)]
pub(crate) struct ProbeDesign {
    designer: PoseDesigner,
}

impl ProbeDesign {
    pub fn new(config: &MethodConfig) -> Self {
        ProbeDesign {
            designer: PoseDesigner::new(config.measurement_model(), &config.limits, DESIGN_LEVELS),
        }
    }

    /// The next probe pose given every pose so far, at the current estimate (zero if none).
    pub fn next(
        &self,
        config: &MethodConfig,
        poses: &[PoseMeasurement],
        guess: Option<Joints>,
    ) -> Joints {
        let var = config.noise.entry_variance(config.imu).max(1e-12);
        let weight = config.samples_per_pose.max(1) as f64 / var;
        let visited: Vec<(Joints, f64)> = poses
            .iter()
            .map(|p| (p.encoders, p.samples as f64 / var))
            .collect();
        self.designer
            .next(guess.unwrap_or(Joints::ZERO), &visited, weight)
    }
}
