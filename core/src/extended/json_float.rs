//! JSON has no infinity and no NaN (serde_json writes them as `null`, and then cannot read
//! them back as numbers): the report's values that may be either say so, and read `null`
//! back as what it stood for.

use serde::{Deserialize, Deserializer, Serializer};

/// An `f64` that may be infinite (a condition number): `null` in JSON when not finite, read
/// back as infinity.
pub mod infinite {
    use super::*;

    /// Writes a finite value as a number, any other as `null`.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_none()
        }
    }

    /// Reads a number, or `null` as infinity.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
    }
}

/// A 3x2 matrix whose entries may be NaN (not computable): `null` entries in JSON.
pub mod nan_matrix {
    use super::*;
    use serde::Serialize;

    /// Writes each finite entry as a number, any other as `null`.
    pub fn serialize<S: Serializer>(m: &[[f64; 2]; 3], s: S) -> Result<S::Ok, S::Error> {
        m.map(|row| row.map(|v| v.is_finite().then_some(v)))
            .serialize(s)
    }

    /// Reads numbers, and `null` entries as NaN.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[[f64; 2]; 3], D::Error> {
        let m = <[[Option<f64>; 2]; 3]>::deserialize(d)?;
        Ok(m.map(|row| row.map(|v| v.unwrap_or(f64::NAN))))
    }
}

#[cfg(test)]
mod tests {
    use crate::extended::{Finding, Parameter, Severity};
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    #[test]
    fn an_infinite_condition_round_trips_through_json() {
        let f = Finding {
            severity: Severity::NotSeparable,
            parameters: vec![Parameter::MountZ, Parameter::PanOffset],
            condition: f64::INFINITY,
            text: "mount z and pan offset: only their sum is seen".into(),
        };
        let json = serde_json::to_string(&f).unwrap();
        assert!(json.contains("\"condition\":null"), "{json}");
        assert_eq!(serde_json::from_str::<Finding>(&json).unwrap(), f);
        let g = Finding {
            condition: 4.0e6,
            ..f
        };
        let json = serde_json::to_string(&g).unwrap();
        assert_eq!(serde_json::from_str::<Finding>(&json).unwrap(), g);
    }
}
