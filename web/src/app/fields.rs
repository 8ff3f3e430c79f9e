//! The typed inputs, validated where they are typed: each field's text, and why it cannot be
//! used when it cannot (shown beside it, with the range allowed). Nothing is clamped or
//! ignored in silence: an invalid field blocks what depends on it until it is corrected.

use super::error::{AppError, FieldError};
use super::model::ModelChoice;
use headcal_core::experiment::realistic::RealisticConfig;
use headcal_core::presets::ImuPreset;
use headcal_core::protocol::MAX_SAMPLES_PER_REQUEST;
use headcal_core::sim::SimConfig;
use headcal_core::{Joints, MethodConfig};
use std::collections::BTreeMap;

/// The offline demo's random truth: each offset uniform in ±this (degrees).
pub const RANDOM_TRUTH_DEG: f64 = 30.0;

/// The largest true offset the offline demo takes (degrees): the box the methods assume
/// the offsets lie in (`MethodConfig::prior_half_width`, 0.7 rad), rounded down.
pub fn truth_max_deg() -> f64 {
    MethodConfig::default()
        .prior_half_width
        .to_degrees()
        .floor()
}

/// The fields the console validates, by their `data-field` names.
pub const TRUTH_FIELDS: [&str; 3] = ["truth-tilt", "truth-swing", "truth-pan"];

/// The largest seed (what a number field holds exactly).
pub const MAX_SEED: u64 = (1 << 53) - 1;

/// A true offset in degrees: empty is random, else a number within ±[`truth_max_deg`].
pub fn truth_deg(text: &str) -> Result<Option<f64>, FieldError> {
    let t = text.trim();
    if t.is_empty() {
        return Ok(None);
    }
    let max = truth_max_deg();
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() && v.abs() <= max => Ok(Some(v)),
        _ => Err(FieldError::Truth {
            text: t.into(),
            max,
        }),
    }
}

/// Samples per pose: a whole number from 1 to the bridge's largest request.
pub fn samples(text: &str) -> Result<usize, FieldError> {
    let t = text.trim();
    match t.parse::<usize>() {
        Ok(n) if (1..=MAX_SAMPLES_PER_REQUEST).contains(&n) => Ok(n),
        _ => Err(FieldError::Samples(t.into())),
    }
}

/// The largest target the designed method takes (degrees): beyond it, the fixed design's
/// first poses already give more than anyone should trust.
pub const MAX_TARGET_DEG: f64 = 5.0;

/// The designed method's target 1σ on the head's zero (degrees, `--target-deg`): empty for
/// the fixed design (K samples at every pose), else a number above 0 and at most
/// [`MAX_TARGET_DEG`].
pub fn target_deg(text: &str) -> Result<Option<f64>, FieldError> {
    let t = text.trim();
    if t.is_empty() {
        return Ok(None);
    }
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= MAX_TARGET_DEG => Ok(Some(v)),
        _ => Err(FieldError::Target(t.into())),
    }
}

/// The offline demo's IMU preset: empty for the paper's head (no error sources), else a
/// preset's name (`bno055`, `xsens-mtx`, `paper`).
pub fn sim_preset(text: &str) -> Result<Option<ImuPreset>, FieldError> {
    let t = text.trim();
    if t.is_empty() || t == "none" {
        return Ok(None);
    }
    Ok(Some(t.parse()?))
}

/// The offline demo's seed: a whole number from 0 to [`MAX_SEED`].
pub fn seed(text: &str) -> Result<u64, FieldError> {
    let t = text.trim();
    match t.parse::<u64>() {
        Ok(n) if n <= MAX_SEED => Ok(n),
        _ => Err(FieldError::Seed(t.into())),
    }
}

/// The fields' texts and their errors.
#[derive(Clone, Debug, PartialEq)]
pub struct Form {
    pub truth: [String; 3],
    pub seed: String,
    pub samples: String,
    /// The designed method's target (degrees), empty for the fixed design.
    pub target: String,
    /// The offline demo's IMU preset, empty for none.
    pub preset: String,
    /// The designed method's model set ([`super::model::ModelChoice::value`]).
    pub model: String,
    errors: BTreeMap<&'static str, FieldError>,
}

impl Default for Form {
    fn default() -> Self {
        Form {
            truth: Default::default(),
            seed: "1".into(),
            samples: "10".into(),
            target: String::new(),
            preset: String::new(),
            model: "auto".into(),
            errors: BTreeMap::new(),
        }
    }
}

