//! The neck chain in a URDF: base link, three revolute joints, IMU link, and the
//! [`HeadModel`] they make.

use super::{JointKind, Urdf, UrdfError, UrdfJoint, UrdfLimit, rpy_matrix};
use crate::kinematics::{JointAxis, matrix_rows};
use crate::{HeadModel, JointLimits, Joints};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The IMU links tried, in order, when none is named: the iCub models' `head_imu_0` (the
/// head's IMU in the v2.5+ models) and `imu_frame` (older models and the iCub simulator).
pub const DEFAULT_IMU_LINKS: [&str; 2] = ["head_imu_0", "imu_frame"];

/// Which chain to take from a URDF.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ChainSpec {
    /// The link the neck is mounted on (iCub: `chest`).
    pub base_link: String,
    /// The three neck joints in chain order, tilt, swing, pan (iCub: neck pitch, roll, yaw).
    pub joints: [String; 3],
    /// The IMU's link; `None`: the first of [`DEFAULT_IMU_LINKS`] that exists.
    pub imu_link: Option<String>,
    /// Angles (radians) of revolute joints between the root link and the base (iCub: the
    /// torso's), by name; joints not given are at zero.
    pub base_angles: Vec<(String, f64)>,
}

impl Default for ChainSpec {
    fn default() -> Self {
        ChainSpec {
            base_link: "chest".into(),
            joints: ["neck_pitch".into(), "neck_roll".into(), "neck_yaw".into()],
            imu_link: None,
            base_angles: Vec::new(),
        }
    }
}

/// One neck joint as the URDF describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChainJoint {
    /// The joint's name in the URDF (iCub: `neck_pitch`).
    pub name: String,
    /// Its URDF type: revolute or continuous (the chain takes rotations only).
    pub kind: JointKind,
    /// Its axis in the base frame with every joint at zero.
    pub axis: JointAxis,
    /// Its `<limit>`, true joint angles (none for a continuous joint).
    pub limit: Option<UrdfLimit>,
}

/// The chain found in a URDF and the model it makes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UrdfHead {
    /// The head model: the three axes, the IMU's mount `3RS` and the base `0RB`, in the base frame.
    pub model: HeadModel,
    /// The robot's name (`<robot name>`).
    pub robot: String,
    /// The tree's root, whose +z is up (REP 103).
    pub root_link: String,
    /// The link the neck sits on, frame `{B}` (iCub: `chest`).
    pub base_link: String,
    /// The link the IMU is fixed to, frame `{S}`.
    pub imu_link: String,
    /// The three neck joints in chain order (tilt, swing, pan).
    pub joints: [ChainJoint; 3],
    /// The revolute joints between the root and the base, with the angles the base
    /// rotation was computed at (radians).
    pub base_joints: Vec<(String, f64)>,
}

fn names(joints: &[&UrdfJoint]) -> String {
    let v: Vec<&str> = joints.iter().map(|j| j.name.as_str()).collect();
    if v.is_empty() {
        "no joints".into()
    } else {
        v.join(" -> ")
    }
}

impl Urdf {
    /// The link `spec` names for the IMU, or the first default that exists.
    fn imu_link(&self, spec: &ChainSpec) -> Result<String, UrdfError> {
        match &spec.imu_link {
            Some(l) if self.has_link(l) => Ok(l.clone()),
            Some(l) => Err(UrdfError::MissingLink {
                link: l.clone(),
                role: "the IMU link",
                hint: String::new(),
            }),
            None => DEFAULT_IMU_LINKS
                .iter()
                .find(|l| self.has_link(l))
                .map(|l| l.to_string())
                .ok_or_else(|| UrdfError::MissingLink {
                    link: DEFAULT_IMU_LINKS[0].into(),
                    role: "the IMU link",
                    hint: format!(
                        " nor {:?}: name the IMU's link in the configuration (imu_link)",
                        DEFAULT_IMU_LINKS[1]
                    ),
                }),
        }
    }

