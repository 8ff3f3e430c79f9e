//! Joint vectors and the limits that bound commanded displacements.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::fmt;

/// One value per neck joint, in chain order (radians unless stated otherwise).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Joints {
    /// The first joint of the chain (iCub: neck pitch), about [`HeadModel::axes`]' first
    /// axis (the paper's y).
    ///
    /// [`HeadModel::axes`]: crate::HeadModel::axes
    pub tilt: f64,
    /// The second joint (iCub: neck roll), about the second axis (the paper's x).
    pub swing: f64,
    /// The third joint (iCub: neck yaw), about the third axis (the paper's z).
    pub pan: f64,
}

impl Joints {
    /// Every joint at 0.
    pub const ZERO: Joints = Joints::new(0.0, 0.0, 0.0);
    /// Joint names in chain order, as used in messages and reports.
    pub const NAMES: [&'static str; 3] = ["tilt", "swing", "pan"];

    /// The joints in chain order.
    pub const fn new(tilt: f64, swing: f64, pan: f64) -> Self {
        Joints { tilt, swing, pan }
    }

    /// The same value `v` on every joint.
    pub fn splat(v: f64) -> Self {
        Joints::new(v, v, v)
    }

    /// From `[tilt, swing, pan]`.
    pub fn from_array(a: [f64; 3]) -> Self {
        Joints::new(a[0], a[1], a[2])
    }

    /// As `[tilt, swing, pan]`.
    pub fn to_array(self) -> [f64; 3] {
        [self.tilt, self.swing, self.pan]
    }

    /// From the column vector `(tilt, swing, pan)`.
    pub fn from_vector(v: &Vector3<f64>) -> Self {
        Joints::new(v[0], v[1], v[2])
    }

    /// As the column vector `(tilt, swing, pan)`, for the linear algebra.
    pub fn to_vector(self) -> Vector3<f64> {
        Vector3::new(self.tilt, self.swing, self.pan)
    }

    /// `f` applied to each joint.
    pub fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Joints::new(f(self.tilt), f(self.swing), f(self.pan))
    }

    /// `f` applied joint by joint to `self` and `o`.
    pub fn zip(self, o: Joints, f: impl Fn(f64, f64) -> f64) -> Self {
        Joints::new(
            f(self.tilt, o.tilt),
            f(self.swing, o.swing),
            f(self.pan, o.pan),
        )
    }

    /// Largest absolute component.
    pub fn max_abs(self) -> f64 {
        self.tilt.abs().max(self.swing.abs()).max(self.pan.abs())
    }

    /// The Euclidean norm of the three values.
    pub fn norm(self) -> f64 {
        self.to_vector().norm()
    }

    /// Whether no value is NaN or infinite.
    pub fn is_finite(self) -> bool {
        self.tilt.is_finite() && self.swing.is_finite() && self.pan.is_finite()
    }

    /// Each value converted from radians to degrees.
    pub fn to_degrees(self) -> Self {
        self.map(f64::to_degrees)
    }

    /// Each value converted from degrees to radians.
    pub fn to_radians(self) -> Self {
        self.map(f64::to_radians)
    }

    /// Reads "tilt,swing,pan" in degrees (as typed on a command line) into radians.
    pub fn parse_degrees(s: &str) -> Result<Joints, ParseJointsError> {
        let v: Vec<f64> = s
            .split(',')
            .map(|p| {
                let part = p.trim();
                part.parse::<f64>()
                    .map_err(|source| ParseJointsError::NotANumber {
                        part: part.to_string(),
                        source,
                    })
            })
            .collect::<Result<_, _>>()?;
        match v.as_slice() {
            [t, sw, p] if v.iter().all(|x| x.is_finite()) => {
                Ok(Joints::new(*t, *sw, *p).to_radians())
            }
            _ => Err(ParseJointsError::NotThreeFinite {
                input: s.to_string(),
            }),
        }
    }

    /// The `i`-th joint in chain order (0 tilt, 1 swing, 2 pan); panics for `i > 2`.
    pub fn get(self, i: usize) -> f64 {
        self.to_array()[i]
    }
}

impl std::ops::Add for Joints {
    type Output = Joints;
    fn add(self, o: Joints) -> Joints {
        self.zip(o, |a, b| a + b)
    }
}

impl std::ops::Sub for Joints {
    type Output = Joints;
    fn sub(self, o: Joints) -> Joints {
        self.zip(o, |a, b| a - b)
    }
}

impl std::ops::Neg for Joints {
    type Output = Joints;
    fn neg(self) -> Joints {
        self.map(|a| -a)
    }
}

impl std::ops::Mul<f64> for Joints {
    type Output = Joints;
    fn mul(self, k: f64) -> Joints {
        self.map(|a| a * k)
    }
}

impl fmt::Display for Joints {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = f.precision().unwrap_or(4);
        write!(
            f,
            "tilt {:.p$}, swing {:.p$}, pan {:.p$}",
            self.tilt, self.swing, self.pan
        )
    }
}

/// Text that [`Joints::parse_degrees`] cannot read as three angles.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ParseJointsError {
    /// One comma-separated part is not a number.
    #[error("{part:?}: {source}")]
    NotANumber {
        /// The part as typed (trimmed).
        part: String,
        /// What the number parser said.
        source: std::num::ParseFloatError,
    },
    /// The text is not exactly three finite numbers.
    #[error("expected three finite numbers \"tilt,swing,pan\" in degrees, got {input:?}")]
    NotThreeFinite {
        /// The text as given.
        input: String,
    },
}

