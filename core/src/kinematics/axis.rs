//! Rotation axes: the principal axes of a frame, and a joint's axis as any unit vector.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// A principal axis of a joint frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// The x axis.
    X,
    /// The y axis.
    Y,
    /// The z axis.
    Z,
}

impl Axis {
    /// The axis as a unit vector.
    pub fn unit(self) -> Vector3<f64> {
        match self {
            Axis::X => Vector3::x(),
            Axis::Y => Vector3::y(),
            Axis::Z => Vector3::z(),
        }
    }

    /// The index of the axis (x 0, y 1, z 2).
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// The lowercase name, `x`, `y` or `z`.
    pub fn name(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }
}

/// A joint axis that is not a direction: zero, or not finite.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AxisError {
    /// The vector has a NaN or infinite component, or is (nearly) zero.
    #[error("a joint axis must be a finite, non-zero vector, got [{}, {}, {}]", .0[0], .0[1], .0[2])]
    NotADirection([f64; 3]),
    /// A name other than `x`, `y`, `z` with an optional sign.
    #[error("unknown axis {0:?} (expected x, y, z, -x, -y, -z or a vector [x, y, z])")]
    UnknownName(String),
}

/// The axis of a revolute joint: a unit vector (in the frame the model states), positive
/// rotation right-handed about it. Written as `"x"`, `"-y"`… when it is a principal axis
/// exactly, else as a vector `[x, y, z]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "AxisText", into = "AxisText")]
pub struct JointAxis {
    v: [f64; 3],
}

impl JointAxis {
    /// The axis along `v`, normalised; refuses a zero or non-finite vector.
    pub fn new(v: Vector3<f64>) -> Result<Self, AxisError> {
        let n = v.norm();
        if !(n.is_finite() && n > 1e-9) {
            return Err(AxisError::NotADirection([v.x, v.y, v.z]));
        }
        let u = v / n;
        Ok(JointAxis { v: [u.x, u.y, u.z] })
    }

    /// A principal axis, `-axis` when `negative`.
    pub fn principal(axis: Axis, negative: bool) -> Self {
        let s = if negative { -1.0 } else { 1.0 };
        let u = axis.unit() * s;
        JointAxis { v: [u.x, u.y, u.z] }
    }

    /// The unit vector.
    pub fn unit(&self) -> Vector3<f64> {
        Vector3::from(self.v)
    }

    /// The same axis turned the other way (the joint's sign reversed).
    pub fn reversed(&self) -> Self {
        JointAxis {
            v: [-self.v[0], -self.v[1], -self.v[2]],
        }
    }

    /// The principal axis this one is exactly, with its sign (`true`: negative), if it is.
    pub fn as_principal(&self) -> Option<(Axis, bool)> {
        [Axis::X, Axis::Y, Axis::Z].into_iter().find_map(|a| {
            let c = self.v[a.index()];
            let others = (0..3).filter(|&i| i != a.index()).all(|i| self.v[i] == 0.0);
            (others && c.abs() == 1.0).then_some((a, c < 0.0))
        })
    }

    /// The principal axis closest to this one, with its sign (`true`: negative).
    pub fn dominant(&self) -> (Axis, bool) {
        let a = [Axis::X, Axis::Y, Axis::Z]
            .into_iter()
            .max_by(|a, b| self.v[a.index()].abs().total_cmp(&self.v[b.index()].abs()))
            .unwrap_or(Axis::X);
        (a, self.v[a.index()] < 0.0)
    }

    /// A short description: `+y`, `-x`, or the vector to 4 decimals.
    pub fn describe(&self) -> String {
        match self.as_principal() {
            Some((a, neg)) => format!("{}{}", if neg { "-" } else { "+" }, a.name()),
            None => format!("[{:.4}, {:.4}, {:.4}]", self.v[0], self.v[1], self.v[2]),
        }
    }

