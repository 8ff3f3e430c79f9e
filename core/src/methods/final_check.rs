//! The check at the estimated zero, one rule for the methods' final verdict and for the
//! console's Verify: does the IMU read there what the fitted model predicts at the encoders
//! the head actually reached (a servo sags and stops short: the reached pose is not the
//! commanded zero)?

use super::{MethodConfig, PlanEstimate, upright_threshold};
use crate::{Joints, PoseMeasurement, Verdict};

/// The figures of one check at the estimated zero ([`final_check`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FinalCheck {
    /// Norm of the difference between the up direction read and the one predicted (unit
    /// vector components; for the paper's model, of the upright residuals).
    pub residual: f64,
    /// What a correct result stays under there ([`upright_threshold`]: 3.5 sigma of the
    /// samples' noise and the estimate's uncertainty): exceeded by chance in about 0.2%.
    pub threshold: f64,
    /// How far the reached encoders were from the estimated zero (degrees, largest joint).
    pub off_zero_deg: f64,
    /// Whether the prediction was the extended model's (misalignment, bias, scale applied).
    pub extended: bool,
    /// Samples averaged.
    pub samples: usize,
}

impl FinalCheck {
    /// Whether the reading agrees with the prediction within the threshold.
    pub fn passed(&self) -> bool {
        self.residual <= self.threshold
    }

    /// The check in words, as a verdict; `what` names who checks.
    pub fn verdict(&self, what: &str) -> Verdict {
        let (norm, threshold) = (self.residual, self.threshold);
        if self.extended {
            return if self.passed() {
                Verdict::Converged {
                    reason: format!(
                        "{what}: the IMU reads at the estimated zero what the extended model predicts (residual {norm:.4} within the noise, threshold {threshold:.4})"
                    ),
                }
            } else {
                Verdict::NotConverged {
                    reason: format!(
                        "{what}: at the estimated zero the IMU disagrees with the extended model (residual {norm:.4} above the noise, threshold {threshold:.4}): an error source the model lacks?"
                    ),
                }
            };
        }
        let at = if self.off_zero_deg > 0.01 {
            format!(
                " (the head reached {:.2}° from it; compared with the model there)",
                self.off_zero_deg
            )
        } else {
            String::new()
        };
        if self.passed() {
            Verdict::Converged {
                reason: format!(
                    "{what}: the IMU reads at the estimated zero what the model predicts{at}: residual {norm:.4} within the noise, threshold {threshold:.4}"
                ),
            }
        } else {
            Verdict::NotConverged {
                reason: format!(
                    "{what}: at the estimated zero the IMU disagrees with the model{at}: residual {norm:.4} above the noise, threshold {threshold:.4}"
                ),
            }
        }
    }
}

/// The check of `estimate` on the measurement `at` (taken at the estimated zero): with an
/// extended estimate under an extended model, the extended model's prediction at the
/// reached encoders; otherwise the paper model's with the estimated offsets (upright without
/// an estimate). The threshold counts the samples' noise and the estimate's own sigma.
pub fn final_check(
    config: &MethodConfig,
    at: &PoseMeasurement,
    estimate: Option<&PlanEstimate>,
) -> FinalCheck {
    let samples = at.samples.max(1);
    let residual_sigma = (config.noise.entry_variance(config.imu) / samples as f64).sqrt();
    let offsets = estimate.map(|e| e.offsets);
    let off_zero_deg = offsets.map_or(0.0, |o| (at.encoders + o).max_abs().to_degrees());
    match estimate.and_then(|e| e.extended.as_deref()) {
        Some(ext) if !config.model.is_paper() => {
            let predicted = config
                .extended_model()
                .predicted_up(&ext.vector(), at.encoders);
            FinalCheck {
                residual: (at.up_vector() - predicted).norm(),
                threshold: upright_threshold(residual_sigma, Some(ext.offsets_sigma())),
                off_zero_deg,
                extended: true,
                samples,
            }
        }
        _ => {
            let r = config.head.upright_residual(&at.up_vector());
            let p = offsets.map_or([0.0, 0.0], |o| {
                config
                    .head
                    .upright_residual(&config.head.up_in_sensor(at.encoders + o))
            });
            FinalCheck {
                residual: (r[0] - p[0]).hypot(r[1] - p[1]),
                threshold: upright_threshold(residual_sigma, estimate.and_then(|e| e.sigma)),
                off_zero_deg,
                extended: false,
                samples,
            }
        }
    }
}

/// The methods' final verdict on `estimate` at the last pose ([`final_check`] in words).
pub(crate) fn verify_estimate(
    config: &MethodConfig,
    last: &PoseMeasurement,
    estimate: Option<&PlanEstimate>,
    what: &str,
) -> Verdict {
    final_check(config, last, estimate).verdict(what)
}

/// The paper model's check with bare `offsets` and `sigma` (methods without a
/// [`PlanEstimate`] at hand); upright without offsets.
pub(crate) fn verify_verdict(
    config: &MethodConfig,
    last: &PoseMeasurement,
    offsets: Option<Joints>,
    sigma: Option<Joints>,
    what: &str,
) -> Verdict {
    let estimate = offsets.map(|offsets| PlanEstimate {
        offsets,
        sigma,
        psi: None,
        extended: None,
        undetermined: Vec::new(),
        fit: None,
    });
    verify_estimate(config, last, estimate.as_ref(), what)
}
