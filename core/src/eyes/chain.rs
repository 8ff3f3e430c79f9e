//! The iCub's eye chain, transcribed from icub-main's iKin `iCubEye`.
//!
//! Source: `robotology/icub-main`, commit `24c1a0030f30a6fc82967527e0c39500a1f559f7`
//! (2025-12-11), `src/libraries/iKin/src/iKinFwd.cpp`: `iCubEye::allocate` (lines 2553-2704)
//! gives `H0` and eight links `iKinLink(A, D, alpha, offset, min, max)` per eye and head
//! version; `iKinLink::getH` (lines 169-190) is the standard DH transform
//! `ROTz(θ+offset) · TRANSz(D) · TRANSx(A) · ROTx(alpha)`; `iKinChain::getH` (lines 778-789)
//! composes `H0 · H_0 · … · H_7 · HN`. Links 0-2 are the torso (blocked at zero by
//! `iCubEye`, lines 2700-2702), 3-5 the neck (pitch, roll, yaw), 6 the eyes' tilt and 7 this
//! eye's pan. `HN` moves the image plane for versions 2.8 and 2.10 (lines 2688-2699).
//!
//! The two eye pans are formed from version and vergence as the gaze controller does
//! (`src/modules/iKinGazeCtrl/src/controller.cpp`, lines 705-707):
//! left pan = version + vergence/2, right pan = version − vergence/2.

use nalgebra::{Matrix3, Matrix4, Vector3};

/// Which eye.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Eye {
    /// The left eye (`iCubEye("left")`).
    Left,
    /// The right eye (`iCubEye("right")`).
    Right,
}

impl Eye {
    /// Both eyes, left first.
    pub const BOTH: [Eye; 2] = [Eye::Left, Eye::Right];

    /// This eye's pan from version and vergence (controller.cpp lines 705-707).
    pub fn pan(self, version: f64, vergence: f64) -> f64 {
        match self {
            Eye::Left => version + vergence / 2.0,
            Eye::Right => version - vergence / 2.0,
        }
    }

    /// The sign of vergence in this eye's pan: +1/2 left, −1/2 right.
    pub fn vergence_share(self) -> f64 {
        match self {
            Eye::Left => 0.5,
            Eye::Right => -0.5,
        }
    }
}

/// The head versions iKin distinguishes for the eye chain (`iCubEye::allocate`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum HeadVersion {
    /// Versions below 2.0 (`iKinLimbVersion("1.0")`, the default with no `_v` suffix).
    V1,
    /// 2.0 up to 3.0, except 2.8 and 2.10 (e.g. 2.5, 2.6, 2.7).
    V2,
    /// 2.8: the V2 links, the image plane of the event-driven cameras 10 mm behind (`HN`).
    V2_8,
    /// 2.10: the 4k cameras' links and image plane (`HN` z = −9.83 mm).
    V2_10,
    /// 3.0 and above.
    V3,
}

/// Why a head version was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum VersionError {
    /// The text is not `major.minor` with decimal numbers (the caller's data).
    #[error("head version {0:?} is not of the form major.minor (e.g. 2.5)")]
    Malformed(String),
}

impl HeadVersion {
    /// The version from its text as a robot declares it (e.g. `"2.5"`, `"2.10"`), compared
    /// as iKin's `iKinLimbVersion` does: major, then minor, as integers.
    pub fn parse(text: &str) -> Result<Self, VersionError> {
        let bad = || VersionError::Malformed(text.to_string());
        let (major, minor) = text.trim().split_once('.').ok_or_else(bad)?;
        let major: u32 = major.parse().map_err(|_| bad())?;
        let minor: u32 = minor.parse().map_err(|_| bad())?;
        Ok(match (major, minor) {
            (0 | 1, _) => HeadVersion::V1,
            (2, 8) => HeadVersion::V2_8,
            (2, 10) => HeadVersion::V2_10,
            (2, _) => HeadVersion::V2,
            _ => HeadVersion::V3,
        })
    }
}

/// One DH link as iKin defines it (`iKinLink(A, D, alpha, offset, min, max)`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DhLink {
    /// Link length `A` (m).
    pub a: f64,
    /// Link offset `D` (m).
    pub d: f64,
    /// Link twist `alpha` (rad).
    pub alpha: f64,
    /// Joint angle offset added to the joint's angle (rad).
    pub offset: f64,
    /// Lower joint limit (rad).
    pub min: f64,
    /// Upper joint limit (rad).
    pub max: f64,
}

