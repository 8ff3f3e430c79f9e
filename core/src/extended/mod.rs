//! The extended model: the error sources of a real head beyond the three offsets, their
//! estimate, what the poses can and cannot tell apart, and pose design for the head's zero.
//!
//! ## The parameters
//! Every parameter has a fixed slot in one vector of [`PARAMETERS`] values (so the numerics
//! use fixed-size matrices; parameters a method does not estimate are held at given values):
//!
//! | slot | parameter | unit | what |
//! | --- | --- | --- | --- |
//! | 0-2 | tilt, swing, pan offset | rad | the start-up offsets `theta0`: the head's zero |
//! | 3-5 | mount x, y, z | rad | the IMU's misalignment after the nominal mount `3RS`: `M = ROTz(z)·ROTx(x)·ROTy(y)` |
//! | 6-8 | bias x, y, z | m/s² | the accelerometer's bias, in the sensor frame |
//! | 9-11 | scale x, y, z | 1 | the accelerometer's scale error (`1 + s` times the true value) |
//! | 12-13 | chest pitch, roll | rad | the chest's tilt from level: `C = ROTx(roll)·ROTy(pitch)` |
//! | 14 | azimuth `psi` | rad | the body's heading (orientation IMUs only) |
//!
//! ## The measurement
//! With true joint angles `q = e + theta0` and `A(q) = 0R3(q)·3RS` (the head model):
//! - an orientation IMU reports `GRS = ROTz(psi) · C · A(q) · M` (every entry, noise variance
//!   `orientation_variance` per sample);
//! - an accelerometer at rest reports the specific force `f = S · g · u + b`, where
//!   `u = Mᵀ · A(q)ᵀ · Cᵀ · z` is the up direction in the sensor frame, `S = diag(1 + s)` and `b`
//!   the bias (noise `accel_std` per component and sample). The chest's tilt is a rotation of
//!   gravity's direction in the base frame, `Cᵀ · z`.
//!
//! With no error sources this is the paper's model (`M = C = I`, `S = I`, `b = 0`).
//!
//! ## What cannot be told apart (and is therefore not estimated)
//! For the iCub's chain, the mount's z rotation is a rotation about the pan axis: only its sum
//! with the pan offset is seen, so the pan zero is relative to the IMU's yaw on the head as the
//! robot's model states it. The chest's pitch is a rotation about the tilt axis: only its sum
//! with the tilt offset is seen. The chest is therefore an input ([`Chest`]): given, or assumed
//! level, and the report says what that assumption does to the zeros. The
//! [`Identifiability`] report finds such combinations from the Fisher information of any
//! design, in words.

mod bound;
mod design;
mod fit;
mod identify;
pub(crate) mod json_float;
mod model;
mod params;
mod report;

pub use design::{
    DesignPrior, ExtendedDesigner, PlanGoal, SAMPLE_OPTIONS, TimePlan, offsets_bound,
};
pub use fit::{ExtendedEstimate, FitError, FitOptions, estimate_extended};
pub use identify::{Finding, Identifiability, Severity};
pub use model::{ExtendedModel, ExtendedPose, M15, PoseError, V15};
pub use params::{Parameter, ParameterSet, Unit};
pub use report::{ChestReport, ModelReport, ParameterValue, chest_effect};

use crate::{ImuKind, Joints};
use serde::{Deserialize, Serialize};

/// Number of parameter slots.
pub const PARAMETERS: usize = 15;

/// The IMU's error sources (the simulator's truth, or an estimate).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ErrorSources {
    /// Misalignment after the nominal mount about the sensor's x, y, z (radians).
    pub mount: [f64; 3],
    /// Accelerometer bias per sensor axis (m/s²).
    pub bias: [f64; 3],
    /// Accelerometer scale error per sensor axis (the reading is `1 + scale` times the truth).
    pub scale: [f64; 3],
}

impl ErrorSources {
    /// No error sources: a perfectly mounted, unbiased, unscaled IMU (the paper's).
    pub const NONE: ErrorSources = ErrorSources {
        mount: [0.0; 3],
        bias: [0.0; 3],
        scale: [0.0; 3],
    };

    /// Whether every value is finite.
    pub fn is_finite(&self) -> bool {
        self.mount
            .iter()
            .chain(&self.bias)
            .chain(&self.scale)
            .all(|v| v.is_finite())
    }
}

