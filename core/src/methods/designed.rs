//! Designed poses (ours): each probe pose is the one, inside the joint limits, that most
//! shrinks the Cramér-Rao bound given the poses so far at the current estimate. The offsets
//! are the model-based estimate over every pose (the paper's model, or the extended one with
//! the IMU's error sources); the run ends, when the budget is spent or the uncertainty
//! reaches its target, by moving to the estimated zero and verifying there.
//!
//! With [`MethodConfig::time_optimal`], the poses *and* K per pose are chosen to bring the
//! head's zero to `target_sigma` in the fewest robot-seconds, and the run stops at the time
//! budget if it comes first, saying how far it got.

use super::honest::honest_verdict;
use super::model_based::{ModelTracker, Probe, ProbeDesign};
use super::{MethodConfig, Plan, Planner, Step, verify_estimate};
use crate::{Method, PoseMeasurement, Verdict};

/// Planner of the designed-pose method.
#[derive(Clone, Debug)]
pub struct Designed {
    config: MethodConfig,
    design: ProbeDesign,
    tracker: ModelTracker,
    verifying: bool,
    /// Why probing stopped early (the time budget), for the final verdict.
    stop_note: Option<String>,
}

impl Designed {
    /// A planner for `config` (the paper's model or the extended one, as `config.model` says).
    pub fn new(config: &MethodConfig) -> Self {
        Designed {
            design: ProbeDesign::new(config),
            config: config.clone(),
            tracker: ModelTracker::default(),
            verifying: false,
            stop_note: None,
        }
    }

    fn final_verdict(&self, poses: &[PoseMeasurement]) -> Verdict {
        let last = &poses[poses.len() - 1];
        let estimate = self.tracker.estimate();
        let verdict = verify_estimate(&self.config, last, estimate, "designed");
        let verdict = honest_verdict(&self.config, estimate, poses, verdict, "designed");
        match (&self.stop_note, verdict) {
            (Some(note), Verdict::Converged { reason }) => Verdict::Converged {
                reason: format!("{reason}; {note}"),
            },
            (Some(note), Verdict::NotConverged { reason }) => Verdict::NotConverged {
                reason: format!("{reason}; {note}"),
            },
            (_, v) => v,
        }
    }
}

impl Planner for Designed {
    fn method(&self) -> Method {
        Method::Designed
    }

    fn plan(&mut self, poses: &[PoseMeasurement], moves: usize) -> Plan {
        let first_estimate = self.tracker.estimate().is_none();
        if self.verifying {
            self.tracker.update(&self.config, poses, true);
            return Plan {
                step: Step::Finish,
                estimate: self.tracker.estimate().cloned(),
                verdict: self.final_verdict(poses),
            };
        }
        self.tracker.update(&self.config, poses, first_estimate);
        if moves + 1 < self.config.max_moves && !self.tracker.precise_enough(&self.config) {
            match self.design.next(&self.config, poses, &self.tracker) {
                Probe::At(target, samples) => {
                    let step = match samples {
                        Some(samples) => Step::Probe { target, samples },
                        None => Step::MoveTo(target),
                    };
                    return Plan {
                        step,
                        estimate: self.tracker.estimate().cloned(),
                        verdict: Verdict::running(format!(
                            "designed probe pose {} of at most {}",
                            moves + 1,
                            self.config.max_moves - 1
                        )),
                    };
                }
                Probe::OutOfTime(note) => self.stop_note = Some(note),
            }
        }
        self.tracker.update(&self.config, poses, true);
        let extended_missing = !self.config.model.is_paper()
            && self.tracker.estimate().is_none_or(|e| e.extended.is_none());
        if extended_missing {
            let why = self
                .tracker
                .extended_failure()
                .unwrap_or("no estimate")
                .to_string();
            let note = self
                .stop_note
                .as_deref()
                .map(|n| format!("; {n}"))
                .unwrap_or_default();
            return Plan {
                step: Step::Finish,
                estimate: None,
                verdict: Verdict::Failed {
                    reason: format!(
                        "the designed poses do not determine the {} model: {why}{note}",
                        self.config.model.set
                    ),
                },
            };
        }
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
