//! Designed poses (ours): each probe pose is the one, inside the joint limits, that most
//! shrinks the Cramér-Rao bound given the poses so far at the current estimate. The offsets
//! are the model-based estimate over every pose; the run ends, when the budget is spent or
//! the uncertainty reaches its target, by moving to the estimated zero and verifying that the
//! head is upright there.

use super::model_based::{ModelTracker, ProbeDesign};
use super::{MethodConfig, Plan, Planner, Step, verify_verdict};
use crate::{Method, PoseMeasurement, Verdict};

/// Planner of the designed-pose method.
#[derive(Clone, Debug)]
pub struct Designed {
    config: MethodConfig,
    design: ProbeDesign,
    tracker: ModelTracker,
    verifying: bool,
}

impl Designed {
    pub fn new(config: &MethodConfig) -> Self {
        Designed {
            design: ProbeDesign::new(config),
            config: config.clone(),
            tracker: ModelTracker::default(),
            verifying: false,
        }
    }
}

impl Planner for Designed {
    fn method(&self) -> Method {
        Method::Designed
    }

    fn plan(&mut self, poses: &[PoseMeasurement], moves: usize) -> Plan {
        let last = &poses[poses.len() - 1];
        let first_estimate = self.tracker.estimate().is_none();
        if self.verifying {
            self.tracker.update(&self.config, poses, true);
            return Plan {
                step: Step::Finish,
                estimate: self.tracker.estimate().cloned(),
                verdict: verify_verdict(&self.config, last, "designed"),
            };
        }
        self.tracker.update(&self.config, poses, first_estimate);
        if moves + 1 < self.config.max_moves && !self.tracker.precise_enough(&self.config) {
            let guess = self.tracker.estimate().map(|e| e.offsets);
            return Plan {
                step: Step::MoveTo(self.design.next(&self.config, poses, guess)),
                estimate: self.tracker.estimate().cloned(),
                verdict: Verdict::running(format!(
                    "designed probe pose {} of at most {}",
                    moves + 1,
                    self.config.max_moves - 1
                )),
            };
        }
        self.tracker.update(&self.config, poses, true);
        match self.tracker.estimate() {
            Some(e) => {
                self.verifying = true;
                Plan {
                    step: Step::MoveTo(self.config.limits.clamp(-e.offsets)),
                    estimate: Some(e.clone()),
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
