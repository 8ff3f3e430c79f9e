//! The eyes' measurement model: where each inner corner of a static board falls in each
//! camera at each head pose, as a function of the unknowns, with analytic derivatives.
//!
//! Unknowns, in this order (see [`Layout`]): the eyes' offsets (tilt, version, vergence),
//! the neck's offsets (pitch, roll, yaw; the neck's calibration is a Gaussian prior on
//! them), the board's pose in the root frame (rotation vector, translation), and optionally
//! each camera's mounting (pitch about its x axis, roll about its optical axis: a rotation
//! about the pan axis is the pan offset itself, so it is never a separate unknown).
//! True angles are encoder + offset, as everywhere in the crate.

use super::camera::Intrinsics;
use super::chain::{Eye, EyeChain, HeadAngles, HeadVersion, Pose, point_derivative};
use super::ini::BoardSpec;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector2, Vector3};

/// One image: the encoders when it was taken, which eye, and the board's inner corners
/// found in it (pixels, [`BoardSpec::points`] order).
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// The head's encoders (rad).
    pub encoders: HeadAngles,
    /// The camera.
    pub eye: Eye,
    /// The corners (pixels).
    pub corners: Vec<Vector2<f64>>,
}

/// The head's cameras and the board.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    /// The left eye's chain.
    pub left_chain: EyeChain,
    /// The right eye's chain.
    pub right_chain: EyeChain,
    /// The left camera.
    pub left: Intrinsics,
    /// The right camera.
    pub right: Intrinsics,
    /// The board.
    pub board: BoardSpec,
}

impl Rig {
    /// The rig of a head version with the given cameras and board.
    pub fn new(
        version: HeadVersion,
        left: Intrinsics,
        right: Intrinsics,
        board: BoardSpec,
    ) -> Self {
        Rig {
            left_chain: EyeChain::new(version, Eye::Left),
            right_chain: EyeChain::new(version, Eye::Right),
            left,
            right,
            board,
        }
    }

    /// One eye's chain.
    pub fn chain(&self, eye: Eye) -> &EyeChain {
        match eye {
            Eye::Left => &self.left_chain,
            Eye::Right => &self.right_chain,
        }
    }

    /// One eye's camera.
    pub fn camera(&self, eye: Eye) -> &Intrinsics {
        match eye {
            Eye::Left => &self.left,
            Eye::Right => &self.right,
        }
    }
}

/// Where each unknown sits in the parameter vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Whether the cameras' mountings are unknowns.
    pub mount: bool,
}

impl Layout {
    /// Index of the eyes' offsets (tilt, version, vergence).
    pub const EYES: usize = 0;
    /// Index of the neck's offsets (pitch, roll, yaw).
    pub const NECK: usize = 3;
    /// Index of the board's rotation vector.
    pub const BOARD_ROTATION: usize = 6;
    /// Index of the board's translation.
    pub const BOARD_TRANSLATION: usize = 9;
    /// Index of the mountings (left pitch, left roll, right pitch, right roll).
    pub const MOUNT: usize = 12;

    /// The number of unknowns.
    pub fn len(&self) -> usize {
        if self.mount { 16 } else { 12 }
    }

    /// Never empty (present for clippy's `len` rule).
    pub fn is_empty(&self) -> bool {
        false
    }

    /// A name for unknown `k`, for reports.
    pub fn name(&self, k: usize) -> &'static str {
        const NAMES: [&str; 16] = [
            "the eyes' tilt offset",
            "the eyes' version offset",
            "the eyes' vergence offset",
            "the neck pitch offset",
            "the neck roll offset",
            "the neck yaw offset",
            "the board's rotation about root x",
            "the board's rotation about root y",
            "the board's rotation about root z",
            "the board's position along root x",
            "the board's position along root y",
            "the board's position along root z",
            "the left camera's mounting pitch",
            "the left camera's mounting roll",
            "the right camera's mounting pitch",
            "the right camera's mounting roll",
        ];
        NAMES[k]
    }
}

/// The board's pose in the root frame from its parameters.
pub fn board_pose(x: &DVector<f64>) -> Pose {
    let w = Vector3::new(x[6], x[7], x[8]);
    Pose {
        rotation: Rotation3::new(w).into_inner(),
        translation: Vector3::new(x[9], x[10], x[11]),
    }
}

/// The rotation vector of a rotation matrix.
pub fn rotation_vector(r: &Matrix3<f64>) -> Vector3<f64> {
    Rotation3::from_matrix_unchecked(*r).scaled_axis()
}

