//! Designed poses (ours): each probe pose is the one, inside the joint limits, that most
//! shrinks the Cramér-Rao bound given the poses so far at the current estimate. The offsets
//! are the model-based estimate over every pose; the run ends by moving to the estimated zero
//! and verifying that the head is upright there.

use super::{MethodConfig, Plan, PlanEstimate, Planner, Step, verify_verdict};
use crate::estimate::PoseDesigner;
use crate::{Joints, Method, PoseMeasurement, Verdict};

/// Candidate grid levels per joint for the design.
const LEVELS: usize = 5;

/// Planner of the designed-pose method.
#[derive(Clone, Debug)]
pub struct Designed {
    config: MethodConfig,
    designer: PoseDesigner,
    estimate: Option<PlanEstimate>,
    verifying: bool,
}

impl Designed {
    pub fn new(config: &MethodConfig) -> Self {
        Designed {
            designer: PoseDesigner::new(config.measurement_model(), &config.limits, LEVELS),
            config: config.clone(),
            estimate: None,
            verifying: false,
        }
    }

    fn update_estimate(&mut self, poses: &[PoseMeasurement], global: bool) {
        if poses.len() < 2 {
            return;
        }
        let warm = self.estimate.as_ref().map(|e| e.offsets);
        let result = match (global, warm) {
            (false, Some(w)) => self.config.tracked_estimate(poses, w),
            _ => self.config.model_estimate(poses, warm),
        };
        if let Ok(e) = result {
            self.estimate = Some(PlanEstimate::from(&e));
        }
    }
}

impl Planner for Designed {
    fn method(&self) -> Method {
        Method::Designed
    }

    fn plan(&mut self, poses: &[PoseMeasurement], moves: usize) -> Plan {
        let last = &poses[poses.len() - 1];
        if self.verifying {
            self.update_estimate(poses, true);
            return Plan {
                step: Step::Finish,
                estimate: self.estimate.clone(),
                verdict: verify_verdict(&self.config, last, "designed"),
            };
        }
        self.update_estimate(poses, self.estimate.is_none());
        if moves + 1 < self.config.max_moves {
            let var = self.config.noise.entry_variance(self.config.imu).max(1e-12);
            let weight = self.config.samples_per_pose.max(1) as f64 / var;
            let visited: Vec<(Joints, f64)> = poses
                .iter()
                .map(|p| (p.encoders, p.samples as f64 / var))
                .collect();
            let guess = self.estimate.as_ref().map_or(Joints::ZERO, |e| e.offsets);
            let target = self.designer.next(guess, &visited, weight);
            return Plan {
                step: Step::MoveTo(target),
                estimate: self.estimate.clone(),
                verdict: Verdict::running(format!(
                    "designed probe pose {} of {}",
                    moves + 1,
                    self.config.max_moves - 1
                )),
            };
        }
        self.update_estimate(poses, true);
        match &self.estimate {
            Some(e) => {
                self.verifying = true;
                Plan {
                    step: Step::MoveTo(self.config.limits.clamp(-e.offsets)),
                    estimate: self.estimate.clone(),
                    verdict: Verdict::running("moving to the estimated zero to verify"),
                }
            }
            None => Plan {
                step: Step::Finish,
                estimate: None,
                verdict: Verdict::Failed {
                    reason: "the designed poses do not determine the offsets".into(),
                },
            },
        }
    }
}
