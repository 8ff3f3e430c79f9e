//! The eyes' experiment end to end: each image rendered by the CPU rasteriser ([`render`]),
//! its corners found by the detector ([`detect`]), the offsets estimated from what was
//! found, the error against the Cramér-Rao bound at the noise the detector actually had.
//!
//! Unlike [`super::experiment::eyes_run`] (projected corners plus Gaussian noise), nothing
//! here assumes the detector's noise: it is measured against the projection model on the
//! same frames, the fit weights itself from its residuals
//! ([`estimate_eyes_self_weighted`]), and a frame where the board is not found is lost, as
//! it would be on the robot.
//!
//! [`render`]: super::render
//! [`detect`]: super::detect

use super::chain::{Eye, HeadAngles};
use super::detect::{DetectOptions, detect_board};
use super::estimate::{EyesOptions, estimate_eyes_self_weighted};
use super::experiment::{
    EyesDraw, EyesExperimentConfig, EyesRun, EyesSetup, eyes_bound, eyes_draw,
};
use super::model::{Layout, Rig, View};
use super::render::{RayMap, RenderOptions, project_corners, render_board};
use super::sim::board_in_eye;
use crate::rng::Rng;

/// The two cameras' rays, computed once and shared by every run.
#[derive(Clone, Debug, PartialEq)]
pub struct EyesCameras {
    left: RayMap,
    right: RayMap,
    render: RenderOptions,
}

impl EyesCameras {
    /// The rays of `rig`'s two cameras for `render`'s supersampling.
    pub fn new(rig: &Rig, render: RenderOptions) -> Self {
        EyesCameras {
            left: RayMap::new(&rig.left, render.supersample),
            right: RayMap::new(&rig.right, render.supersample),
            render,
        }
    }

    /// One camera's rays.
    pub fn rays(&self, eye: Eye) -> &RayMap {
        match eye {
            Eye::Left => &self.left,
            Eye::Right => &self.right,
        }
    }

    /// How the frames are rendered.
    pub fn render(&self) -> &RenderOptions {
        &self.render
    }
}

/// One end-to-end run's outcome.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EndToEndRun {
    /// The offsets' error, and their bound at the detector's measured noise over the frames
    /// where the board was found.
    pub run: EyesRun,
    /// Frames rendered.
    pub frames: usize,
    /// Frames where the board was found.
    pub found: usize,
    /// Sum of squared corner coordinate errors against the projection model (px²).
    pub corner_sq: f64,
    /// Corner coordinates in that sum.
    pub corner_n: usize,
    /// The corners' noise the fit's residuals said (px per coordinate); NaN when it failed.
    pub fitted_sigma: f64,
    /// The sigma the fit reported for each offset (rad), when it succeeded.
    pub sigma: Option<[f64; 3]>,
}

impl EndToEndRun {
    /// The detector's noise against the projection model in this run, px per coordinate.
    pub fn detector_sigma(&self) -> f64 {
        (self.corner_sq / self.corner_n.max(1) as f64).sqrt()
    }
}

/// The views rendered and detected for `draw`, and the detector's errors against the
/// projection model.
struct Detected {
    views: Vec<View>,
    at: Vec<(HeadAngles, Eye)>,
    corner_sq: f64,
    corner_n: usize,
}

fn render_and_detect(
    rig: &Rig,
    cameras: &EyesCameras,
    detect: &DetectOptions,
    draw: &EyesDraw,
    rng: &mut Rng,
) -> Detected {
    let mut out = Detected {
        views: Vec::new(),
        at: Vec::new(),
        corner_sq: 0.0,
        corner_n: 0,
    };
    for &(encoders, eye) in &draw.at {
        let board = board_in_eye(rig, &draw.truth, &encoders, eye);
        let image = render_board(cameras.rays(eye), &rig.board, &board, cameras.render(), rng);
        let Ok(found) = detect_board(&image, &rig.board, detect) else {
            continue;
        };
        let truth = project_corners(rig.camera(eye), &rig.board, &board);
        for (c, t) in found.corners.iter().zip(&truth) {
            if let Some(t) = t {
                out.corner_sq += (c - t).norm_squared();
                out.corner_n += 2;
            }
        }
        out.views.push(View {
            encoders,
            eye,
            corners: found.corners,
        });
        out.at.push((encoders, eye));
    }
    out
}

/// Run `index` of the end-to-end experiment: `config`'s draw (the same truth as
/// [`super::experiment::eyes_run`]'s run `index`), every image rendered and detected, the
/// offsets estimated from the detections.
pub fn eyes_run_end_to_end(
    setup: &EyesSetup,
    config: &EyesExperimentConfig,
    cameras: &EyesCameras,
    detect: &DetectOptions,
    index: u64,
) -> EndToEndRun {
    let mut rng = Rng::derive(config.seed, index);
    let rig = &setup.rig;
    let draw = eyes_draw(setup, config, &mut rng);
    let d = render_and_detect(rig, cameras, detect, &draw, &mut rng);
    let layout = Layout {
        mount: config.mount,
    };
    let measured = (d.corner_sq / d.corner_n.max(1) as f64).sqrt();
    let bound = eyes_bound(rig, layout, &draw, &d.at, measured);
    let options = EyesOptions {
        mount: config.mount,
        ..EyesOptions::default()
    };
    let fit = estimate_eyes_self_weighted(rig, &d.views, &draw.prior, &options).ok();
    let error = fit
        .as_ref()
        .map(|(e, _)| std::array::from_fn(|k| e.offsets[k] - draw.truth.offsets[k]));
    EndToEndRun {
        run: EyesRun { error, bound },
        frames: draw.at.len(),
        found: d.views.len(),
        corner_sq: d.corner_sq,
        corner_n: d.corner_n,
        sigma: fit.as_ref().map(|(e, _)| e.sigma),
        fitted_sigma: fit.map_or(f64::NAN, |(_, s)| s),
    }
}