/// A commanded displacement that the limits refuse.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LimitError {
    /// The target has a NaN or infinite component (a caller's bug or a corrupt message).
    #[error("target is not finite: {0}")]
    NotFinite(Joints),
    /// The target lies outside the joint's range.
    #[error(
        "{joint} target {:+.2}° is outside [{:+.2}°, {:+.2}°]",
        .value.to_degrees(),
        .min.to_degrees(),
        .max.to_degrees()
    )]
    OutOfRange {
        /// The joint's name ([`Joints::NAMES`]).
        joint: &'static str,
        /// The refused target (encoder displacement, radians).
        value: f64,
        /// The joint's lower limit (radians).
        min: f64,
        /// The joint's upper limit (radians).
        max: f64,
    },
}

/// How far past a joint limit a head may rest and still count as at the limit (radians,
/// 0.5°): a servo driven to its limit settles a few hundredths of a degree past it (0.04°
/// seen on the simulated iCub head), and a 12-bit encoder reads a tick (0.09°) either way.
/// A run that starts there plans from the limit itself ([`JointLimits::clamp_within`]);
/// further out, nothing moves.
pub const SETTLED_PAST_LIMIT: f64 = 0.5 * std::f64::consts::PI / 180.0;

/// Bounds on the commanded encoder displacement of each joint (radians).
///
/// They bound encoders, not true angles: before calibration the true angle is unknown, so a
/// robot's limits for calibration are its mechanical range shrunk by the largest offset it
/// may have at power-up.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    /// The lowest commanded encoder displacement of each joint (radians).
    pub min: Joints,
    /// The highest commanded encoder displacement of each joint (radians).
    pub max: Joints,
}

impl JointLimits {
    /// Symmetric limits `[-half_range, +half_range]` on every joint.
    pub fn symmetric(half_range: Joints) -> Self {
        JointLimits {
            min: -half_range,
            max: half_range,
        }
    }

    /// The limits used for the paper's experiment: ±1.0 rad of displacement on every joint,
    /// room enough to undo a start-up offset of π/6 and probe around it.
    pub fn paper() -> Self {
        JointLimits::symmetric(Joints::splat(1.0))
    }

    /// Refuses targets outside the limits.
    pub fn check(&self, target: Joints) -> Result<(), LimitError> {
        if !target.is_finite() {
            return Err(LimitError::NotFinite(target));
        }
        for i in 0..3 {
            let (v, lo, hi) = (target.get(i), self.min.get(i), self.max.get(i));
            if v < lo || v > hi {
                return Err(LimitError::OutOfRange {
                    joint: Joints::NAMES[i],
                    value: v,
                    min: lo,
                    max: hi,
                });
            }
        }
        Ok(())
    }

    /// The nearest target inside the limits.
    pub fn clamp(&self, target: Joints) -> Joints {
        Joints::new(
            target.tilt.clamp(self.min.tilt, self.max.tilt),
            target.swing.clamp(self.min.swing, self.max.swing),
            target.pan.clamp(self.min.pan, self.max.pan),
        )
    }

    /// `target` clamped into the limits when it is at most `tolerance` (radians) outside
    /// them ([`SETTLED_PAST_LIMIT`] for a pose a head rests at); refused otherwise, with
    /// the limits themselves in the error.
    pub fn clamp_within(&self, target: Joints, tolerance: f64) -> Result<Joints, LimitError> {
        let slack = Joints::splat(tolerance.max(0.0));
        let loose = JointLimits {
            min: self.min - slack,
            max: self.max + slack,
        };
        match loose.check(target) {
            Ok(()) => Ok(self.clamp(target)),
            Err(LimitError::NotFinite(t)) => Err(LimitError::NotFinite(t)),
            Err(_) => Err(self
                .check(target)
                .expect_err("outside the widened limits is outside the limits")),
        }
    }

    /// Whether the limits themselves make sense (finite, min <= max).
    pub fn is_valid(&self) -> bool {
        self.min.is_finite()
            && self.max.is_finite()
            && (0..3).all(|i| self.min.get(i) <= self.max.get(i))
    }
}

impl Default for JointLimits {
    fn default() -> Self {
        JointLimits::paper()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    #[test]
    fn degrees_typed_as_tilt_swing_pan_read_as_radians() {
        let j = Joints::parse_degrees(" 14, -9 ,12").unwrap();
        assert!((j - Joints::new(14.0, -9.0, 12.0).to_radians()).norm() < 1e-15);
        for bad in ["1,2", "1,2,3,4", "1,NaN,3", "1,inf,3"] {
            assert!(
                matches!(
                    Joints::parse_degrees(bad),
                    Err(ParseJointsError::NotThreeFinite { .. })
                ),
                "{bad:?} accepted"
            );
        }
        for bad in ["a,2,3", ""] {
            assert!(
                matches!(
                    Joints::parse_degrees(bad),
                    Err(ParseJointsError::NotANumber { .. })
                ),
                "{bad:?} accepted"
            );
        }
    }

    #[test]
    fn limits_refuse_out_of_range_and_nan() {
        let l = JointLimits::paper();
        assert!(l.check(Joints::new(0.5, -0.9, 1.0)).is_ok());
        assert!(matches!(
            l.check(Joints::new(0.0, 1.2, 0.0)),
            Err(LimitError::OutOfRange { joint: "swing", .. })
        ));
        assert!(matches!(
            l.check(Joints::new(f64::NAN, 0.0, 0.0)),
            Err(LimitError::NotFinite(_))
        ));
        assert_eq!(
            l.clamp(Joints::new(2.0, -3.0, 0.1)),
            Joints::new(1.0, -1.0, 0.1)
        );
    }
}
