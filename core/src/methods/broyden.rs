//! The paper's Broyden method (Section III-B, Algorithm 1), as published: `B0` is the
//! analytic Jacobian at zero, each step solves `B·Δ = −r`, `B` takes the rank-one update of
//! eq. 25, and after the iterations the offsets are minus the sum of the steps (eqs 27-28);
//! pan comes from the start pose by eqs 29-31. No safeguards: this is the baseline.

use super::{MethodConfig, Plan, PlanEstimate, Planner, Step, verify_verdict};
use crate::estimate::{pan_least_squares, pan_sigma};
use crate::procedure::{Joint, UndeterminedJoint};
use crate::{Joints, Method, PoseMeasurement, Verdict};
use nalgebra::{Matrix2, Vector2};

/// Broyden's rank-one update (eq. 25); skipped for a zero step.
pub(crate) fn broyden_update(b: &mut Matrix2<f64>, s: Vector2<f64>, y: Vector2<f64>) {
    let ss = s.dot(&s);
    if ss > 0.0 {
        *b += (y - *b * s) * s.transpose() / ss;
    }
}

/// The analytic Jacobian of the upright residual w.r.t. tilt and swing, at true angles `q`.
pub(crate) fn analytic_jacobian(config: &MethodConfig, q: Joints) -> Matrix2<f64> {
    let (_, j) = config.head.upright_residual_with_jacobian(q);
    Matrix2::new(j[0][0], j[0][1], j[1][0], j[1][1])
}

pub(crate) fn residual_of(config: &MethodConfig, m: &PoseMeasurement) -> Vector2<f64> {
    Vector2::from(config.head.upright_residual(&m.up_vector()))
}

/// Pan from the start pose (eqs 29-31 generalised to any chain; equal for the paper's).
pub(crate) fn pan_from_start(
    config: &MethodConfig,
    start: &PoseMeasurement,
    tilt0: f64,
    swing0: f64,
) -> Option<f64> {
    pan_least_squares(
        &config.head,
        tilt0,
        swing0,
        &[(start.encoders, start.up_vector(), 1.0)],
    )
}

/// Pan marked undetermined when `used`, the poses its estimate came from, leave its 1-sigma
/// over [`UNDETERMINED_SIGMA`](crate::procedure::UNDETERMINED_SIGMA) (the head upright, or
/// nearly, at every one of them: pan does not turn the up direction there).
pub(crate) fn pan_undetermined(
    config: &MethodConfig,
    used: &[PoseMeasurement],
    tilt0: f64,
    swing0: f64,
    why: &str,
) -> Vec<UndeterminedJoint> {
    let var = config.noise.entry_variance(config.imu).max(1e-12);
    let visited: Vec<(Joints, f64)> = used
        .iter()
        .map(|m| (m.encoders, m.samples.max(1) as f64 / var))
        .collect();
    let sigma = pan_sigma(&config.head, tilt0, swing0, &visited);
    UndeterminedJoint::check(Joint::Pan, sigma, why)
        .into_iter()
        .collect()
}

/// Planner of the paper's Broyden method.
#[derive(Clone, Debug)]
pub struct PaperBroyden {
    config: MethodConfig,
    b: Matrix2<f64>,
}

impl PaperBroyden {
    /// A planner for `config`, as Algorithm 1 is published.
    pub fn new(config: &MethodConfig) -> Self {
        PaperBroyden {
            config: config.clone(),
            b: analytic_jacobian(config, Joints::ZERO),
        }
    }
}

impl Planner for PaperBroyden {
    fn method(&self) -> Method {
        Method::Broyden
    }

    fn plan(&mut self, poses: &[PoseMeasurement], moves: usize) -> Plan {
        let n = poses.len();
        if n == 1
            && let Err(e) = self.config.head.paper_form()
        {
            return Plan {
                step: Step::Finish,
                estimate: None,
                verdict: Verdict::Failed {
                    reason: format!("broyden: {e}"),
                },
            };
        }
        let last = &poses[n - 1];
        let r = residual_of(&self.config, last);
        if n >= 2 {
            let prev = &poses[n - 2];
            let d = last.encoders - prev.encoders;
            let s = Vector2::new(d.tilt, d.swing);
            broyden_update(&mut self.b, s, r - residual_of(&self.config, prev));
        }
        // Eqs 27-28: the head is assumed upright now, so the offsets are minus the
        // displacement from power-up.
        let tilt0 = -last.encoders.tilt;
        let swing0 = -last.encoders.swing;
        let estimate =
            pan_from_start(&self.config, &poses[0], tilt0, swing0).map(|pan0| PlanEstimate {
                offsets: Joints::new(tilt0, swing0, pan0),
                sigma: None,
                psi: None,
                extended: None,
                undetermined: pan_undetermined(
                    &self.config,
                    &poses[..1],
                    tilt0,
                    swing0,
                    "the method reads it from the start pose alone (eqs 29-31), and pan shows only where the head is tilted",
                ),
                fit: None,
            });
        if moves >= self.config.max_moves {
            let verdict = verify_verdict(
                &self.config,
                last,
                estimate.as_ref().map(|e| e.offsets),
                None,
                "broyden",
            );
            return Plan {
                step: Step::Finish,
                estimate,
                verdict,
            };
        }
        let Some(step) = self
            .b
            .try_inverse()
            .map(|bi| bi * -r)
            .filter(|s| s.iter().all(|v| v.is_finite()))
        else {
            return Plan {
                step: Step::Finish,
                estimate,
                verdict: Verdict::NotConverged {
                    reason: "Broyden's Jacobian approximation became singular".into(),
                },
            };
        };
        let target = last.encoders + Joints::new(step[0], step[1], 0.0);
        Plan {
            step: Step::MoveTo(target),
            estimate,
            verdict: Verdict::running(format!(
                "iteration {} of {}",
                moves + 1,
                self.config.max_moves
            )),
        }
    }
}