/// The chest's tilt from level: `C = ROTx(roll) · ROTy(pitch)` (radians).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ChestTilt {
    /// Rotation about the y axis of the level frame `{0}` (radians).
    pub pitch: f64,
    /// Rotation about the x axis of the level frame `{0}` (radians).
    pub roll: f64,
}

impl ChestTilt {
    /// A level chest.
    pub const LEVEL: ChestTilt = ChestTilt {
        pitch: 0.0,
        roll: 0.0,
    };
}

/// What the method knows of the chest's tilt: it cannot be estimated from the head's IMU
/// (its pitch is the tilt offset's twin), so it is an input.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "chest", rename_all = "snake_case")]
pub enum Chest {
    /// Assumed level: the zeros found are level with gravity, not with the chest; the report
    /// says by how much a tilted chest moves them.
    #[default]
    Level,
    /// Given (from a second IMU on the chest or waist, or a level): the zeros found are the
    /// chest's.
    Given {
        /// Rotation about the y axis of the level frame `{0}` (radians).
        pitch: f64,
        /// Rotation about the x axis of the level frame `{0}` (radians).
        roll: f64,
    },
}

impl Chest {
    /// The tilt assumed: zero for [`Chest::Level`].
    pub fn tilt(&self) -> ChestTilt {
        match *self {
            Chest::Level => ChestTilt::LEVEL,
            Chest::Given { pitch, roll } => ChestTilt { pitch, roll },
        }
    }
}

/// A Gaussian prior on one parameter (e.g. a datasheet's bias spec).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Prior {
    /// The parameter it holds.
    pub parameter: Parameter,
    /// The prior's mean, in the parameter's unit ([`Parameter::unit`]).
    pub mean: f64,
    /// 1-sigma, in the parameter's unit; must be positive.
    pub sigma: f64,
}

/// The model a method fits: which error sources it estimates, the chest, and priors.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ErrorModel {
    /// Which error sources are estimated beside the offsets.
    pub set: ParameterSet,
    /// The chest's tilt, an input.
    pub chest: Chest,
    /// Priors on any parameters (a datasheet's spreads).
    pub priors: Vec<Prior>,
}

impl ErrorModel {
    /// The paper's model: offsets only, chest level, no priors (the original estimators).
    pub fn is_paper(&self) -> bool {
        self.set.is_offsets_only() && self.chest == Chest::Level && self.priors.is_empty()
    }

    /// The recommended set for `kind`, chest level.
    pub fn recommended(kind: ImuKind) -> Self {
        ErrorModel {
            set: ParameterSet::recommended(kind),
            ..ErrorModel::default()
        }
    }

    /// Refuses what cannot be fitted: bias or scale for an orientation IMU, priors on a
    /// parameter that is not estimated, or a prior's sigma that is not positive.
    pub fn check(&self, kind: ImuKind) -> Result<(), ModelError> {
        self.set.check(kind)?;
        let mask = self.set.mask(kind);
        for p in &self.priors {
            if !(p.sigma.is_finite() && p.sigma > 0.0 && p.mean.is_finite()) {
                return Err(ModelError::BadPrior(p.parameter));
            }
            if !mask[p.parameter.index()] {
                return Err(ModelError::PriorOnFixed(p.parameter));
            }
        }
        let c = self.chest.tilt();
        if !(c.pitch.is_finite() && c.roll.is_finite() && c.pitch.abs() < 0.5 && c.roll.abs() < 0.5)
        {
            return Err(ModelError::BadChest);
        }
        Ok(())
    }
}

/// A model configuration that cannot be fitted. All are the configuration's fault.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// Bias and scale are the accelerometer's; an orientation IMU's output has neither.
    #[error(
        "parameter set {0} asks for accelerometer bias or scale, but the IMU reports orientation (use offsets or offsets+mount)"
    )]
    AccelerometerOnly(ParameterSet),
    /// A set name with an unknown part.
    #[error("unknown parameter set {0:?} (expected offsets, +mount, +bias, +scale joined by '+')")]
    UnknownSet(String),
    /// A prior with a non-positive or non-finite sigma or mean.
    #[error("the prior on {0} needs a finite mean and a positive, finite sigma")]
    BadPrior(Parameter),
    /// A prior on a parameter the set does not estimate.
    #[error("a prior on {0}, which the parameter set does not estimate")]
    PriorOnFixed(Parameter),
    /// A given chest tilt that is not finite or beyond 0.5 rad.
    #[error("the given chest tilt must be finite and within ±0.5 rad")]
    BadChest,
}

