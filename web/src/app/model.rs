//! The designed method's model and target, chosen on the page, and the extended model's
//! result in words.
//!
//! The model set is the `--model` of `headcal calibrate`: the paper's three offsets, or the
//! offsets with the IMU's mount misalignment, the accelerometer's bias and scale
//! (`headcal_core::extended`). [`ModelChoice::Auto`] is the command line's default: the
//! offsets alone, or, for a robot that names its IMU preset, the set the core recommends for
//! that IMU ([`ParameterSet::recommended`]). The target is `--target-deg`: with one, the
//! designed method picks its poses and K per pose to reach that 1σ on the head's zero in the
//! fewest robot-seconds.

use headcal_core::extended::{
    ModelError, ModelReport, ParameterSet, ParameterValue, Severity, Unit,
};
use headcal_core::presets::ImuPreset;
use headcal_core::{ImuKind, IterationEvent};

/// The model sets the page offers beside [`ModelChoice::Auto`], in the select's order.
pub const SETS: [ParameterSet; 4] = [
    ParameterSet::OFFSETS,
    ParameterSet {
        mount: true,
        bias: false,
        scale: false,
    },
    ParameterSet {
        mount: true,
        bias: true,
        scale: false,
    },
    ParameterSet {
        mount: true,
        bias: true,
        scale: true,
    },
];

/// Which error sources the designed method estimates beside the offsets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ModelChoice {
    /// The command line's default: offsets alone, or with an IMU preset what its IMU needs.
    #[default]
    Auto,
    /// This set, whatever the robot.
    Set(ParameterSet),
}

impl ModelChoice {
    /// The select's value: `auto` or the set's name (`offsets+mount`).
    pub fn value(self) -> String {
        match self {
            ModelChoice::Auto => "auto".into(),
            ModelChoice::Set(s) => s.to_string(),
        }
    }

    /// From a select's value.
    pub fn parse(value: &str) -> Result<Self, ModelError> {
        match value.trim() {
            "auto" | "" => Ok(ModelChoice::Auto),
            other => other.parse().map(ModelChoice::Set),
        }
    }

    /// The set this choice means for an IMU of `kind`, described by `preset` if the robot
    /// names one.
    pub fn resolve(self, kind: ImuKind, preset: Option<ImuPreset>) -> ParameterSet {
        match (self, preset) {
            (ModelChoice::Set(s), _) => s,
            (ModelChoice::Auto, Some(_)) => ParameterSet::recommended(kind),
            (ModelChoice::Auto, None) => ParameterSet::OFFSETS,
        }
    }

    /// The select's label.
    pub fn label(self) -> String {
        match self {
            ModelChoice::Auto => "auto: offsets, or what the robot's IMU preset needs".into(),
            ModelChoice::Set(s) if s.is_offsets_only() => "offsets (the paper's model)".into(),
            ModelChoice::Set(s) => s.to_string(),
        }
    }
}

/// Robot-seconds spent and the bound reached per joint after a pose, in words.
pub fn pose_progress(it: &IterationEvent) -> String {
    let bound = match (&it.uncertainty_withheld, it.bound) {
        (Some(_), _) => "uncertainty not yet meaningful".into(),
        (None, Some(b)) => format!(
            "bound {:.3}° {:.3}° {:.3}° (tilt swing pan, 1σ)",
            b.tilt.to_degrees(),
            b.swing.to_degrees(),
            b.pan.to_degrees()
        ),
        (None, None) => "no bound yet".into(),
    };
    format!(
        "pose {} · {:.1} robot-s · {} samples · {bound}",
        it.iteration, it.robot_seconds, it.samples
    )
}

/// One estimated error source, as the results panel shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterRow {
    /// The parameter's name (`mount x`).
    pub name: &'static str,
    /// Its value in display units (`-0.1488°`, `0.0123 m/s²`, `0.953%`).
    pub value: String,
    /// Its 1σ, same units.
    pub sigma: String,
}

impl ParameterRow {
    fn of(p: &ParameterValue) -> Self {
        let sigma = match p.parameter.unit() {
            Unit::Radian => format!("{:.4}°", p.sigma.to_degrees()),
            Unit::MetrePerSecondSquared => format!("{:.4} m/s²", p.sigma),
            Unit::Ratio => format!("{:.3}%", 100.0 * p.sigma),
        };
        ParameterRow {
            name: p.parameter.name(),
            value: p.parameter.display_value(p.value),
            sigma,
        }
    }
}

/// The extended model's part of a result, in words.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelView {
    /// The set estimated (`offsets+mount+bias+scale`).
    pub set: String,
    /// Every error source estimated beside the offsets, with its 1σ.
    pub parameters: Vec<ParameterRow>,
    /// The identifiability verdict: rank and condition, then each finding.
    pub verdict: String,
    /// Whether the poses separated every estimated parameter (no finding worse than
    /// "poorly separated").
    pub identified: bool,
    /// What the data did not decide: combinations with parameters not estimated.
    pub not_estimated: Vec<String>,
    /// The chest assumption and its effect on the zeros.
    pub chest: String,
}

impl ModelView {
    /// The view of a report's model part.
    pub fn of(m: &ModelReport) -> Self {
        let id = &m.identifiability;
        let mut verdict = format!(
            "rank {} of {}, condition {:.1e}",
            id.rank,
            id.parameters.len(),
            id.condition
        );
        if id.findings.is_empty() {
            verdict.push_str(": every parameter is separated");
        }
        for f in &id.findings {
            verdict.push_str(": ");
            verdict.push_str(&f.text);
        }
        ModelView {
            set: m.set.to_string(),
            parameters: m.parameters.iter().map(ParameterRow::of).collect(),
            identified: id
                .findings
                .iter()
                .all(|f| f.severity == Severity::PoorlySeparated),
            verdict,
            not_estimated: m.not_estimated.iter().map(|f| f.text.clone()).collect(),
            chest: m.chest.text.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn choices_parse_resolve_and_refuse() {
        assert_eq!(ModelChoice::parse("auto").unwrap(), ModelChoice::Auto);
        for s in SETS {
            let c = ModelChoice::Set(s);
            assert_eq!(ModelChoice::parse(&c.value()).unwrap(), c);
        }
        assert!(ModelChoice::parse("offsets+gyro").is_err());
        let acc = ImuKind::Accelerometer;
        assert_eq!(ModelChoice::Auto.resolve(acc, None), ParameterSet::OFFSETS);
        assert_eq!(
            ModelChoice::Auto.resolve(acc, Some(ImuPreset::Bno055)),
            ParameterSet::recommended(acc)
        );
        assert_eq!(
            ModelChoice::Auto
                .resolve(ImuKind::Orientation, Some(ImuPreset::XsensMtx))
                .to_string(),
            "offsets+mount"
        );
        assert_eq!(ModelChoice::Set(SETS[1]).resolve(acc, None), SETS[1]);
    }
}