    /// The chain `spec` asks for, as a head model and what the URDF says of its joints.
    pub fn head_chain(&self, spec: &ChainSpec) -> Result<UrdfHead, UrdfError> {
        for (i, n) in spec.joints.iter().enumerate() {
            if spec.joints[..i].contains(n) {
                return Err(UrdfError::RepeatedJoint(n.clone()));
            }
        }
        if !self.has_link(&spec.base_link) {
            return Err(UrdfError::MissingLink {
                link: spec.base_link.clone(),
                role: "the base link",
                hint: String::new(),
            });
        }
        let imu = self.imu_link(spec)?;
        for n in &spec.joints {
            let j = self
                .joint(n)
                .ok_or_else(|| UrdfError::MissingJoint(n.clone()))?;
            if !j.kind.is_rotation() {
                return Err(UrdfError::WrongJointType {
                    joint: n.clone(),
                    kind: j.kind,
                });
            }
        }
        // The path from the base down to the IMU.
        let mut path: Vec<&UrdfJoint> = Vec::new();
        let mut link = imu.as_str();
        while link != spec.base_link {
            let Some(j) = self.parent_joint(link) else {
                path.reverse();
                return Err(UrdfError::NotBelow {
                    imu: imu.clone(),
                    base: spec.base_link.clone(),
                    path: format!("{link} (root) -> {}", names(&path)),
                });
            };
            path.push(j);
            link = &j.parent;
        }
        path.reverse();
        if let Some(missing) = spec
            .joints
            .iter()
            .find(|n| !path.iter().any(|j| j.name == **n))
        {
            return Err(UrdfError::NotOnChain {
                joint: missing.clone(),
                base: spec.base_link.clone(),
                imu,
                chain: names(&path),
            });
        }
        // Fold fixed rotations into the axes: O1·R(x1,q1)·O2·R(x2,q2)… = R(a1,q1)·R(a2,q2)…
        // · (O1·O2·…), with a_i = (O1…Oi)·x_i the axis in the base frame at zero.
        let mut o = Matrix3::identity();
        let mut axes: [Option<JointAxis>; 3] = [None; 3];
        let mut found: Vec<&UrdfJoint> = Vec::new();
        for j in &path {
            o *= rpy_matrix(j.rpy);
            match spec.joints.iter().position(|n| *n == j.name) {
                Some(i) => {
                    let axis = JointAxis::new(o * Vector3::from(j.axis))
                        .map_err(|_| UrdfError::BadAxis(j.name.clone()))?;
                    axes[i] = Some(axis);
                    found.push(j);
                }
                None if j.kind != JointKind::Fixed => {
                    return Err(UrdfError::ExtraJoint {
                        joint: j.name.clone(),
                        kind: j.kind,
                        base: spec.base_link.clone(),
                    });
                }
                None => {}
            }
        }
        if found.iter().zip(&spec.joints).any(|(j, n)| j.name != *n) {
            return Err(UrdfError::Order {
                listed: spec.joints.join(", "),
                found: names(&found),
            });
        }
        let (root, above) = self.path_from_root(&spec.base_link);
        for (n, _) in &spec.base_angles {
            if !above.iter().any(|j| j.name == *n && j.kind.is_rotation()) {
                return Err(UrdfError::NotABaseJoint {
                    joint: n.clone(),
                    base: spec.base_link.clone(),
                });
            }
        }
        let mut base = Matrix3::identity();
        let mut base_joints = Vec::new();
        for j in &above {
            base *= rpy_matrix(j.rpy);
            if j.kind.is_rotation() {
                let angle = spec
                    .base_angles
                    .iter()
                    .rev()
                    .find(|(n, _)| *n == j.name)
                    .map_or(0.0, |(_, a)| *a);
                let axis = JointAxis::new(Vector3::from(j.axis))
                    .map_err(|_| UrdfError::BadAxis(j.name.clone()))?;
                base *= axis.rotation(angle);
                base_joints.push((j.name.clone(), angle));
            }
        }
        let axes = axes.map(|a| a.expect("every joint was found"));
        let model = HeadModel {
            axes,
            mount: matrix_rows(&o),
            base: matrix_rows(&base),
        };
        let joints = [0, 1, 2].map(|i| {
            let j = found[i];
            ChainJoint {
                name: j.name.clone(),
                kind: j.kind,
                axis: axes[i],
                limit: j.limit,
            }
        });
        Ok(UrdfHead {
            model,
            robot: self.name.clone(),
            root_link: root,
            base_link: spec.base_link.clone(),
            imu_link: imu,
            joints,
            base_joints,
        })
    }
}

/// Why the URDF's limits cannot give calibration limits.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum UrdfLimitError {
    /// A joint without `<limit>` (continuous, or the limit left out).
    #[error("joint {0:?} has no <limit> in the URDF: give the limits in the configuration")]
    NoLimit(String),
    /// Nothing is left of the range once shrunk.
    #[error(
        "joint {joint:?}'s range [{lower_deg:.1}, {upper_deg:.1}] degrees leaves nothing once shrunk by {shrink_deg:.1} degrees on each side (margin plus the largest start-up offset): give the limits in the configuration"
    )]
    TooNarrow {
        /// The joint's name.
        joint: String,
        /// The URDF's lower limit (degrees, true angle).
        lower_deg: f64,
        /// The URDF's upper limit (degrees, true angle).
        upper_deg: f64,
        /// How much was taken off each side (degrees): the margin plus the largest start-up offset.
        shrink_deg: f64,
    },
    /// A negative or non-finite margin or offset.
    #[error("the limit margin and the largest start-up offset must be finite and non-negative")]
    BadShrink,
}

impl UrdfHead {
    /// Limits on commanded encoder displacements from the URDF's joint limits (true angles):
    /// each range shrunk on both sides by `margin` and by `max_offset`, the largest start-up
    /// offset expected, so that a joint whose true angle is off by up to `max_offset` still
    /// stays `margin` inside the URDF's range.
    pub fn calibration_limits(
        &self,
        margin: f64,
        max_offset: f64,
    ) -> Result<JointLimits, UrdfLimitError> {
        if !(margin.is_finite() && max_offset.is_finite() && margin >= 0.0 && max_offset >= 0.0) {
            return Err(UrdfLimitError::BadShrink);
        }
        let shrink = margin + max_offset;
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        for (i, j) in self.joints.iter().enumerate() {
            let l = j
                .limit
                .filter(|_| j.kind == JointKind::Revolute)
                .ok_or_else(|| UrdfLimitError::NoLimit(j.name.clone()))?;
            lo[i] = l.lower + shrink;
            hi[i] = l.upper - shrink;
            if lo[i] > hi[i] {
                return Err(UrdfLimitError::TooNarrow {
                    joint: j.name.clone(),
                    lower_deg: l.lower.to_degrees(),
                    upper_deg: l.upper.to_degrees(),
                    shrink_deg: shrink.to_degrees(),
                });
            }
        }
        Ok(JointLimits {
            min: Joints::from_array(lo),
            max: Joints::from_array(hi),
        })
    }

    /// The speed limit: `convention` (rad/s, the robot's own habit, e.g. the iCub
    /// calibrators' 10 deg/s) or the URDF's velocity limit where that is lower.
    pub fn speed_limit(&self, convention: f64) -> Joints {
        Joints::from_array(self.joints.each_ref().map(|j| {
            j.limit
                .and_then(|l| l.velocity)
                .filter(|v| v.is_finite() && *v > 0.0)
                .map_or(convention, |v| v.min(convention))
        }))
    }
}