/// The full parameter vector from its parts.
pub fn full_vector(offsets: Joints, sources: &ErrorSources, chest: ChestTilt, psi: f64) -> V15 {
    let mut x = V15::zeros();
    x[0] = offsets.tilt;
    x[1] = offsets.swing;
    x[2] = offsets.pan;
    for i in 0..3 {
        x[3 + i] = sources.mount[i];
        x[6 + i] = sources.bias[i];
        x[9 + i] = sources.scale[i];
    }
    x[12] = chest.pitch;
    x[13] = chest.roll;
    x[14] = psi;
    x
}

/// The parts of a full parameter vector: offsets, error sources, chest, azimuth.
pub fn split_vector(x: &V15) -> (Joints, ErrorSources, ChestTilt, f64) {
    let mut s = ErrorSources::NONE;
    for i in 0..3 {
        s.mount[i] = x[3 + i];
        s.bias[i] = x[6 + i];
        s.scale[i] = x[9 + i];
    }
    (
        Joints::new(x[0], x[1], x[2]),
        s,
        ChestTilt {
            pitch: x[12],
            roll: x[13],
        },
        x[14],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    #[test]
    fn sets_parse_print_and_refuse() {
        for s in [
            "offsets",
            "offsets+mount",
            "offsets+mount+bias+scale",
            "offsets+bias",
        ] {
            assert_eq!(s.parse::<ParameterSet>().unwrap().to_string(), s);
        }
        assert_eq!(
            "+mount+scale".parse::<ParameterSet>().unwrap().to_string(),
            "offsets+mount+scale"
        );
        assert!("offsets+gyro".parse::<ParameterSet>().is_err());
        let acc = ParameterSet::recommended(ImuKind::Accelerometer);
        assert_eq!(acc.parameters(ImuKind::Accelerometer).len(), 11);
        assert!(acc.check(ImuKind::Orientation).is_err());
        let ori = ParameterSet::recommended(ImuKind::Orientation);
        assert_eq!(
            ori.parameters(ImuKind::Orientation),
            vec![
                Parameter::TiltOffset,
                Parameter::SwingOffset,
                Parameter::PanOffset,
                Parameter::MountX,
                Parameter::MountY,
                Parameter::Azimuth
            ]
        );
        let json = serde_json::to_string(&acc).unwrap();
        assert_eq!(json, "\"offsets+mount+bias+scale\"");
        assert_eq!(serde_json::from_str::<ParameterSet>(&json).unwrap(), acc);
    }

    #[test]
    fn vectors_round_trip_and_slots_are_consistent() {
        for (i, p) in Parameter::ALL.iter().enumerate() {
            assert_eq!(p.index(), i);
            assert_eq!(Parameter::at(i), *p);
        }
        let s = ErrorSources {
            mount: [0.01, -0.02, 0.03],
            bias: [0.04, 0.05, -0.06],
            scale: [0.007, -0.008, 0.009],
        };
        let c = ChestTilt {
            pitch: 0.02,
            roll: -0.01,
        };
        let x = full_vector(Joints::new(0.1, 0.2, 0.3), &s, c, 0.4);
        let (o, s2, c2, psi) = split_vector(&x);
        assert_eq!((o, s2, c2, psi), (Joints::new(0.1, 0.2, 0.3), s, c, 0.4));
    }

    #[test]
    fn model_checks_refuse_priors_on_fixed_parameters() {
        let mut m = ErrorModel::recommended(ImuKind::Orientation);
        assert!(m.check(ImuKind::Orientation).is_ok());
        m.priors.push(Prior {
            parameter: Parameter::BiasX,
            mean: 0.0,
            sigma: 0.05,
        });
        assert_eq!(
            m.check(ImuKind::Orientation),
            Err(ModelError::PriorOnFixed(Parameter::BiasX))
        );
        m.priors[0].parameter = Parameter::MountX;
        m.priors[0].sigma = 0.0;
        assert_eq!(
            m.check(ImuKind::Orientation),
            Err(ModelError::BadPrior(Parameter::MountX))
        );
    }
}
