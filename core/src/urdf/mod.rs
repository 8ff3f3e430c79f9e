//! The neck chain from a robot's URDF: read the file ([`Urdf::parse`], no I/O: the caller
//! reads it, so the console can load a dropped file), then find the chain from a base link
//! through three named revolute joints to the IMU's link ([`Urdf::head_chain`]) and turn
//! it into a [`HeadModel`](crate::HeadModel).
//!
//! What the URDF specification says and this module relies on (ROS wiki `urdf/XML/joint`,
//! `urdf/XML/link`): a `<robot>` holds `<link name>` and `<joint name type>` elements; a
//! joint has a `<parent link>`, a `<child link>`, an `<origin xyz rpy>` (default zero; the
//! rotation is `ROTz(yaw)·ROTy(pitch)·ROTx(roll)`, fixed-axis roll-pitch-yaw), an `<axis
//! xyz>` in the joint frame (default `1 0 0`) and, for revolute joints, a `<limit lower
//! upper velocity>` (radians, rad/s; lower and upper default to 0). The child link's frame
//! is the parent's, moved by the origin and then rotated about the axis by the joint angle.
//! The joints form a tree: every link is the child of at most one joint. Where gravity is
//! comes from REP 103: the root link's +z is up for a robot standing on level ground.
//!
//! Only rotations matter here: at rest an IMU reads gravity's direction and orientation,
//! which translations do not change.

mod chain;
mod parse;

pub use chain::{ChainJoint, ChainSpec, DEFAULT_IMU_LINKS, UrdfHead, UrdfLimitError};
pub use parse::{JointKind, Urdf, UrdfJoint, UrdfLimit};

use crate::kinematics::{Axis, rot};
use nalgebra::Matrix3;

/// Why a URDF, or the chain asked of it, was refused. Every error names what to fix.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum UrdfError {
    /// Not well-formed XML.
    #[error("the URDF is not well-formed XML: {0}")]
    Xml(String),
    /// The document's root element is not `<robot>`.
    #[error("the URDF's root element is <{0}>, not <robot>")]
    NotARobot(String),
    /// A required attribute or element is missing.
    #[error("{element} has no {what}")]
    Missing {
        /// The element that lacks it (`joint "neck_pitch"`, `a <link>`).
        element: String,
        /// What is missing (`name attribute`, `<parent link="…"/>`).
        what: String,
    },
    /// A number that does not read as one (or is not finite).
    #[error("{element}: {attribute}=\"{value}\" is not {expected}")]
    BadNumber {
        /// The element the attribute belongs to.
        element: String,
        /// The attribute's name (`xyz`, `lower`).
        attribute: &'static str,
        /// The attribute's text as written.
        value: String,
        /// What it should be (`a finite number`, `three finite numbers`).
        expected: &'static str,
    },
    /// Two links or two joints share a name.
    #[error("the URDF has two {kind}s named {name:?}")]
    Duplicate {
        /// `link` or `joint`.
        kind: &'static str,
        /// The shared name.
        name: String,
    },
    /// A joint type the URDF specification does not define.
    #[error("joint {joint:?} has type {kind:?}, which URDF does not define")]
    UnknownJointType {
        /// The joint's name.
        joint: String,
        /// The type as written.
        kind: String,
    },
    /// A joint's parent or child link is not defined.
    #[error("joint {joint:?} names link {link:?} as its {role}, but the URDF defines no such link")]
    UndefinedLink {
        /// The joint's name.
        joint: String,
        /// The link it names.
        link: String,
        /// `parent` or `child`.
        role: &'static str,
    },
    /// A link is the child of two joints.
    #[error(
        "link {link:?} is the child of two joints, {first:?} and {second:?}: a URDF must be a tree"
    )]
    TwoParents {
        /// The link's name.
        link: String,
        /// The first joint that has it as child.
        first: String,
        /// The second joint that has it as child.
        second: String,
    },
    /// The joints form a loop.
    #[error("the joints form a cycle through links {0:?}: a URDF must be a tree")]
    Cycle(Vec<String>),
    /// A link the chain needs does not exist.
    #[error("the URDF has no link {link:?} ({role}){hint}")]
    MissingLink {
        /// The link's name as configured.
        link: String,
        /// What the chain wants it for (`the base link`, `the IMU link`).
        role: &'static str,
        /// More for the message, with its leading space (may be empty): what else was looked
        /// for, what to configure.
        hint: String,
    },
    /// A joint the chain needs does not exist.
    #[error(
        "the URDF has no joint {0:?} (the configured neck joints must be named as in the URDF)"
    )]
    MissingJoint(String),
    /// A named neck joint is not a rotation.
    #[error("joint {joint:?} is {kind}, not revolute: headcal calibrates three revolute joints")]
    WrongJointType {
        /// The joint's name.
        joint: String,
        /// Its type in the URDF.
        kind: JointKind,
    },
    /// The same joint named twice in the chain.
    #[error("joint {0:?} is listed twice among the neck joints")]
    RepeatedJoint(String),
    /// The IMU link does not hang below the base link.
    #[error(
        "the IMU link {imu:?} is not below the base link {base:?} (path up from the IMU: {path})"
    )]
    NotBelow {
        /// The IMU link.
        imu: String,
        /// The base link.
        base: String,
        /// The links from the IMU up to the root, for the message.
        path: String,
    },
    /// A named joint is not on the path from the base to the IMU.
    #[error("joint {joint:?} is not on the chain from {base:?} to {imu:?} (that chain: {chain})")]
    NotOnChain {
        /// The joint's name.
        joint: String,
        /// The base link.
        base: String,
        /// The IMU link.
        imu: String,
        /// The joints that are on the chain, for the message.
        chain: String,
    },
    /// A joint between the base and the IMU moves but is not one of the three.
    #[error(
        "joint {joint:?} ({kind}) lies between {base:?} and the IMU but is not one of the neck joints: list it, or pick a base link below it"
    )]
    ExtraJoint {
        /// The joint's name.
        joint: String,
        /// Its type.
        kind: JointKind,
        /// The base link.
        base: String,
    },
    /// The named joints are not in chain order.
    #[error(
        "the neck joints are listed as {listed}, but the chain from the base runs {found}: list them in chain order (tilt, swing, pan)"
    )]
    Order {
        /// The joints as configured.
        listed: String,
        /// The same joints in the order the chain runs from the base.
        found: String,
    },
    /// A joint's axis is the zero vector or not finite.
    #[error("joint {0:?} has no usable axis (zero or not finite)")]
    BadAxis(String),
    /// An angle given for a joint that is not a revolute joint between root and base.
    #[error(
        "an angle is given for joint {joint:?}, but it is not a revolute joint between the root link and {base:?}"
    )]
    NotABaseJoint {
        /// The joint given an angle.
        joint: String,
        /// The base link.
        base: String,
    },
}

/// `ROTz(yaw) · ROTy(pitch) · ROTx(roll)`: a URDF origin's `rpy`.
pub fn rpy_matrix(rpy: [f64; 3]) -> Matrix3<f64> {
    rot(Axis::Z, rpy[2]) * rot(Axis::Y, rpy[1]) * rot(Axis::X, rpy[0])
}

#[cfg(test)]
mod tests;
