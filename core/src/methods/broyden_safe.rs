//! Broyden's method made safe and convergent under noise (ours).
//!
//! The same closed loop as the paper's, with: a trust radius on each step; targets kept
//! inside the joint limits; a step that raises the residual rejected and backtracked;
//! secant updates only over steps long enough to rise above the noise; the Jacobian rebuilt
//! when its condition degrades (from the model fitted to every pose so far, or from two small
//! probe moves before there is one); K-sample averaging (the procedure's); a stop at the noise
//! floor. The loop only brings the head upright; the offsets are the model-based estimate over
//! every pose. Moves left after the loop go to designed probe poses until the uncertainty
//! reaches its target, and the run ends with a move to the estimated zero and a verifying
//! measurement. When the loop cannot converge it says why.
//!
//! With an extended model ([`MethodConfig::model`], the automatic one for a real IMU) the
//! secant steps still drive the head toward upright as the IMU sees it, and the offsets, the
//! IMU's error sources and their sigmas are the extended fit over the same samples; the
//! designed probes are then the extended model's poses for the head's zero.

use super::broyden::{analytic_jacobian, broyden_update, residual_of};
use super::honest::honest_verdict;
use super::model_based::{ModelTracker, Probe, ProbeDesign};
use super::{MethodConfig, Plan, Planner, Step, verify_estimate};
use crate::{Joints, Method, PoseMeasurement, Verdict};
use nalgebra::{Matrix2, Vector2};

/// Condition number of `B` beyond which it is rebuilt.
const MAX_CONDITION: f64 = 25.0;
/// Consecutive rejected steps before the loop gives up.
const MAX_REJECTIONS: usize = 3;
/// Size of a probe move for a Jacobian rebuilt by finite differences (radians).
const PROBE: f64 = 0.15;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// The closed loop towards upright.
    Loop,
    /// Probing joint 0 then joint 1 from a base pose to rebuild `B`.
    Probe {
        base: usize,
        joint: usize,
    },
    /// Upright (or stuck): designed probes to pin the offsets down.
    Refine,
    Verify,
}

/// Planner of the safeguarded Broyden method.
#[derive(Clone, Debug)]
pub struct SafeBroyden {
    config: MethodConfig,
    b: Matrix2<f64>,
    trust: f64,
    /// Index of the pose with the lowest residual so far.
    best: usize,
    rejections: usize,
    phase: Phase,
    tracker: ModelTracker,
    design: ProbeDesign,
    /// Why the loop ended, for the final verdict.
    loop_outcome: Option<String>,
}

impl SafeBroyden {
    /// A planner for `config`.
    pub fn new(config: &MethodConfig) -> Self {
        SafeBroyden {
            config: config.clone(),
            b: analytic_jacobian(config, Joints::ZERO),
            trust: config.trust_radius,
            best: 0,
            rejections: 0,
            phase: Phase::Loop,
            tracker: ModelTracker::default(),
            design: ProbeDesign::new(config),
            loop_outcome: None,
        }
    }

    fn plan_move(&self, target: Joints, reason: String) -> Plan {
        Plan {
            step: Step::MoveTo(target),
            estimate: self.tracker.estimate().cloned(),
            verdict: Verdict::running(reason),
        }
    }

    /// Ends the loop: designed probes while moves are left and the estimate is imprecise,
    /// then the move to the estimated zero.
    fn refine(&mut self, poses: &[PoseMeasurement], moves: usize) -> Plan {
        self.phase = Phase::Refine;
        let outcome = self.loop_outcome.clone().unwrap_or_default();
        if moves + 1 < self.config.max_moves && !self.tracker.precise_enough(&self.config) {
            // The paper model's A-optimal pose, or the extended model's pose for the head's
            // zero (time-optimal with its K, when so configured).
            let why = format!("{outcome}; designed probe to pin the offsets down");
            match self.design.next(&self.config, poses, &self.tracker) {
                Probe::At(target, None) => return self.plan_move(target, why),
                Probe::At(target, Some(samples)) => {
                    return Plan {
                        step: Step::Probe { target, samples },
                        estimate: self.tracker.estimate().cloned(),
                        verdict: Verdict::running(why),
                    };
                }
                Probe::OutOfTime(note) => {
                    self.loop_outcome = Some(format!("{outcome}; {note}"));
                }
            }
        }
        let outcome = self.loop_outcome.clone().unwrap_or_default();
        self.tracker.update(&self.config, poses, true);
        if !self.config.model.is_paper()
            && self.tracker.estimate().is_none_or(|e| e.extended.is_none())
        {
            let why = self.tracker.extended_failure().unwrap_or("no estimate");
            return Plan {
                step: Step::Finish,
                estimate: None,
                verdict: Verdict::Failed {
                    reason: format!(
                        "{outcome}, but the poses do not determine the {} model: {why}",
                        self.config.model.set
                    ),
                },
            };
        }
        match self.tracker.estimate() {
            Some(e) => {
                self.phase = Phase::Verify;
                let target = self.config.limits.clamp(-e.offsets);
                self.plan_move(
                    target,
                    format!("{outcome}; moving to the estimated zero to verify"),
                )
            }
            None => Plan {
                step: Step::Finish,
                estimate: None,
                verdict: Verdict::NotConverged {
                    reason: format!("{outcome}, but the poses do not determine the offsets"),
                },
            },
        }
    }