impl DhLink {
    /// `iKinLink::getH` at joint angle `q`.
    pub fn transform(&self, q: f64) -> Matrix4<f64> {
        let (st, ct) = (q + self.offset).sin_cos();
        let (sa, ca) = self.alpha.sin_cos();
        Matrix4::new(
            ct,
            -st * ca,
            st * sa,
            ct * self.a,
            st,
            ct * ca,
            -ct * sa,
            st * self.a,
            0.0,
            sa,
            ca,
            self.d,
            0.0,
            0.0,
            0.0,
            1.0,
        )
    }
}

const D2R: f64 = std::f64::consts::PI / 180.0;
const H: f64 = std::f64::consts::FRAC_PI_2;
const PI: f64 = std::f64::consts::PI;

const fn link(a: f64, d: f64, alpha: f64, offset: f64, min_deg: f64, max_deg: f64) -> DhLink {
    DhLink {
        a,
        d,
        alpha,
        offset,
        min: min_deg * D2R,
        max: max_deg * D2R,
    }
}

/// The eight links of one eye's chain for one head version (iKinFwd.cpp lines 2574-2682).
pub fn links(version: HeadVersion, eye: Eye) -> [DhLink; 8] {
    // The last link's D is the eye's lateral position: +0.034 right, -0.034 left.
    let side = match eye {
        Eye::Right => 0.034,
        Eye::Left => -0.034,
    };
    match version {
        HeadVersion::V1 => [
            link(0.032, 0.0, H, 0.0, -22.0, 84.0),
            link(0.0, -0.0055, H, -H, -39.0, 39.0),
            link(0.00231, -0.1933, -H, -H, -59.0, 59.0),
            link(0.033, 0.0, H, H, -40.0, 30.0),
            link(0.0, 0.001, -H, -H, -70.0, 60.0),
            link(-0.054, 0.0825, -H, H, -55.0, 55.0),
            link(0.0, side, -H, 0.0, -35.0, 15.0),
            link(0.0, 0.0, H, -H, -50.0, 50.0),
        ],
        HeadVersion::V2_10 => [
            link(0.032, 0.0, H, 0.0, -22.0, 84.0),
            link(0.0, -0.0055, H, -H, -39.0, 39.0),
            link(0.0053, -0.2233, -H, -H, -59.0, 59.0),
            link(0.0110, 0.0, H, H, -40.0, 30.0),
            link(0.0, 0.0, -H, -H, -70.0, 60.0),
            link(-0.0510, 0.08052, -H, H, -55.0, 55.0),
            link(0.0, side, -H, 0.0, -35.0, 15.0),
            link(0.0, 0.0, H, -H, -50.0, 50.0),
        ],
        HeadVersion::V2 | HeadVersion::V2_8 => [
            link(0.032, 0.0, H, 0.0, -22.0, 84.0),
            link(0.0, -0.0055, H, -H, -39.0, 39.0),
            link(0.0, -0.2233, -H, -H, -59.0, 59.0),
            link(0.0095, 0.0, H, H, -40.0, 30.0),
            link(0.0, 0.0, -H, -H, -70.0, 60.0),
            link(-0.0509, 0.08205, -H, H, -55.0, 55.0),
            link(0.0, side, -H, 0.0, -35.0, 15.0),
            link(0.0, 0.0, H, -H, -50.0, 50.0),
        ],
        HeadVersion::V3 => [
            link(0.0725, 0.0, -H, 0.0, -20.0, 20.0),
            link(0.0, 0.0, H, -H, -15.0, 40.0),
            link(-0.00486151, -0.26377, -H, PI, -40.0, 40.0),
            link(0.0095, 0.0, H, H, -30.0, 22.0),
            link(0.0, 0.0, -H, -H, -20.0, 20.0),
            link(-0.0509, 0.08205, -H, H, -45.0, 45.0),
            link(0.0, side, -H, 0.0, -35.0, 15.0),
            link(0.0, 0.0, H, -H, -50.0, 50.0),
        ],
    }
}

/// `H0` of the eye chain: the root frame to the first link (lines 2568-2574, 2617-2622).
pub fn base(version: HeadVersion) -> Matrix4<f64> {
    let mut h = Matrix4::zeros();
    if version == HeadVersion::V3 {
        h[(0, 2)] = 1.0;
        h[(1, 1)] = -1.0;
    } else {
        h[(0, 1)] = -1.0;
        h[(1, 2)] = -1.0;
    }
    h[(2, 0)] = 1.0;
    h[(3, 3)] = 1.0;
    h
}

/// `HN` of the eye chain: the last link to the image plane (lines 2688-2699).
pub fn tip(version: HeadVersion) -> Matrix4<f64> {
    let mut h = Matrix4::identity();
    match version {
        HeadVersion::V2_8 => h[(2, 3)] = -0.01,
        HeadVersion::V2_10 => h[(2, 3)] = -9.83e-3,
        _ => {}
    }
    h
}

