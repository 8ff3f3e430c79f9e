//! The chain check's configuration and its report.

use crate::Joints;
use serde::{Deserialize, Serialize};

/// How the chain check runs (part of [`MethodConfig`](crate::MethodConfig)): before the
/// first probe pose, a few degrees of tilt and of swing from the start, then pan after a
/// larger tilt (pan about a vertical axis moves no gravity when upright), each compared
/// with the model's prediction of the IMU's up direction; a mismatch stops the run before
/// any large move with a verdict that names the joint and the likely fix. The check reads
/// gravity only (the observations carry no gyroscope).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ChainCheckConfig {
    /// Run the check before the method. Off in the default configuration (the paper's
    /// protocol, the experiments); on for a robot ([`MethodConfig::for_robot`]).
    ///
    /// [`MethodConfig::for_robot`]: crate::MethodConfig::for_robot
    pub enabled: bool,
    /// The robot's names of the joints, for the verdict (default: tilt, swing, pan).
    pub names: [String; 3],
    /// Size of the tilt and swing moves (radians; default 3 degrees).
    pub step: f64,
    /// Tilt before the pan move (radians; default 15 degrees).
    pub pan_tilt: f64,
    /// Size of the pan move (radians; default 10 degrees).
    pub pan_step: f64,
    /// The largest start-up offset expected on any joint (radians): how far the start pose
    /// may be from zero (default 30 degrees, the paper's range).
    pub max_offset: f64,
    /// How many noise standard deviations a response must stand above the noise.
    pub z: f64,
    /// The most samples averaged at one pose.
    pub max_samples: usize,
}

impl Default for ChainCheckConfig {
    fn default() -> Self {
        ChainCheckConfig {
            enabled: false,
            names: Joints::NAMES.map(String::from),
            step: 3f64.to_radians(),
            pan_tilt: 15f64.to_radians(),
            pan_step: 10f64.to_radians(),
            max_offset: 30f64.to_radians(),
            z: 8.0,
            max_samples: 2000,
        }
    }
}

/// What one probe move found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Finding {
    /// The IMU turned the model's way.
    Agrees,
    /// It turned the other way: the joint's sign is reversed.
    Reversed,
    /// It turned about another axis.
    OtherAxis,
    /// It did not turn measurably.
    NoResponse,
}

/// One joint's probe: the move, what the IMU did and what the model expected.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointFinding {
    /// Chain index (0 tilt, 1 swing, 2 pan).
    pub joint: usize,
    /// The joint's name in the robot's model (`joint_names`: the URDF's, or tilt, swing, pan).
    pub name: String,
    /// The move (radians of encoder displacement).
    pub step: f64,
    /// The measured change of the up direction in the IMU frame.
    pub measured: [f64; 3],
    /// The change the model predicts.
    pub predicted: [f64; 3],
    /// Angle between the two (degrees).
    pub angle_deg: f64,
    /// The measured change over its noise.
    pub snr: f64,
    /// What the probe says of the joint.
    pub finding: Finding,
}

/// The check's outcome, in the final report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChainCheckReport {
    /// Whether every probed joint turned as the model says.
    pub passed: bool,
    /// The verdict in words: what agreed, what did not and the likely fix.
    pub verdict: String,
    /// Angle between the up direction measured at the start and the model's (degrees).
    pub start_angle_deg: f64,
    /// Each probed joint's finding, in chain order.
    pub joints: Vec<JointFinding>,
    /// What the check could not verify.
    pub not_checked: Vec<String>,
    /// The check's moves (its probes and the move back to the start).
    pub moves: usize,
    /// The check's IMU samples.
    pub samples: usize,
}
