//! What a calibration with the extended model reports beside the offsets: the error sources
//! with their sigmas, the identifiability verdict, what was not estimated and why, and what
//! the chest assumption does to the zeros.

use super::model::{ExtendedModel, M15, V15};
use super::{
    Chest, ExtendedEstimate, Finding, Identifiability, PARAMETERS, Parameter, ParameterSet,
};
use crate::Joints;
use serde::{Deserialize, Serialize};

/// One estimated parameter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParameterValue {
    /// Which parameter.
    pub parameter: Parameter,
    /// In the parameter's unit (rad, m/s², or a ratio).
    pub value: f64,
    /// 1-sigma, same unit.
    pub sigma: f64,
}

/// The chest assumption and its effect on the zeros.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChestReport {
    /// What the model assumed of the chest (level, or a given tilt).
    pub assumption: Chest,
    /// How the estimated offsets move per radian of chest tilt the model does not know
    /// (rows: tilt, swing, pan; columns: pitch, roll), from the design's information; NaN
    /// (`null` in JSON) where the design's information cannot say.
    #[serde(with = "super::json_float::nan_matrix")]
    pub effect: [[f64; 2]; 3],
    /// The assumption and its effect in words.
    pub text: String,
}

/// The extended model's part of a calibration report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelReport {
    /// The error sources estimated beside the offsets.
    pub set: ParameterSet,
    /// Every estimated parameter but the offsets (which the report carries already), with
    /// its sigma.
    pub parameters: Vec<ParameterValue>,
    /// What the poses could and could not separate among the estimated parameters.
    pub identifiability: Identifiability,
    /// Combinations with parameters that were not estimated (the mount's z, the chest): what
    /// the robot's model or the chest assumption decides instead of the data.
    pub not_estimated: Vec<Finding>,
    /// The chest assumption and its effect on the zeros.
    pub chest: ChestReport,
    /// Chi-square of the fit and its degrees of freedom.
    pub chi_square: f64,
    /// The fit's degrees of freedom: residuals minus estimated parameters.
    pub dof: usize,
}

fn masked_free(f: &M15, free: &[bool; PARAMETERS]) -> M15 {
    let mut m = *f;
    for i in 0..PARAMETERS {
        for j in 0..PARAMETERS {
            if !(free[i] && free[j]) {
                m[(i, j)] = if i == j { 1.0 } else { 0.0 };
            }
        }
    }
    m
}

/// How the least-squares offsets move per radian of unmodelled chest pitch and roll, for a
/// design `visited` at `x` (rows: tilt, swing, pan; columns: pitch, roll).
pub fn chest_effect(
    model: &ExtendedModel,
    free: &[bool; PARAMETERS],
    x: &V15,
    visited: &[(Joints, f64)],
) -> Option<[[f64; 2]; 3]> {
    let f = model.fisher(x, visited);
    let inv = masked_free(&f, free).cholesky()?.inverse();
    let mut out = [[0.0; 2]; 3];
    for (c, slot) in [12usize, 13].into_iter().enumerate() {
        let mut col = f.column(slot).into_owned();
        for (i, on) in free.iter().enumerate() {
            if !on {
                col[i] = 0.0;
            }
        }
        let shift = inv * col;
        for (r, row) in out.iter_mut().enumerate() {
            row[c] = shift[r];
        }
    }
    out.iter().flatten().all(|v| v.is_finite()).then_some(out)
}

fn chest_text(chest: &Chest, e: &[[f64; 2]; 3]) -> String {
    let effect = format!(
        "each degree of chest pitch moves the tilt zero by {:.2}° (swing {:.2}°, pan {:.2}°); each degree of chest roll moves the swing zero by {:.2}° (tilt {:.2}°, pan {:.2}°)",
        e[0][0], e[1][0], e[2][0], e[1][1], e[0][1], e[2][1]
    );
    match chest {
        Chest::Level => format!(
            "chest assumed level: the zeros are level with gravity, not with the chest; if it is tilted, {effect}"
        ),
        Chest::Given { pitch, roll } => format!(
            "chest tilt given (pitch {:.3}°, roll {:.3}°): the zeros are the chest's; an error in the given tilt moves them: {effect}",
            pitch.to_degrees(),
            roll.to_degrees()
        ),
    }
}

impl ModelReport {
    /// The report of `estimate` from the poses `visited` (`(encoders, samples)`).
    pub fn build(
        model: &ExtendedModel,
        set: ParameterSet,
        chest: &Chest,
        estimate: &ExtendedEstimate,
        visited: &[(Joints, f64)],
    ) -> Self {
        let x = estimate.vector();
        let mut free = [false; PARAMETERS];
        for p in &estimate.free {
            free[p.index()] = true;
        }
        let parameters = estimate
            .free
            .iter()
            .filter(|p| !p.is_offset())
            .map(|&p| ParameterValue {
                parameter: p,
                value: estimate.values[p.index()],
                sigma: estimate.sigma[p.index()],
            })
            .collect();
        let mut audit: Vec<Parameter> = estimate.free.clone();
        audit.extend([
            Parameter::MountZ,
            Parameter::ChestPitch,
            Parameter::ChestRoll,
        ]);
        let f = model.fisher(&x, visited);
        let not_estimated = Identifiability::of(&f, &audit)
            .findings
            .into_iter()
            .filter(|finding| finding.parameters.iter().any(|p| !free[p.index()]))
            .map(|mut finding| {
                let fixed: Vec<String> = finding
                    .parameters
                    .iter()
                    .filter(|p| !free[p.index()])
                    .map(|p| {
                        format!(
                            "{p} is not estimated (taken as {})",
                            p.display_value(estimate.values[p.index()])
                        )
                    })
                    .collect();
                finding.text = format!("{}: {}", finding.text, fixed.join(", "));
                finding
            })
            .collect();
        let effect = chest_effect(model, &free, &x, visited).unwrap_or([[f64::NAN; 2]; 3]);
        ModelReport {
            set,
            parameters,
            identifiability: estimate.identifiability.clone(),
            not_estimated,
            chest: ChestReport {
                assumption: *chest,
                text: chest_text(chest, &effect),
                effect,
            },
            chi_square: estimate.chi_square,
            dof: estimate.dof,
        }
    }
}
