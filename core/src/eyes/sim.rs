//! Simulated views of a static board for tests and experiments: the corners each camera
//! sees at each pose under a known truth, with Gaussian corner noise.

use super::chain::{Eye, HeadAngles, Pose};
use super::model::{Layout, Rig, View, predict};
use crate::rng::Rng;
use nalgebra::{DVector, Vector3};

/// The truth a simulation draws views from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyesTruth {
    /// Eyes' tilt, version, vergence offsets (rad).
    pub offsets: [f64; 3],
    /// Neck pitch, roll, yaw offsets (rad).
    pub neck: [f64; 3],
    /// The board in the root frame.
    pub board: Pose,
    /// Cameras' mountings (pitch, roll), left then right (rad).
    pub mounts: [(f64, f64); 2],
}

impl EyesTruth {
    /// The parameter vector of this truth in `layout` (mountings dropped when not in it).
    pub fn parameters(&self, layout: Layout) -> DVector<f64> {
        let mut x = DVector::zeros(layout.len());
        for k in 0..3 {
            x[k] = self.offsets[k];
            x[Layout::NECK + k] = self.neck[k];
        }
        let w = super::model::rotation_vector(&self.board.rotation);
        for k in 0..3 {
            x[Layout::BOARD_ROTATION + k] = w[k];
            x[Layout::BOARD_TRANSLATION + k] = self.board.translation[k];
        }
        if layout.mount {
            x[12] = self.mounts[0].0;
            x[13] = self.mounts[0].1;
            x[14] = self.mounts[1].0;
            x[15] = self.mounts[1].1;
        }
        x
    }
}

/// The board facing the head at `distance` m in front of the eyes at the zero pose, centred
/// between them, upright as the cameras see it.
pub fn board_in_front(rig: &Rig, distance: f64) -> Pose {
    board_in_front_at(rig, &HeadAngles::default(), distance)
}

/// The board `distance` m in front of the eyes at true head angles `at`, centred between
/// them, upright as the left camera sees it.
pub fn board_in_front_at(rig: &Rig, at: &HeadAngles, distance: f64) -> Pose {
    let l = rig.left_chain.camera(at);
    let r = rig.right_chain.camera(at);
    let mid = (l.translation + r.translation) / 2.0;
    let spec = rig.board;
    let centre = Vector3::new(
        (spec.inner_x - 1) as f64 * spec.square / 2.0,
        (spec.inner_y - 1) as f64 * spec.square / 2.0,
        0.0,
    );
    let rotation = l.rotation;
    let target = mid + rotation.column(2).into_owned() * distance;
    Pose {
        rotation,
        translation: target - rotation * centre,
    }
}

/// Whether every corner of the board falls inside the image with `margin` pixels to spare.
pub fn in_view(rig: &Rig, truth: &EyesTruth, encoders: &HeadAngles, eye: Eye, margin: f64) -> bool {
    let layout = Layout { mount: true };
    let x = truth.parameters(layout);
    let view = View {
        encoders: *encoders,
        eye,
        corners: Vec::new(),
    };
    predict(rig, layout, &x, &view, false)
        .is_some_and(|(uv, _)| uv.iter().all(|p| rig.camera(eye).contains(p, margin)))
}

/// The views at `poses` under `truth`, each corner coordinate with Gaussian noise of
/// `pixel_sigma`; `None` when a corner is out of the image at some pose.
pub fn simulate_views(
    rig: &Rig,
    truth: &EyesTruth,
    poses: &[(HeadAngles, Eye)],
    pixel_sigma: f64,
    rng: &mut Rng,
) -> Option<Vec<View>> {
    let layout = Layout { mount: true };
    let x = truth.parameters(layout);
    poses
        .iter()
        .map(|&(encoders, eye)| {
            let mut view = View {
                encoders,
                eye,
                corners: Vec::new(),
            };
            let (uv, _) = predict(rig, layout, &x, &view, false)?;
            if !uv.iter().all(|p| rig.camera(eye).contains(p, 0.0)) {
                return None;
            }
            view.corners = uv
                .iter()
                .map(|p| {
                    p + nalgebra::Vector2::new(rng.gaussian(pixel_sigma), rng.gaussian(pixel_sigma))
                })
                .collect();
            Some(view)
        })
        .collect()
}

/// The board's pose in the frame of `eye`'s camera (its mounting included) at `encoders`
/// under `truth`: what the camera sees, for rendering its image.
pub fn board_in_eye(rig: &Rig, truth: &EyesTruth, encoders: &HeadAngles, eye: Eye) -> Pose {
    let layout = Layout { mount: true };
    let x = truth.parameters(layout);
    let camera = rig
        .chain(eye)
        .camera(&super::model::true_angles(encoders, &x));
    let (a, b) = match eye {
        Eye::Left => truth.mounts[0],
        Eye::Right => truth.mounts[1],
    };
    // The model's camera-from-chain rotation, `Rz(-b) Rx(-a)` (model.rs `predict`).
    let m = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), -b).into_inner()
        * nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), -a).into_inner();
    let ct = camera.rotation.transpose();
    Pose {
        rotation: m * ct * truth.board.rotation,
        translation: m * ct * (truth.board.translation - camera.translation),
    }
}