    fn end_loop(&mut self, poses: &[PoseMeasurement], moves: usize, outcome: String) -> Plan {
        self.loop_outcome = Some(outcome);
        self.refine(poses, moves)
    }

    fn condition(&self) -> f64 {
        let sv = self.b.singular_values();
        let (hi, lo) = (sv.max(), sv.min());
        if lo > 0.0 { hi / lo } else { f64::INFINITY }
    }

    /// One step of the safeguarded loop.
    fn closed_loop(&mut self, poses: &[PoseMeasurement], moves: usize) -> Plan {
        let n = poses.len();
        let last = &poses[n - 1];
        let r = residual_of(&self.config, last);
        let floor = self.config.noise_floor();
        let sigma_r = self.config.residual_sigma();

        if let Phase::Probe { base, joint } = self.phase {
            let rb = residual_of(&self.config, &poses[base]);
            let d = last.encoders - poses[base].encoders;
            let h = if joint == 0 { d.tilt } else { d.swing };
            if h.abs() > 1e-6 {
                self.b.set_column(joint, &((r - rb) / h));
            }
            if joint == 0 {
                self.phase = Phase::Probe { base, joint: 1 };
                let target = self
                    .config
                    .limits
                    .clamp(poses[base].encoders + Joints::new(0.0, PROBE, 0.0));
                return self.plan_move(target, "rebuilding the Jacobian: probing swing".into());
            }
            self.phase = Phase::Loop;
        } else if n >= 2 {
            // Secant update, only over a step that rises above the noise.
            let prev = &poses[n - 2];
            let d = last.encoders - prev.encoders;
            let s = Vector2::new(d.tilt, d.swing);
            if s.norm() > 4.0 * sigma_r {
                broyden_update(&mut self.b, s, r - residual_of(&self.config, prev));
            }
        }

        let best_r = residual_of(&self.config, &poses[self.best]).norm();
        let rn = r.norm();
        if n > 1 && rn <= best_r {
            self.best = n - 1;
            self.rejections = 0;
            self.trust = (self.trust * 1.5).min(self.config.trust_radius);
        }
        if rn <= floor {
            let said = if self.config.model.is_paper() {
                format!("upright within the noise floor ({rn:.4} <= {floor:.4})")
            } else {
                format!(
                    "the IMU reads upright within the noise floor ({rn:.4} <= {floor:.4}); the offsets come from the extended fit over every pose"
                )
            };
            return self.end_loop(poses, moves, said);
        }
        // Keep one move for the verification at the estimated zero.
        if moves + 1 >= self.config.max_moves {
            return self.end_loop(
                poses,
                moves,
                if self.config.model.is_paper() {
                    format!("move budget spent with the residual at {:.4}, above the noise floor {floor:.4}", best_r.min(rn))
                } else {
                    format!("the loop's moves are spent with the IMU's reading {:.4} from upright (noise floor {floor:.4}); the offsets come from the extended fit over every pose", best_r.min(rn))
                },
            );
        }
        if n > 1 && self.best != n - 1 && rn > best_r + 2.0 * sigma_r {
            self.rejections += 1;
            self.trust *= 0.5;
            if self.rejections >= MAX_REJECTIONS {
                let why = if self.config.model.is_paper() {
                    format!(
                        "the residual rose after {MAX_REJECTIONS} backtracked steps: the Jacobian does not match the head (check the joint axes, the mount, or an obstruction)"
                    )
                } else {
                    format!(
                        "the secant steps stopped bringing the IMU's reading closer to upright after {MAX_REJECTIONS} backtracked steps (residual {:.4}, noise floor {floor:.4}): with a real IMU its mount and bias keep it from reading exactly upright, and the loop only steers; the offsets come from the extended fit over every pose",
                        best_r.min(rn)
                    )
                };
                return self.end_loop(poses, moves, why);
            }
            let best_pose = poses[self.best].encoders;
            let target = self
                .config
                .limits
                .clamp(best_pose + (last.encoders - best_pose) * 0.5);
            return self.plan_move(
                target,
                format!("step rejected: residual rose from {best_r:.4} to {rn:.4}; backtracking, trust radius {:.3} rad", self.trust),
            );
        }

        // Rebuild a degraded Jacobian: from the model when there is one, else by probing.
        let cond = self.condition();
        let b0 = analytic_jacobian(&self.config, Joints::ZERO);
        if cond.is_nan() || cond > MAX_CONDITION || self.b.determinant() * b0.determinant() <= 0.0 {
            match self.tracker.estimate() {
                Some(e) => self.b = analytic_jacobian(&self.config, last.encoders + e.offsets),
                None if moves + 3 < self.config.max_moves => {
                    self.phase = Phase::Probe {
                        base: n - 1,
                        joint: 0,
                    };
                    let target = self
                        .config
                        .limits
                        .clamp(last.encoders + Joints::new(PROBE, 0.0, 0.0));
                    return self.plan_move(
                        target,
                        format!(
                            "Jacobian degraded (condition {cond:.1}); probing tilt to rebuild it"
                        ),
                    );
                }
                None => self.b = b0,
            }
        }

        let base = poses[self.best].encoders;
        let rb = residual_of(&self.config, &poses[self.best]);
        let Some(mut step) = self.b.try_inverse().map(|bi| bi * -rb) else {
            return self.end_loop(poses, moves, "the Jacobian is singular".into());
        };
        if step.norm() > self.trust {
            step *= self.trust / step.norm();
        }
        let wanted = base + Joints::new(step[0], step[1], 0.0);
        let target = self.config.limits.clamp(wanted);
        if (target - wanted).max_abs() > 1e-9 && (target - base).norm() < 1e-3 {
            return self.end_loop(
                poses,
                moves,
                format!("blocked by a joint limit at {target:.3}: the zero lies beyond the limits, or the offset is larger than assumed"),
            );
        }
        let step = (target - base).norm();
        let said = if self.config.model.is_paper() {
            format!("residual {rn:.4} (noise floor {floor:.4}); step {step:.3} rad")
        } else {
            format!(
                "secant step of {step:.3} rad toward upright as the IMU reads it (residual {rn:.4}, noise floor {floor:.4}); the extended fit over every pose gives the offsets"
            )
        };
        self.plan_move(target, said)
    }
}