/// The head's six joint angles as the robot's `head` part orders them (rad).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct HeadAngles {
    /// Neck pitch, roll, yaw (joints 0-2).
    pub neck: [f64; 3],
    /// Eyes tilt (joint 3).
    pub tilt: f64,
    /// Eyes version (joint 4).
    pub version: f64,
    /// Eyes vergence (joint 5).
    pub vergence: f64,
}

/// A rigid transform: rotation and translation, mapping child coordinates into the parent's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Rotation `parent R child`.
    pub rotation: Matrix3<f64>,
    /// The child's origin in the parent frame (m).
    pub translation: Vector3<f64>,
}

impl Pose {
    /// The pose of a homogeneous matrix.
    pub fn from_matrix(h: &Matrix4<f64>) -> Self {
        Pose {
            rotation: h.fixed_view::<3, 3>(0, 0).into_owned(),
            translation: h.fixed_view::<3, 1>(0, 3).into_owned(),
        }
    }

    /// A point of the child frame in the parent frame.
    pub fn apply(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }

    /// A point of the parent frame in the child frame.
    pub fn apply_inverse(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation.transpose() * (p - self.translation)
    }
}

/// One joint's axis and a point on it, in the root frame, at a configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointAxis {
    /// Unit axis (the link's z before its rotation).
    pub axis: Vector3<f64>,
    /// A point on the axis.
    pub origin: Vector3<f64>,
}

/// One eye's chain: the camera's pose in the root frame and the joints' axes.
#[derive(Clone, Debug, PartialEq)]
pub struct EyeChain {
    /// Which eye.
    pub eye: Eye,
    /// The head version.
    pub version: HeadVersion,
    /// The eight links (torso 0-2, neck 3-5, tilt 6, pan 7).
    pub links: [DhLink; 8],
    /// `H0`.
    pub base: Matrix4<f64>,
    /// `HN`.
    pub tip: Matrix4<f64>,
}

/// The camera's pose and the axes of the head's joints at one configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct EyeKinematics {
    /// The camera (iKin's end-effector frame: z the optical axis) in the root frame.
    pub camera: Pose,
    /// Axes of neck pitch, roll, yaw, eyes tilt and this eye's pan, in the root frame.
    pub axes: [JointAxis; 5],
}

impl EyeChain {
    /// The chain of `eye` for `version`, as iKin builds it.
    pub fn new(version: HeadVersion, eye: Eye) -> Self {
        EyeChain {
            eye,
            version,
            links: links(version, eye),
            base: base(version),
            tip: tip(version),
        }
    }

    /// The eight link angles iKin's chain takes for head angles `q` (torso at zero).
    pub fn link_angles(&self, q: &HeadAngles) -> [f64; 8] {
        [
            0.0,
            0.0,
            0.0,
            q.neck[0],
            q.neck[1],
            q.neck[2],
            q.tilt,
            self.eye.pan(q.version, q.vergence),
        ]
    }

    /// The camera's pose in the root frame (`iKinChain::getH`).
    pub fn camera(&self, q: &HeadAngles) -> Pose {
        self.kinematics(q).camera
    }

    /// The camera's pose and the axes of joints 3-7 (neck, tilt, pan) at `q`.
    pub fn kinematics(&self, q: &HeadAngles) -> EyeKinematics {
        let angles = self.link_angles(q);
        let mut h = self.base;
        let mut axes = [JointAxis {
            axis: Vector3::z(),
            origin: Vector3::zeros(),
        }; 5];
        for (i, (l, &a)) in self.links.iter().zip(angles.iter()).enumerate() {
            if i >= 3 {
                axes[i - 3] = JointAxis {
                    axis: h.fixed_view::<3, 1>(0, 2).into_owned(),
                    origin: h.fixed_view::<3, 1>(0, 3).into_owned(),
                };
            }
            h *= l.transform(a);
        }
        EyeKinematics {
            camera: Pose::from_matrix(&(h * self.tip)),
            axes,
        }
    }

    /// The limits of neck pitch, roll, yaw, tilt and pan (links 3-7), rad.
    pub fn limits(&self) -> [(f64, f64); 5] {
        std::array::from_fn(|i| (self.links[i + 3].min, self.links[i + 3].max))
    }
}

/// Derivative of a root-frame point's coordinates in the camera frame with respect to a
/// joint's angle: `d(Rᵀ(P − t))/dq = −Rᵀ (axis × (P − origin))`.
pub fn point_derivative(camera: &Pose, joint: &JointAxis, p_root: &Vector3<f64>) -> Vector3<f64> {
    -(camera.rotation.transpose() * joint.axis.cross(&(p_root - joint.origin)))
}
