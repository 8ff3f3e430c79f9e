//! The paper's systematic approach (Section III-A): measure the upright residual at probe
//! poses `(alpha, beta)` of tilt and swing, fit the 12 coefficients of eqs 17-18 by least
//! squares (SVD pseudo-inverse), solve the fitted model for its zero by Newton's method, and
//! get pan from the start pose by eqs 29-31. Then move to the estimated zero and verify.

use super::broyden::pan_undetermined;
use super::{MethodConfig, Plan, PlanEstimate, Planner, Step, verify_verdict};
use crate::estimate::pan_least_squares;
use crate::{JointLimits, Joints, Method, PoseMeasurement, Verdict};
use nalgebra::{DMatrix, Matrix2, Vector2};

/// The default probe poses: the start pose and a ring of nine at 0.6 rad around it (the paper does not give its poses; this ring reproduces Table I within its spread), so that
/// with the move to the zero the run spends the paper's budget of 10 moves and 11 poses.
pub fn default_probe_poses() -> Vec<[f64; 2]> {
    let mut v = vec![[0.0, 0.0]];
    for k in 0..9 {
        let a = k as f64 * std::f64::consts::TAU / 9.0;
        v.push([RING_RADIUS * a.cos(), RING_RADIUS * a.sin()]);
    }
    v
}

/// The default probe ring fitted inside the limits around the start pose: where the ring
/// of 0.6 rad would leave them, each of tilt and swing gets the largest radius (at most 0.6)
/// that fits, centred as near the start as the limits allow (an ellipse, possibly off
/// centre; the fit of eqs 17-18 needs only six distinct poses). The start stays first.
pub fn probe_ring_within(start: Joints, limits: &JointLimits) -> Vec<[f64; 2]> {
    let fit = |i: usize| {
        let lo = limits.min.get(i) - start.get(i);
        let hi = limits.max.get(i) - start.get(i);
        let r = RING_RADIUS.min(((hi - lo) / 2.0).max(0.0));
        (r, 0.0f64.clamp(lo + r, (hi - r).max(lo + r)), lo, hi)
    };
    let (rt, ct, lot, hit) = fit(0);
    let (rs, cs, los, his) = fit(1);
    let mut v = vec![[0.0, 0.0]];
    for k in 0..9 {
        let a = k as f64 * std::f64::consts::TAU / 9.0;
        v.push([
            (ct + rt * a.cos()).clamp(lot, hit),
            (cs + rs * a.sin()).clamp(los, his),
        ]);
    }
    v
}

/// The radius of the default probe ring (radians).
const RING_RADIUS: f64 = 0.6;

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

/// Why the probe poses give no estimate (the run fails with this reason).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
enum SolveError {
    /// The least-squares fit of eqs 17-18 is singular or not finite.
    #[error("the probe poses do not determine the fit")]
    Underdetermined,
    /// Newton's method found no zero of the fitted model near the start pose.
    #[error("Newton's method on the fitted model did not converge")]
    NoZero,
    /// Eqs 29-31 need tilt at the start pose to see pan.
    #[error("pan is unobservable: no tilt at the start pose")]
    PanUnobservable,
}

/// Planner of the systematic method.
#[derive(Clone, Debug)]
pub struct Systematic {
    config: MethodConfig,
    probes: Vec<[f64; 2]>,
    /// The default ring, fitted inside the limits once the start pose is known.
    default_ring: bool,
    estimate: Option<PlanEstimate>,
}

impl Systematic {
    /// A planner for `config` (its probe poses, or the default ring fitted inside the limits
    /// once the start pose is known).
    pub fn new(config: &MethodConfig) -> Self {
        let default_ring = config.probe_poses.is_empty();
        let probes = if default_ring {
            default_probe_poses()
        } else {
            config.probe_poses.clone()
        };
        Systematic {
            config: config.clone(),
            probes,
            default_ring,
            estimate: None,
        }
    }

    fn solve(&self, poses: &[PoseMeasurement]) -> Result<PlanEstimate, SolveError> {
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
        let c = fit_coefficients(&points).ok_or(SolveError::Underdetermined)?;
        let [a, b] = newton_zero(&c).ok_or(SolveError::NoZero)?;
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
            .ok_or(SolveError::PanUnobservable)?;
        let (used, why) = if self.config.pan_over_all_poses {
            (
                poses,
                "pan shows only where the head is tilted, and the probe poses hardly tilt it",
            )
        } else {
            (
                &poses[..1],
                "the method reads it from the start pose alone (eqs 29-31), and pan shows only where the head is tilted",
            )
        };
        Ok(PlanEstimate {
            offsets: Joints::new(tilt0, swing0, pan0),
            sigma: None,
            psi: None,
            extended: None,
            undetermined: pan_undetermined(&self.config, used, tilt0, swing0, why),
            fit: None,
        })
    }
}

impl Planner for Systematic {
    fn method(&self) -> Method {
        Method::Systematic
    }

    fn plan(&mut self, poses: &[PoseMeasurement], _moves: usize) -> Plan {
        let n = poses.len();
        let start = poses[0].encoders;
        if n == 1 {
            if let Err(e) = self.config.head.paper_form() {
                return Plan {
                    step: Step::Finish,
                    estimate: None,
                    verdict: Verdict::Failed {
                        reason: format!("systematic: {e}"),
                    },
                };
            }
            if self.default_ring {
                self.probes = probe_ring_within(start, &self.config.limits);
            }
        }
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
                Ok(estimate) => {
                    let offsets = estimate.offsets;
                    self.estimate = Some(estimate);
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
            verdict: verify_verdict(
                &self.config,
                &poses[n - 1],
                self.estimate.as_ref().map(|e| e.offsets),
                None,
                "systematic",
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    #[test]
    fn the_ring_is_the_papers_where_it_fits_and_shrinks_inside_small_limits() {
        assert_eq!(
            probe_ring_within(Joints::ZERO, &JointLimits::paper()),
            default_probe_poses()
        );
        // The iCub's neck: pitch -33..15, roll -13..13 degrees once shrunk.
        let icub = JointLimits {
            min: Joints::new(-33.0, -13.0, -43.0).to_radians(),
            max: Joints::new(15.0, 13.0, 43.0).to_radians(),
        };
        for start in [Joints::ZERO, Joints::new(0.1, -0.2, 0.3)] {
            let ring = probe_ring_within(start, &icub);
            assert_eq!(ring.len(), 10);
            for [a, b] in &ring {
                assert!(icub.check(start + Joints::new(*a, *b, 0.0)).is_ok());
            }
            // Distinct poses, spread over the room there is.
            let spread_t = ring.iter().map(|p| p[0]).fold(f64::MIN, f64::max)
                - ring.iter().map(|p| p[0]).fold(f64::MAX, f64::min);
            assert!(
                spread_t > 0.8 * (icub.max.tilt - icub.min.tilt).min(1.2),
                "{spread_t}"
            );
        }
    }
}