impl Planner for SafeBroyden {
    fn method(&self) -> Method {
        Method::BroydenSafe
    }

    fn plan(&mut self, poses: &[PoseMeasurement], moves: usize) -> Plan {
        let first_estimate = self.tracker.estimate().is_none();
        match self.phase {
            Phase::Verify => {
                self.tracker.update(&self.config, poses, true);
                let last = &poses[poses.len() - 1];
                let estimate = self.tracker.estimate();
                let verdict = verify_estimate(&self.config, last, estimate, "broyden-safe");
                let mut verdict = honest_verdict(
                    &self.config,
                    self.tracker.estimate(),
                    poses,
                    verdict,
                    "broyden-safe",
                );
                if let (
                    Some(outcome),
                    Verdict::Converged { reason }
                    | Verdict::NotConverged { reason }
                    | Verdict::Misfit { reason, .. },
                ) = (&self.loop_outcome, &mut verdict)
                {
                    reason.push_str(&format!("; closed loop: {outcome}"));
                }
                Plan {
                    step: Step::Finish,
                    estimate: self.tracker.estimate().cloned(),
                    verdict,
                }
            }
            Phase::Refine => {
                self.tracker.update(&self.config, poses, first_estimate);
                self.refine(poses, moves)
            }
            Phase::Loop | Phase::Probe { .. } => {
                self.tracker.update(&self.config, poses, first_estimate);
                self.closed_loop(poses, moves)
            }
        }
    }
}
