//! What the data can and cannot say: a joint whose offset the poses do not determine (it
//! must not be applied), and an uncertainty that is not meaningful yet (too few poses for
//! the parameters, or poses that do not separate them).

use crate::estimate::cramer_rao_bound;
use crate::extended::{Identifiability, Parameter};
use crate::{Joints, MethodConfig, PoseMeasurement};
use serde::{Deserialize, Serialize};
use std::fmt;

/// One of the neck's three joints, in chain order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Joint {
    /// The first joint (iCub: neck pitch).
    Tilt,
    /// The second joint (iCub: neck roll).
    Swing,
    /// The third joint (iCub: neck yaw).
    Pan,
}

impl Joint {
    /// The three, in chain order.
    pub const ALL: [Joint; 3] = [Joint::Tilt, Joint::Swing, Joint::Pan];

    /// Its index in [`Joints`] (`Joints::get`).
    pub fn index(self) -> usize {
        self as usize
    }

    /// Its name in words ("pan").
    pub fn name(self) -> &'static str {
        match self {
            Joint::Tilt => "tilt",
            Joint::Swing => "swing",
            Joint::Pan => "pan",
        }
    }
}

impl fmt::Display for Joint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A joint's 1-sigma above which the data are said not to determine its offset (radians,
/// 5 degrees): its 2-sigma error would then exceed a typical start-up offset, so applying
/// it would likely leave the joint worse than not touching it.
pub const UNDETERMINED_SIGMA: f64 = 5.0 * std::f64::consts::PI / 180.0;

/// A joint whose offset the data cannot determine: its estimate must not be applied.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UndeterminedJoint {
    /// Which joint.
    pub joint: Joint,
    /// The 1-sigma the data leave it (radians; infinite, `null` in JSON, when they give no
    /// information at all).
    #[serde(with = "crate::extended::json_float::infinite")]
    pub sigma: f64,
    /// Why, in words.
    pub reason: String,
}

impl UndeterminedJoint {
    /// The joint is undetermined when `sigma` exceeds [`UNDETERMINED_SIGMA`] (or is not a
    /// number); `why` says which data gave that sigma.
    pub fn check(joint: Joint, sigma: f64, why: &str) -> Option<Self> {
        (sigma.is_nan() || sigma > UNDETERMINED_SIGMA).then(|| UndeterminedJoint {
            joint,
            sigma: if sigma.is_nan() { f64::INFINITY } else { sigma },
            reason: if sigma.is_finite() {
                format!(
                    "{why}; 1σ {:.1}° is over {:.0}°",
                    sigma.to_degrees(),
                    UNDETERMINED_SIGMA.to_degrees()
                )
            } else {
                format!("{why}; the poses give no information about it")
            },
        })
    }

    /// Every joint of `sigma` over [`UNDETERMINED_SIGMA`].
    pub fn from_sigma(sigma: Joints, why: &str) -> Vec<Self> {
        Joint::ALL
            .into_iter()
            .filter_map(|j| Self::check(j, sigma.get(j.index()), why))
            .collect()
    }
}

impl fmt::Display for UndeterminedJoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} cannot be determined from these poses: {}",
            self.joint, self.reason
        )
    }
}

/// Offsets with every undetermined joint's left out (zero: that joint's zero is not
/// touched); `None` when every joint is undetermined.
pub fn determined_part(offsets: Joints, undetermined: &[UndeterminedJoint]) -> Option<Joints> {
    let mut a = offsets.to_array();
    for u in undetermined {
        a[u.joint.index()] = 0.0;
    }
    let none_left = Joint::ALL
        .iter()
        .all(|j| undetermined.iter().any(|u| u.joint == *j));
    (!none_left).then(|| Joints::from_array(a))
}

/// Why a sigma computed from `poses` is not meaningful yet, if it is not: fewer readings
/// than the model has parameters (a reading: the two degrees of freedom of a direction, or
/// three of an orientation or of a raw specific force), or poses whose information, without
/// any prior, does not separate every parameter. Until then a fit's sigma comes from its
/// priors or its linearisation, not from the data, and can be many times too small.
pub fn uncertainty_withheld(
    config: &MethodConfig,
    poses: &[PoseMeasurement],
    at: Joints,
) -> Option<String> {
    let n = poses.len();
    let (parameters, per_pose) = if config.model.is_paper() {
        let model = config.measurement_model();
        let dof = if model.full_matrix { 3 } else { 2 };
        (model.parameter_count(), dof)
    } else {
        let free = config.free_slots();
        let count = free.iter().filter(|f| **f).count();
        // An orientation, or a raw specific force (its length carries scale and bias).
        (count, 3)
    };
    let readings = n * per_pose;
    if readings <= parameters {
        return Some(format!(
            "{n} pose{} give {readings} readings for {parameters} parameters",
            if n == 1 { "" } else { "s" }
        ));
    }
    let var = config.noise.entry_variance(config.imu);
    if config.model.is_paper() {
        if var <= 0.0 {
            return None;
        }
        let visited: Vec<(Joints, f64)> = poses
            .iter()
            .map(|p| (p.encoders, p.samples.max(1) as f64 / var))
            .collect();
        return match cramer_rao_bound(&config.measurement_model(), at, &visited) {
            Ok(c) if (0..3).all(|i| c[(i, i)].is_finite() && c[(i, i)] >= 0.0) => None,
            _ => Some("the poses so far do not separate the offsets".into()),
        };
    }
    let x = config.start_vector(at, None);
    let fisher = config
        .extended_model()
        .fisher(&x, &MethodConfig::visited(poses));
    let free = config.free_slots();
    let params: Vec<Parameter> = (0..free.len())
        .filter(|&i| free[i])
        .map(Parameter::at)
        .collect();
    let id = Identifiability::of(&fisher, &params);
    if id.identifiable() {
        None
    } else {
        let blocking: Vec<String> = id.blocking().map(|f| f.text.clone()).collect();
        Some(format!(
            "the poses so far do not separate every parameter ({})",
            blocking.join("; ")
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    #[test]
    fn a_joint_is_undetermined_above_the_threshold_and_left_out_of_what_is_applied() {
        let s = Joints::new(0.001, 0.002, 2.0 * UNDETERMINED_SIGMA);
        let u = UndeterminedJoint::from_sigma(s, "the start pose");
        assert_eq!(u.len(), 1);
        assert_eq!(u[0].joint, Joint::Pan);
        assert!(
            u[0].to_string().contains("pan cannot be determined"),
            "{}",
            u[0]
        );
        let o = Joints::new(0.1, -0.2, 0.3);
        assert_eq!(determined_part(o, &u), Some(Joints::new(0.1, -0.2, 0.0)));
        assert_eq!(determined_part(o, &[]), Some(o));
        let all = UndeterminedJoint::from_sigma(Joints::splat(f64::INFINITY), "x");
        assert_eq!(all.len(), 3);
        assert_eq!(determined_part(o, &all), None);
        let json = serde_json::to_string(&all[0]).unwrap();
        assert!(json.contains("\"sigma\":null"), "{json}");
        let back: UndeterminedJoint = serde_json::from_str(&json).unwrap();
        assert!(back.sigma.is_infinite());
    }
}
