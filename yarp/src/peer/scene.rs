//! What the peer's cameras see (issue 21): the iCub's calibration board standing still in
//! front of the head, rendered by the core's CPU rasteriser from each eye's pose, which the
//! board's six encoders (neck and eyes) plus the robot's true offsets give through iKin's
//! eye chain (`headcal_core::eyes::chain`).
//!
//! A frame is rendered again only when the head has moved since the last one (a render
//! takes tens of milliseconds); a still head repeats its last image, sensor noise included.
//! Rendering never holds the robot's lock: the encoders are read under it, then the frame
//! is drawn outside, so a STOP on the RPC port never waits behind a camera.

use headcal_core::Joints;
use headcal_core::eyes::chain::{Eye, HeadAngles, HeadVersion};
use headcal_core::eyes::model::Rig;
use headcal_core::eyes::render::{RayMap, RenderOptions, render_board};
use headcal_core::eyes::sim::{EyesTruth, board_in_eye, board_in_front_at};
use headcal_core::eyes::{BoardSpec, Intrinsics};
use headcal_core::rng::Rng;
use std::sync::Mutex;

const DEG: f64 = std::f64::consts::PI / 180.0;

/// The scene the cameras render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyesScene {
    /// The head version whose eye chain iKin uses.
    pub version: HeadVersion,
    /// The left camera.
    pub left: Intrinsics,
    /// The right camera.
    pub right: Intrinsics,
    /// The board.
    pub board: BoardSpec,
    /// The board's distance in front of the eyes at the head's home (encoders zero), m.
    pub distance: f64,
    /// The eyes' true offsets (tilt, version, vergence; true = encoder + offset), rad.
    pub eye_offsets: [f64; 3],
    /// How frames are drawn.
    pub render: RenderOptions,
    /// The seed of the sensor noise.
    pub seed: u64,
}

impl Default for EyesScene {
    /// iCub head v2, iCubGenova11's cameras, the 8×6 board of 25 mm at 0.6 m, eye offsets
    /// of 1.0°, −0.8° and 0.6°.
    fn default() -> Self {
        EyesScene {
            version: HeadVersion::V2,
            left: Intrinsics::icub_genova11_left(),
            right: Intrinsics::icub_genova11_right(),
            board: BoardSpec::icub(),
            distance: 0.6,
            eye_offsets: [1.0 * DEG, -0.8 * DEG, 0.6 * DEG],
            render: RenderOptions::default(),
            seed: 21,
        }
    }
}

/// Draws the scene's frames for both cameras.
pub struct SceneRenderer {
    rig: Rig,
    truth: EyesTruth,
    rays: [RayMap; 2],
    render: RenderOptions,
    rng: Mutex<Rng>,
    last: [Mutex<Option<Frame>>; 2],
}

/// The encoders a frame was drawn at (degrees) and its grey pixels.
type Frame = ([f64; 6], Vec<f32>);

impl SceneRenderer {
    /// The renderer of `scene` for a robot whose neck's true offsets are `neck` (rad): the
    /// board stands `scene.distance` in front of the eyes at encoders zero.
    pub fn new(scene: &EyesScene, neck: Joints) -> Self {
        let rig = Rig::new(scene.version, scene.left, scene.right, scene.board);
        let neck = [neck.tilt, neck.swing, neck.pan];
        let home = HeadAngles {
            neck,
            tilt: scene.eye_offsets[0],
            version: scene.eye_offsets[1],
            vergence: scene.eye_offsets[2],
        };
        let board = board_in_front_at(&rig, &home, scene.distance);
        let truth = EyesTruth {
            offsets: scene.eye_offsets,
            neck,
            board,
            mounts: [(0.0, 0.0); 2],
        };
        SceneRenderer {
            rays: [
                RayMap::new(&rig.left, scene.render.supersample),
                RayMap::new(&rig.right, scene.render.supersample),
            ],
            rig,
            truth,
            render: scene.render,
            rng: Mutex::new(Rng::new(scene.seed)),
            last: [Mutex::new(None), Mutex::new(None)],
        }
    }

    /// The frame (grey, row-major, 0-1) `eye` sees with the board's encoders at `encoders`
    /// (degrees, head axes 0-5).
    pub fn frame(&self, eye: Eye, encoders: [f64; 6]) -> Vec<f32> {
        let k = usize::from(eye == Eye::Right);
        let mut last = self.last[k].lock().unwrap_or_else(|p| p.into_inner());
        if let Some((at, image)) = last.as_ref()
            && *at == encoders
        {
            return image.clone();
        }
        let q = HeadAngles {
            neck: [encoders[0] * DEG, encoders[1] * DEG, encoders[2] * DEG],
            tilt: encoders[3] * DEG,
            version: encoders[4] * DEG,
            vergence: encoders[5] * DEG,
        };
        let board = board_in_eye(&self.rig, &self.truth, &q, eye);
        let mut rng = {
            let mut shared = self.rng.lock().unwrap_or_else(|p| p.into_inner());
            Rng::new(shared.next_u64())
        };
        let image = render_board(
            &self.rays[k],
            &self.rig.board,
            &board,
            &self.render,
            &mut rng,
        );
        *last = Some((encoders, image.data.clone()));
        image.data
    }

    /// The image size (columns, rows) of `eye`'s camera.
    pub fn size(&self, eye: Eye) -> (usize, usize) {
        let c = self.rig.camera(eye);
        (c.width as usize, c.height as usize)
    }

    /// The truth the frames are drawn from (the eyes' offsets, the neck's, the board).
    pub fn truth(&self) -> &EyesTruth {
        &self.truth
    }
}
