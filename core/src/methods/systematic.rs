//! The paper's systematic approach (Section III-A): measure the upright residual at probe
//! poses `(alpha, beta)` of tilt and swing, fit the 12 coefficients of eqs 17-18 by least
//! squares (SVD pseudo-inverse), solve the fitted model for its zero by Newton's method, and
//! get pan from the start pose by eqs 29-31. Then move to the estimated zero and verify.

use super::{MethodConfig, Plan, PlanEstimate, Planner, Step, verify_verdict};
use crate::estimate::pan_least_squares;
use crate::{Joints, Method, PoseMeasurement, Verdict};
use nalgebra::{DMatrix, Matrix2, Vector2};

/// The default probe poses: the start pose and a ring of nine at 0.6 rad around it (the paper does not give its poses; this ring reproduces Table I within its spread), so that
/// with the move to the zero the run spends the paper's budget of 10 moves and 11 poses.
pub fn default_probe_poses() -> Vec<[f64; 2]> {
    let mut v = vec![[0.0, 0.0]];
    for k in 0..9 {
        let a = k as f64 * std::f64::consts::TAU / 9.0;
        v.push([0.6 * a.cos(), 0.6 * a.sin()]);
    }
    v
}

/// The six basis functions of eqs 17-18 and their derivatives in alpha and beta.
fn basis(a: f64, b: f64) -> ([f64; 6], [f64; 6], [f64; 6]) {
    let (sa, ca) = a.sin_cos();
    let (sb, cb) = b.sin_cos();
    (
        [sa, ca, sa * sb, sa * cb, ca * sb, ca * cb],
        [ca, -sa, ca * sb, ca * cb, -sa * sb, -sa * cb],
        [0.0, 0.0, sa * cb, -sa * sb, ca * cb, -ca * sb],
    )
}

/// Fits both residual components' coefficients by the SVD pseudo-inverse.
pub(crate) fn fit_coefficients(points: &[([f64; 2], [f64; 2])]) -> Option<[[f64; 6]; 2]> {
    let n = points.len();
    let mut a = DMatrix::zeros(n, 6);
    let mut y = DMatrix::zeros(n, 2);
    for (i, (ab, r)) in points.iter().enumerate() {
        let (phi, _, _) = basis(ab[0], ab[1]);
        for j in 0..6 {
            a[(i, j)] = phi[j];
        }
        y[(i, 0)] = r[0];
        y[(i, 1)] = r[1];
    }
    let pinv = a.pseudo_inverse(1e-12).ok()?;
    let c = pinv * y;
    let mut out = [[0.0; 6]; 2];
    for j in 0..6 {
        out[0][j] = c[(j, 0)];
        out[1][j] = c[(j, 1)];
    }
    out.iter().flatten().all(|v| v.is_finite()).then_some(out)
}

/// Newton's method on the fitted model from (0, 0): the displacement that zeroes it.
pub(crate) fn newton_zero(c: &[[f64; 6]; 2]) -> Option<[f64; 2]> {
    let mut x = Vector2::new(0.0, 0.0);
    for _ in 0..50 {
        let (phi, da, db) = basis(x[0], x[1]);
        let dot = |k: usize, v: &[f64; 6]| (0..6).map(|j| c[k][j] * v[j]).sum::<f64>();
        let f = Vector2::new(dot(0, &phi), dot(1, &phi));
        let jac = Matrix2::new(dot(0, &da), dot(0, &db), dot(1, &da), dot(1, &db));
        let step = jac.try_inverse()? * -f;
        x += step;
        if !x.iter().all(|v| v.is_finite()) || x.norm() > 3.0 {
            return None;
        }
        if step.norm() < 1e-13 {
            return Some([x[0], x[1]]);
        }
    }
    None
}

/// The fewest probe poses the 6-coefficient fits of eqs 17-18 need.
pub const MIN_PROBE_POSES: usize = 6;

/// Planner of the systematic method.
#[derive(Clone, Debug)]
pub struct Systematic {
    config: MethodConfig,
    probes: Vec<[f64; 2]>,
    estimate: Option<PlanEstimate>,
}

impl Systematic {
    pub fn new(config: &MethodConfig) -> Self {
        let probes = if config.probe_poses.is_empty() {
            default_probe_poses()
        } else {
            config.probe_poses.clone()
        };
        Systematic {
            config: config.clone(),
            probes,
            estimate: None,
        }
    }

    fn solve(&self, poses: &[PoseMeasurement]) -> Result<Joints, String> {
        let start = poses[0].encoders;
        let points: Vec<([f64; 2], [f64; 2])> = poses
            .iter()
            .map(|m| {
                let d = m.encoders - start;
                (
                    [d.tilt, d.swing],
                    self.config.head.upright_residual(&m.up_vector()),
                )
            })
            .collect();
        let c = fit_coefficients(&points).ok_or("the probe poses do not determine the fit")?;
        let [a, b] =
            newton_zero(&c).ok_or("Newton's method on the fitted model did not converge")?;
        // The zero is at start + (a, b): offsets = -(start + (a, b)).
        let tilt0 = -(start.tilt + a);
        let swing0 = -(start.swing + b);
        let var = self.config.noise.entry_variance(self.config.imu).max(1e-12);
        let pan_poses: Vec<_> = if self.config.pan_over_all_poses {
            poses
        } else {
            &poses[..1]
        }
        .iter()
        .map(|m| (m.encoders, m.up_vector(), m.samples as f64 / var))
        .collect();
        let pan0 = pan_least_squares(&self.config.head, tilt0, swing0, &pan_poses)
            .ok_or("pan is unobservable: no tilt at the start pose")?;
        Ok(Joints::new(tilt0, swing0, pan0))
    }
}

impl Planner for Systematic {
    fn method(&self) -> Method {
        Method::Systematic
    }

    fn plan(&mut self, poses: &[PoseMeasurement], _moves: usize) -> Plan {
        let n = poses.len();
        let start = poses[0].encoders;
        let valid = |p: &[f64; 2]| p.iter().all(|v| v.is_finite());
        if self.probes.len() < MIN_PROBE_POSES || !self.probes.iter().all(valid) {
            return Plan {
                step: Step::Finish,
                estimate: None,
                verdict: Verdict::Failed {
                    reason: format!(
                        "the systematic method needs at least {MIN_PROBE_POSES} finite probe poses, got {}",
                        self.probes.len()
                    ),
                },
            };
        }
        if n < self.probes.len() {
            let [a, b] = self.probes[n];
            return Plan {
                step: Step::MoveTo(start + Joints::new(a, b, 0.0)),
                estimate: None,
                verdict: Verdict::running(format!("probe pose {} of {}", n + 1, self.probes.len())),
            };
        }
        if n == self.probes.len() {
            return match self.solve(poses) {
                Ok(offsets) => {
                    self.estimate = Some(PlanEstimate {
                        offsets,
                        sigma: None,
                        psi: None,
                        extended: None,
                    });
                    Plan {
                        step: Step::MoveTo(self.config.limits.clamp(-offsets)),
                        estimate: self.estimate.clone(),
                        verdict: Verdict::running("fitted; moving to the estimated zero to verify"),
                    }
                }
                Err(reason) => Plan {
                    step: Step::Finish,
                    estimate: None,
                    verdict: Verdict::Failed {
                        reason: reason.to_string(),
                    },
                },
            };
        }
        Plan {
            step: Step::Finish,
            estimate: self.estimate.clone(),
            verdict: verify_verdict(&self.config, &poses[n - 1], None, "systematic"),
        }
    }
}
