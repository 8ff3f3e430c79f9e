//! Joint vectors and the limits that bound commanded displacements.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::fmt;

/// One value per neck joint, in chain order (radians unless stated otherwise).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Joints {
    pub tilt: f64,
    pub swing: f64,
    pub pan: f64,
}

impl Joints {
    pub const ZERO: Joints = Joints::new(0.0, 0.0, 0.0);
    /// Joint names in chain order, as used in messages and reports.
    pub const NAMES: [&'static str; 3] = ["tilt", "swing", "pan"];

    pub const fn new(tilt: f64, swing: f64, pan: f64) -> Self {
        Joints { tilt, swing, pan }
    }

    pub fn splat(v: f64) -> Self {
        Joints::new(v, v, v)
    }

    pub fn from_array(a: [f64; 3]) -> Self {
        Joints::new(a[0], a[1], a[2])
    }

    pub fn to_array(self) -> [f64; 3] {
        [self.tilt, self.swing, self.pan]
    }

    pub fn from_vector(v: &Vector3<f64>) -> Self {
        Joints::new(v[0], v[1], v[2])
    }

    pub fn to_vector(self) -> Vector3<f64> {
        Vector3::new(self.tilt, self.swing, self.pan)
    }

    pub fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Joints::new(f(self.tilt), f(self.swing), f(self.pan))
    }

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

    pub fn norm(self) -> f64 {
        self.to_vector().norm()
    }

    pub fn is_finite(self) -> bool {
        self.tilt.is_finite() && self.swing.is_finite() && self.pan.is_finite()
    }

    pub fn to_degrees(self) -> Self {
        self.map(f64::to_degrees)
    }

    pub fn to_radians(self) -> Self {
        self.map(f64::to_radians)
    }

    /// Reads "tilt,swing,pan" in degrees (as typed on a command line) into radians.
    pub fn parse_degrees(s: &str) -> Result<Joints, String> {
        let v: Vec<f64> = s
            .split(',')
            .map(|p| p.trim().parse::<f64>().map_err(|e| format!("{p:?}: {e}")))
            .collect::<Result<_, _>>()?;
        match v.as_slice() {
            [t, sw, p] if v.iter().all(|x| x.is_finite()) => {
                Ok(Joints::new(*t, *sw, *p).to_radians())
            }
            _ => Err(format!(
                "expected three finite numbers \"tilt,swing,pan\" in degrees, got {s:?}"
            )),
        }
    }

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

/// A commanded displacement that the limits refuse.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LimitError {
    /// The target has a NaN or infinite component (a caller's bug or a corrupt message).
    #[error("target is not finite: {0}")]
    NotFinite(Joints),
    /// The target lies outside the joint's range.
    #[error("{joint} target {value:.4} rad is outside [{min:.4}, {max:.4}] rad")]
    OutOfRange {
        joint: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
}

/// Bounds on the commanded encoder displacement of each joint (radians).
///
/// They bound encoders, not true angles: before calibration the true angle is unknown, so a
/// robot's limits for calibration are its mechanical range shrunk by the largest offset it
/// may have at power-up.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    pub min: Joints,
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
        for bad in ["1,2", "1,2,3,4", "a,2,3", "1,NaN,3", "1,inf,3", ""] {
            assert!(Joints::parse_degrees(bad).is_err(), "{bad:?} accepted");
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
