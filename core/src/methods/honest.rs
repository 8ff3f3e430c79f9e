//! Honest verdicts (issue 18, point 4): a fit whose residuals are far above the noise is
//! never called converged, and neither is a run on an IMU whose preset needs the extended
//! model when its method fitted the paper's three offsets only: both end in
//! [`Verdict::Misfit`], which says why in words.
//!
//! Under the noise model a fit's chi-square per degree of freedom is about 1; encoders read
//! to a tick add `tick² / 12` of variance per joint to every pose (averaging K samples does
//! not remove it). The fits weight a pose by its effective samples `K'`
//! ([`MethodConfig::effective_samples`]), so a correct fit's ratio is at most about
//! `E = K'/K + K' · 2 · tick² / 12 / var` (two joints' worth per residual component; `var`
//! the per-sample variance). A fit counts as a misfit above `E · (1 + 4 √(2 / dof)) + 1`:
//! 4 standard deviations of a chi-square ratio with `dof` degrees of freedom, and one more
//! for the approximations.

use super::{MethodConfig, PlanEstimate};
use crate::extended::ErrorModel;
use crate::{PoseMeasurement, Verdict};

/// The chi-square per degree of freedom a correct fit over `poses` stays under (see the
/// [module docs](self)).
pub fn misfit_threshold(config: &MethodConfig, poses: &[PoseMeasurement], dof: usize) -> f64 {
    let var = config.noise.entry_variance(config.imu).max(1e-300);
    let k = if poses.is_empty() {
        config.samples_per_pose.max(1) as f64
    } else {
        poses.iter().map(|p| p.samples.max(1) as f64).sum::<f64>() / poses.len() as f64
    };
    // The fits weight each pose by its effective samples, the tick included; what remains
    // is the approximation's (the tick's rounding is not isotropic): allow for it fully.
    let tick = config.encoder_tick;
    let k_eff = config.effective_samples(k.round() as usize);
    let expected = k_eff / k + k_eff * 2.0 * tick * tick / 12.0 / var;
    expected * (1.0 + 4.0 * (2.0 / dof.max(1) as f64).sqrt()) + 1.0
}

/// Whether the robot's preset needs more than the method fitted.
fn needs_extended(config: &MethodConfig) -> bool {
    config.preset.is_some()
        && config.model.is_paper()
        && !ErrorModel::recommended(config.imu).is_paper()
}

/// The words for a run that fitted less than the preset needs.
fn needs_words(config: &MethodConfig, what: &str) -> String {
    let preset = config.preset.map_or("", |p| p.name());
    format!(
        "the IMU's preset ({preset}) needs the extended model ({}: its misalignment, bias and scale), and {what} fitted the paper's three offsets only; run it with the automatic model",
        ErrorModel::recommended(config.imu).set
    )
}

/// `verdict` made honest for `estimate` over `poses`: a converged (or not converged) verdict
/// whose fit is far above the noise, or on an IMU whose preset needs the extended model
/// fitted without it, becomes [`Verdict::Misfit`] with the reason.
pub(crate) fn honest_verdict(
    config: &MethodConfig,
    estimate: Option<&PlanEstimate>,
    poses: &[PoseMeasurement],
    verdict: Verdict,
    what: &str,
) -> Verdict {
    let (reason, converged) = match &verdict {
        Verdict::Converged { reason } => (reason.clone(), true),
        Verdict::NotConverged { reason } => (reason.clone(), false),
        _ => return verdict,
    };
    let needs = needs_extended(config);
    let fit = estimate
        .and_then(|e| e.fit)
        .filter(|&(chi, dof)| dof > 0 && chi.is_finite());
    if let Some((chi, dof)) = fit {
        let ratio = chi / dof as f64;
        let threshold = misfit_threshold(config, poses, dof);
        if ratio > threshold {
            let advice = if needs {
                needs_words(config, what)
            } else {
                "an error source the model lacks (the IMU's mount, bias or scale, the chest's tilt), or a head that moved while sampled".to_string()
            };
            return Verdict::Misfit {
                reason: format!(
                    "{what}: the fit's residuals are {:.1} times the noise (chi-square per degree of freedom {ratio:.1} over {dof}, a correct fit stays under {threshold:.1}): the head does not follow the model fitted, so the offsets cannot be trusted: {advice}; the check at the zero said: {reason}",
                    ratio.sqrt()
                ),
                fit_ratio: ratio,
                needs_extended: needs,
            };
        }
    }
    if needs {
        // Near upright a misalignment or a bias looks like an offset: the fit can be within
        // the noise and the offsets still off by many sigma. Not a result to trust.
        let said = if converged {
            "converged"
        } else {
            "not converged"
        };
        return Verdict::Misfit {
            reason: format!(
                "{what}: {}: the error sources the three offsets lack shift them without showing in the fit (its residuals may well be within the noise), so the offsets cannot be trusted; the check at the zero said ({said}): {reason}",
                needs_words(config, what)
            ),
            fit_ratio: fit.map_or(f64::NAN, |(chi, dof)| chi / dof as f64),
            needs_extended: true,
        };
    }
    verdict
}