    /// `ROT_axis(theta)` by Rodrigues' formula (exact `rot` for a principal axis).
    pub fn rotation(&self, theta: f64) -> Matrix3<f64> {
        if let Some((a, neg)) = self.as_principal() {
            return super::rot(a, if neg { -theta } else { theta });
        }
        let k = super::skew(&self.unit());
        let (s, c) = theta.sin_cos();
        Matrix3::identity() + k * s + k * k * (1.0 - c)
    }

    /// `d ROT_axis(theta) / d theta = [axis]x · ROT_axis(theta)`.
    pub fn rotation_derivative(&self, theta: f64) -> Matrix3<f64> {
        super::skew(&self.unit()) * self.rotation(theta)
    }
}

impl From<Axis> for JointAxis {
    fn from(a: Axis) -> Self {
        JointAxis::principal(a, false)
    }
}

/// How an axis is written in TOML and JSON.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(untagged)]
enum AxisText {
    Name(String),
    Vector([f64; 3]),
}

impl TryFrom<AxisText> for JointAxis {
    type Error = AxisError;
    fn try_from(t: AxisText) -> Result<Self, AxisError> {
        match t {
            AxisText::Vector(v) => JointAxis::new(Vector3::from(v)),
            AxisText::Name(s) => {
                let (neg, rest) = match s.trim() {
                    n if n.starts_with('-') => (true, &n[1..]),
                    n if n.starts_with('+') => (false, &n[1..]),
                    n => (false, n),
                };
                let axis = match rest.to_ascii_lowercase().as_str() {
                    "x" => Axis::X,
                    "y" => Axis::Y,
                    "z" => Axis::Z,
                    _ => return Err(AxisError::UnknownName(s)),
                };
                Ok(JointAxis::principal(axis, neg))
            }
        }
    }
}

impl From<JointAxis> for AxisText {
    fn from(a: JointAxis) -> Self {
        match a.as_principal() {
            Some((axis, neg)) => {
                AxisText::Name(format!("{}{}", if neg { "-" } else { "" }, axis.name()))
            }
            None => AxisText::Vector(a.v),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::rot;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    #[test]
    fn names_and_vectors_read_and_write_back() {
        for (text, unit) in [
            ("\"y\"", Vector3::y()),
            ("\"-x\"", -Vector3::x()),
            ("\"+z\"", Vector3::z()),
            ("[0.0, 3.0, 4.0]", Vector3::new(0.0, 0.6, 0.8)),
        ] {
            let a: JointAxis = serde_json::from_str(text).unwrap();
            assert!((a.unit() - unit).norm() < 1e-15, "{text}");
            let back: JointAxis =
                serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
            assert_eq!(back, a);
        }
        assert_eq!(
            serde_json::to_string(&JointAxis::principal(Axis::X, true)).unwrap(),
            "\"-x\""
        );
        for bad in ["\"w\"", "[0.0, 0.0, 0.0]", "\"--x\"", "[1.0, 2.0]"] {
            assert!(serde_json::from_str::<JointAxis>(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn rodrigues_equals_principal_rotations_and_its_derivative_is_exact() {
        let tilted = JointAxis::new(Vector3::new(1e-7, 1.0, 0.0)).unwrap();
        for theta in [-2.0, -0.3, 0.0, 0.4, 3.0] {
            assert_eq!(
                JointAxis::from(Axis::Y).rotation(theta),
                rot(Axis::Y, theta)
            );
            assert_eq!(
                JointAxis::principal(Axis::X, true).rotation(theta),
                rot(Axis::X, -theta)
            );
            assert!((tilted.rotation(theta) - rot(Axis::Y, theta)).norm() < 1e-6);
            let h = 1e-6;
            let fd = (tilted.rotation(theta + h) - tilted.rotation(theta - h)) / (2.0 * h);
            assert!((fd - tilted.rotation_derivative(theta)).norm() < 1e-8);
        }
    }
}