impl Form {
    /// Takes a field's new text; `false` for a field this form does not hold.
    pub fn set(&mut self, name: &str, text: &str) -> bool {
        let (key, check): (&'static str, Result<(), FieldError>) = match name {
            "seed" => {
                self.seed = text.into();
                ("seed", seed(text).map(drop))
            }
            "samples" => {
                self.samples = text.into();
                ("samples", samples(text).map(drop))
            }
            "target" => {
                self.target = text.into();
                ("target", target_deg(text).map(drop))
            }
            "model" => {
                self.model = text.into();
                (
                    "model",
                    ModelChoice::parse(text).map(drop).map_err(Into::into),
                )
            }
            "sim-preset" => {
                self.preset = text.into();
                ("sim-preset", sim_preset(text).map(drop))
            }
            other => match TRUTH_FIELDS.iter().position(|f| *f == other) {
                Some(k) => {
                    self.truth[k] = text.into();
                    (TRUTH_FIELDS[k], truth_deg(text).map(drop))
                }
                None => return false,
            },
        };
        match check {
            Ok(()) => self.errors.remove(key),
            Err(e) => self.errors.insert(key, e),
        };
        true
    }

    /// Why a field's text cannot be used, if it cannot.
    pub fn error(&self, name: &str) -> Option<&FieldError> {
        self.errors.get(name)
    }

    /// The first invalid field of the offline demo's setup.
    pub fn sim_blocked(&self) -> Option<AppError> {
        [
            "truth-tilt",
            "truth-swing",
            "truth-pan",
            "seed",
            "sim-preset",
        ]
        .iter()
        .find_map(|&field| {
            self.error(field).map(|e| AppError::Field {
                field,
                error: e.clone(),
            })
        })
    }

    /// The offline demo's preset, when one is chosen and valid.
    pub fn preset(&self) -> Option<ImuPreset> {
        sim_preset(&self.preset).ok().flatten()
    }

    /// The designed method's model choice (auto while the field is in error).
    pub fn model(&self) -> ModelChoice {
        ModelChoice::parse(&self.model).unwrap_or_default()
    }

    /// The designed method's target (degrees), when one is typed and valid.
    pub fn target(&self) -> Option<f64> {
        target_deg(&self.target).ok().flatten()
    }

    /// The simulated head the offline demo's fields describe: with a preset, the realistic
    /// iCub head of `headcal experiment realistic` (its range, its IMU, error sources drawn
    /// from the seed within the preset's spreads); else the paper's head.
    pub fn sim_config(&self) -> Result<SimConfig, AppError> {
        if let Some(why) = self.sim_blocked() {
            return Err(why);
        }
        let field = |field| move |error| AppError::Field { field, error };
        let seed = seed(&self.seed).map_err(field("seed"))?;
        let mut sim = match sim_preset(&self.preset).map_err(field("sim-preset"))? {
            Some(preset) => RealisticConfig {
                seed,
                preset,
                ..RealisticConfig::default()
            }
            .trial_head(0),
            None => SimConfig::random(seed, RANDOM_TRUTH_DEG.to_radians()),
        };
        let mut o = sim.offsets.to_array();
        for (k, text) in self.truth.iter().enumerate() {
            if let Some(v) = truth_deg(text).map_err(field(TRUTH_FIELDS[k]))? {
                o[k] = v.to_radians();
            }
        }
        sim.offsets = Joints::from_array(o);
        Ok(sim)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_range_values_are_refused_with_the_range() {
        let e = truth_deg("-9999").unwrap_err().to_string();
        assert!(e.contains("-40 to 40"), "{e}");
        assert_eq!(truth_deg(" 12.5 ").unwrap(), Some(12.5));
        assert_eq!(truth_deg("").unwrap(), None);
        assert!(truth_deg("NaN").is_err() && truth_deg("inf").is_err());
        for bad in ["0", "1000", "1.5", "-3", "ten"] {
            let e = samples(bad).unwrap_err().to_string();
            assert!(e.contains("1 to 100"), "{bad}");
        }
        assert_eq!(samples("100").unwrap(), 100);
        assert!(seed("-1").unwrap_err().to_string().contains("from 0"));
        assert_eq!(seed("42").unwrap(), 42);
    }

    #[test]
    fn the_form_keeps_each_fields_error_until_it_is_corrected() {
        let mut f = Form::default();
        assert!(f.sim_config().is_ok());
        assert!(f.set("truth-tilt", "-9999"));
        assert!(f.set("seed", "-1"));
        assert!(f.error("truth-tilt").is_some() && f.error("seed").is_some());
        let e = f.sim_config().unwrap_err().to_string();
        assert!(e.starts_with("truth-tilt"), "{e}");
        f.set("truth-tilt", "5");
        f.set("seed", "3");
        let sim = f.sim_config().unwrap();
        assert!((sim.offsets.tilt - 5f64.to_radians()).abs() < 1e-12);
        assert_eq!(
            sim.offsets.swing,
            SimConfig::random(3, RANDOM_TRUTH_DEG.to_radians())
                .offsets
                .swing
        );
        assert!(!f.set("url", "ws://x"));
    }
}