/// SO(3)'s left Jacobian: `d exp(w)/dw_i = [J(w) e_i]× exp(w)`.
fn left_jacobian(w: &Vector3<f64>) -> Matrix3<f64> {
    let t = w.norm();
    let k = w.cross_matrix();
    if t < 1e-8 {
        return Matrix3::identity() + 0.5 * k;
    }
    Matrix3::identity() + (1.0 - t.cos()) / (t * t) * k + (t - t.sin()) / (t * t * t) * k * k
}

fn mount_rotation(x: &DVector<f64>, layout: Layout, eye: Eye) -> (f64, f64) {
    if !layout.mount {
        return (0.0, 0.0);
    }
    let k = Layout::MOUNT + if eye == Eye::Left { 0 } else { 2 };
    (x[k], x[k + 1])
}

/// The true head angles of a view's encoders under parameters `x`.
pub fn true_angles(e: &HeadAngles, x: &DVector<f64>) -> HeadAngles {
    HeadAngles {
        neck: [e.neck[0] + x[3], e.neck[1] + x[4], e.neck[2] + x[5]],
        tilt: e.tilt + x[0],
        version: e.version + x[1],
        vergence: e.vergence + x[2],
    }
}

/// Predicted corners (pixels) and, when asked, their derivatives.
pub type Prediction = (Vec<Vector2<f64>>, Option<DMatrix<f64>>);

/// The predicted corners of `view` under `x` and, when asked, their derivatives (2 rows per
/// corner, one column per unknown). `None` when a corner falls outside the model.
pub fn predict(
    rig: &Rig,
    layout: Layout,
    x: &DVector<f64>,
    view: &View,
    with_jacobian: bool,
) -> Option<Prediction> {
    let chain = rig.chain(view.eye);
    let cam = rig.camera(view.eye);
    let k = chain.kinematics(&true_angles(&view.encoders, x));
    let board = board_pose(x);
    let (a, b) = mount_rotation(x, layout, view.eye);
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), -a).into_inner();
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), -b).into_inner();
    let m = rz * rx; // camera-from-chain: (Rx(a) Rz(b))ᵀ
    let jl = left_jacobian(&Vector3::new(x[6], x[7], x[8]));
    let n = layout.len();
    let points = rig.board.points();
    let mut uv = Vec::with_capacity(points.len());
    let mut jac = with_jacobian.then(|| DMatrix::zeros(2 * points.len(), n));
    let ct = k.camera.rotation.transpose();
    let share = view.eye.vergence_share();
    for (i, p) in points.iter().enumerate() {
        let root = board.apply(p);
        let xc = k.camera.apply_inverse(&root);
        let xm = m * xc;
        let (pix, jp) = cam.project_with_jacobian(&xm)?;
        uv.push(pix);
        if let Some(j) = jac.as_mut() {
            let jm = jp * m; // d pixel / d chain-camera point
            let d = |axis: usize| jm * point_derivative(&k.camera, &k.axes[axis], &root);
            let pan = d(4);
            let cols = [
                (0, d(3)),
                (1, pan),
                (2, pan * share),
                (3, d(0)),
                (4, d(1)),
                (5, d(2)),
            ];
            for (c, v) in cols {
                j[(2 * i, c)] = v.x;
                j[(2 * i + 1, c)] = v.y;
            }
            // Board: d root / d w = -[R p]× J(w), d root / d t = I.
            let rp = board.rotation * p;
            let jw = jm * ct * (-rp.cross_matrix() * jl);
            let jt = jm * ct;
            for c in 0..3 {
                j[(2 * i, 6 + c)] = jw[(0, c)];
                j[(2 * i + 1, 6 + c)] = jw[(1, c)];
                j[(2 * i, 9 + c)] = jt[(0, c)];
                j[(2 * i + 1, 9 + c)] = jt[(1, c)];
            }
            if layout.mount {
                // xm = Rz(-b) Rx(-a) xc.
                let ra = rx * xc;
                let da = rz * (-Vector3::x().cross_matrix() * ra);
                let db = -Vector3::z().cross_matrix() * (rz * ra);
                let col = Layout::MOUNT + if view.eye == Eye::Left { 0 } else { 2 };
                let (va, vb) = (jp * da, jp * db);
                j[(2 * i, col)] = va.x;
                j[(2 * i + 1, col)] = va.y;
                j[(2 * i, col + 1)] = vb.x;
                j[(2 * i + 1, col + 1)] = vb.y;
            }
        }
    }
    Some((uv, jac))
}
