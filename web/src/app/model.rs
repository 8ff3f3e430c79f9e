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
    Finding, Identifiability, ModelError, ModelReport, Parameter, ParameterSet, ParameterValue,
    Severity, Unit,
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

/// How a line of the model's result looks: fine, worth a look, or a problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Concern {
    /// Nothing to worry about: every parameter told apart (green).
    None,
    /// Said for the record: some error sources are mixed, the offsets are not (plain).
    Note,
    /// It touches the offsets the technician applies (amber).
    Offsets,
    /// Something cannot be estimated at all with these poses (red).
    Unresolved,
}

impl Concern {
    /// The CSS class it is shown with.
    pub fn class(self) -> &'static str {
        match self {
            Concern::None => "ok",
            Concern::Note => "",
            Concern::Offsets => "warn",
            Concern::Unresolved => "bad",
        }
    }
}

/// One error source the model held at an assumed value, in words.
#[derive(Clone, Debug, PartialEq)]
pub struct NotEstimated {
    /// "chest pitch is not estimated (taken as 0.000°): only its sum with tilt offset is
    /// seen; an error in it goes into the tilt offset".
    pub text: String,
    /// How much it matters to the technician.
    pub concern: Concern,
}

/// The extended model's part of a result, in words.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelView {
    /// The set estimated (`offsets+mount+bias+scale`).
    pub set: String,
    /// Every error source estimated beside the offsets, with its 1σ.
    pub parameters: Vec<ParameterRow>,
    /// The identifiability verdict in plain words.
    pub verdict: String,
    /// How the verdict looks.
    pub concern: Concern,
    /// The verdict's figures for those who want them: rank and condition.
    pub detail: String,
    /// Whether the poses separated every estimated parameter (no finding worse than
    /// "poorly separated").
    pub identified: bool,
    /// What the model held at an assumed value, and what that does to the result.
    pub not_estimated: Vec<NotEstimated>,
    /// The chest assumption and its effect on the zeros.
    pub chest: String,
}

/// `a`, `a and b`, `a, b and c`.
fn names(ps: &[Parameter]) -> String {
    match ps {
        [] => String::new(),
        [a] => a.to_string(),
        [rest @ .., last] => {
            let head: Vec<&str> = rest.iter().map(|p| p.name()).collect();
            format!("{} and {last}", head.join(", "))
        }
    }
}

/// The offsets among `ps`, as the technician names them: `the tilt offset`.
fn offsets_hit(ps: &[Parameter]) -> Option<String> {
    let hit: Vec<Parameter> = ps.iter().copied().filter(|p| p.is_offset()).collect();
    (!hit.is_empty()).then(|| format!("the {}", names(&hit)))
}

/// The identifiability findings among the estimated parameters, in plain words.
fn verdict_words(id: &Identifiability) -> (String, Concern) {
    if id.findings.is_empty() {
        return (
            "every error source can be told apart with these poses".into(),
            Concern::None,
        );
    }
    let mut concern = Concern::Note;
    let mut parts = Vec::new();
    for f in &id.findings {
        let who = names(&f.parameters);
        let (words, c) = match (f.severity, offsets_hit(&f.parameters)) {
            (Severity::PoorlySeparated, None) => (
                format!(
                    "{who} can hardly be told apart with these poses; the offsets are unaffected (their ± includes it)"
                ),
                Concern::Note,
            ),
            (Severity::PoorlySeparated, Some(o)) => (
                format!(
                    "{who} can hardly be told apart with these poses: {o} is less certain for it (its ± includes it)"
                ),
                Concern::Offsets,
            ),
            (Severity::NotSeen, _) => (
                format!("{who}: these poses do not see it, so it cannot be estimated"),
                Concern::Unresolved,
            ),
            (Severity::NotSeparable, _) => (
                format!("{who} cannot be told apart with these poses, so they cannot be estimated"),
                Concern::Unresolved,
            ),
        };
        concern = concern.max(c);
        parts.push(words);
    }
    (parts.join("; "), concern)
}

/// A finding that involves parameters the model did not estimate (`in_table`: the ones it
/// did), led by what was not estimated.
fn not_estimated_line(f: &Finding, in_table: impl Fn(Parameter) -> bool) -> NotEstimated {
    let (fixed, others): (Vec<Parameter>, Vec<Parameter>) =
        f.parameters.iter().copied().partition(|p| !in_table(*p));
    // The core says what each was taken as: "mount z is not estimated (taken as 0.000°)".
    let said: Vec<String> = fixed
        .iter()
        .map(|p| {
            let lead = format!("{p} is not estimated (taken as ");
            match f.text.find(&lead) {
                Some(at) => {
                    let rest = &f.text[at + lead.len()..];
                    let value = rest.split(')').next().unwrap_or_default();
                    format!("{p} is not estimated (taken as {value})")
                }
                None => format!("{p} is not estimated"),
            }
        })
        .collect();
    let other = names(&others);
    let relation = if f.severity == Severity::NotSeen || others.is_empty() {
        "these poses do not see it".to_string()
    } else if f.text.contains("only their sum is seen") {
        format!("only its sum with {other} is seen")
    } else if f.text.contains("only their difference is seen") {
        format!("only its difference with {other} is seen")
    } else if f.severity == Severity::PoorlySeparated {
        format!("these poses hardly tell it from {other}")
    } else {
        format!("these poses cannot tell it from {other}")
    };
    let (consequence, concern) = match offsets_hit(&others) {
        Some(o) => (format!("; an error in it goes into {o}"), Concern::Offsets),
        None => (String::new(), Concern::Note),
    };
    NotEstimated {
        text: format!("{}: {relation}{consequence}", said.join(", ")),
        concern,
    }
}

/// The findings with the same parameters not estimated and the same severity as one: a
/// parameter is named once ("chest roll ... hardly told from bias z, scale z and swing
/// offset"), not once per combination it is in.
fn merged(findings: &[Finding], in_table: impl Fn(Parameter) -> bool) -> Vec<Finding> {
    let fixed = |f: &Finding| -> Vec<Parameter> {
        f.parameters
            .iter()
            .copied()
            .filter(|p| !in_table(*p))
            .collect()
    };
    let mut out: Vec<Finding> = Vec::new();
    for f in findings {
        match out
            .iter_mut()
            .find(|o| o.severity == f.severity && fixed(o) == fixed(f))
        {
            Some(o) => {
                for p in &f.parameters {
                    if !o.parameters.contains(p) {
                        o.parameters.push(*p);
                    }
                }
                // Sums and differences hold for a pair, not for a merged list.
                o.text = o
                    .text
                    .replace("only their sum is seen", "")
                    .replace("only their difference is seen", "");
            }
            None => out.push(f.clone()),
        }
    }
    out
}

impl ModelView {
    /// The view of a report's model part.
    pub fn of(m: &ModelReport) -> Self {
        let id = &m.identifiability;
        let detail = format!(
            "rank {} of {}, condition {:.1e}",
            id.rank,
            id.parameters.len(),
            id.condition
        );
        let (verdict, concern) = verdict_words(id);
        let in_table =
            |p: Parameter| p.is_offset() || m.parameters.iter().any(|v| v.parameter == p);
        ModelView {
            set: m.set.to_string(),
            parameters: m.parameters.iter().map(ParameterRow::of).collect(),
            identified: id
                .findings
                .iter()
                .all(|f| f.severity == Severity::PoorlySeparated),
            verdict,
            concern,
            detail,
            not_estimated: merged(&m.not_estimated, in_table)
                .iter()
                .map(|f| not_estimated_line(f, in_table))
                .collect(),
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
