//! Broyden's method made safe and convergent under noise (ours).
//!
//! The same closed loop as the paper's, with: a trust radius on each step; targets kept
//! inside the joint limits; a step that raises the residual rejected and backtracked;
//! secant updates only over steps long enough to rise above the noise; the Jacobian rebuilt
//! when its condition degrades (from the model fitted to every pose so far, or from two small
//! probe moves before there is one); K-sample averaging (the procedure's); a stop at the noise
//! floor. The offsets are the model-based estimate over every pose, and the run ends with a
//! move to that zero and a verifying measurement. When it cannot converge it says why.

use super::broyden::{analytic_jacobian, broyden_update, residual_of};
use super::{MethodConfig, Plan, PlanEstimate, Planner, Step, verify_verdict};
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
    Loop,
    /// Probing joint 0 then joint 1 from a base pose to rebuild `B`.
    Probe {
        base: usize,
        joint: usize,
    },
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
    estimate: Option<PlanEstimate>,
    note: Option<String>,
}

impl SafeBroyden {
    pub fn new(config: &MethodConfig) -> Self {
        SafeBroyden {
            config: config.clone(),
            b: analytic_jacobian(config, Joints::ZERO),
            trust: config.trust_radius,
            best: 0,
            rejections: 0,
            phase: Phase::Loop,
            estimate: None,
            note: None,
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

    fn plan_move(&self, target: Joints, reason: String) -> Plan {
        Plan {
            step: Step::MoveTo(target),
            estimate: self.estimate.clone(),
            verdict: Verdict::running(reason),
        }
    }

    fn verify_or_finish(&mut self, poses: &[PoseMeasurement], why: &str) -> Plan {
        self.update_estimate(poses, true);
        match &self.estimate {
            Some(e) => {
                self.phase = Phase::Verify;
                let target = self.config.limits.clamp(-e.offsets);
                self.plan_move(
                    target,
                    format!("{why}; moving to the estimated zero to verify"),
                )
            }
            None => Plan {
                step: Step::Finish,
                estimate: None,
                verdict: Verdict::NotConverged {
                    reason: format!("{why}, but the poses do not determine the offsets"),
                },
            },
        }
    }

    fn condition(&self) -> f64 {
        let sv = self.b.singular_values();
        if sv[1] > 0.0 {
            sv[0] / sv[1]
        } else {
            f64::INFINITY
        }
    }
}

impl Planner for SafeBroyden {
    fn method(&self) -> Method {
        Method::BroydenSafe
    }

    fn plan(&mut self, poses: &[PoseMeasurement], moves: usize) -> Plan {
        let n = poses.len();
        let last = &poses[n - 1];
        let r = residual_of(&self.config, last);
        let floor = self.config.noise_floor();
        let sigma_r = self.config.residual_sigma();

        if self.phase == Phase::Verify {
            self.update_estimate(poses, true);
            let mut verdict = verify_verdict(&self.config, last, "broyden-safe");
            if let (Some(note), Verdict::NotConverged { reason }) = (&self.note, &mut verdict) {
                reason.push_str(&format!("; {note}"));
            }
            return Plan {
                step: Step::Finish,
                estimate: self.estimate.clone(),
                verdict,
            };
        }
        self.update_estimate(poses, self.estimate.is_none());

        // Probe moves that rebuild B by finite differences.
        if let Phase::Probe { base, joint } = self.phase {
            let rb = residual_of(&self.config, &poses[base]);
            let d = last.encoders - poses[base].encoders;
            let h = if joint == 0 { d.tilt } else { d.swing };
            if h.abs() > 1e-6 {
                let col = (r - rb) / h;
                self.b.set_column(joint, &col);
            }
            if joint == 0 && moves + 2 < self.config.max_moves {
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
                let mut candidate = self.b;
                broyden_update(&mut candidate, s, r - residual_of(&self.config, prev));
                self.b = candidate;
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
            return self.verify_or_finish(
                poses,
                &format!("upright within the noise floor ({rn:.4} <= {floor:.4})"),
            );
        }
        // Keep one move for the verification at the estimated zero.
        if moves + 1 >= self.config.max_moves {
            self.note = Some(format!(
                "move budget spent with the residual at {:.4}, above the noise floor {floor:.4}",
                best_r.min(rn)
            ));
            return self.verify_or_finish(poses, "move budget spent");
        }
        if n > 1 && rn > best_r + 2.0 * sigma_r && self.best != n - 1 {
            self.rejections += 1;
            self.trust *= 0.5;
            if self.rejections >= MAX_REJECTIONS {
                self.note = Some(format!(
                    "the residual rose after {MAX_REJECTIONS} backtracked steps: the Jacobian does not match the head (check the joint axes, the mount, or an obstruction)"
                ));
                return self.verify_or_finish(poses, "steps keep raising the residual");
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
        if !(cond <= MAX_CONDITION)
            || self.b.determinant() * analytic_jacobian(&self.config, Joints::ZERO).determinant()
                <= 0.0
        {
            match &self.estimate {
                Some(e) => {
                    self.b = analytic_jacobian(&self.config, last.encoders + e.offsets);
                }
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
                None => self.b = analytic_jacobian(&self.config, Joints::ZERO),
            }
        }

        let base = poses[self.best].encoders;
        let rb = residual_of(&self.config, &poses[self.best]);
        let Some(mut step) = self.b.try_inverse().map(|bi| bi * -rb) else {
            return self.verify_or_finish(poses, "the Jacobian is singular");
        };
        if step.norm() > self.trust {
            step *= self.trust / step.norm();
        }
        let wanted = base + Joints::new(step[0], step[1], 0.0);
        let target = self.config.limits.clamp(wanted);
        if (target - wanted).max_abs() > 1e-9 {
            if (target - base).norm() < 1e-3 {
                self.note = Some(format!(
                    "blocked by a joint limit at {target:.3}: the zero lies beyond the limits, or the offset is larger than assumed"
                ));
                return self.verify_or_finish(poses, "blocked by a joint limit");
            }
        }
        self.plan_move(
            target,
            format!(
                "residual {rn:.4} (noise floor {floor:.4}); step {:.3} rad",
                (target - base).norm()
            ),
        )
    }
}
