//! A CPU rasteriser of a printed checkerboard seen by a camera with the iCub's distortion:
//! supersampled (anti-aliased), then optical blur, sensor noise and 8-bit quantisation.
//!
//! Each sample's ray comes from undistorting its pixel position ([`RayMap`], computed once
//! per camera), so straight board edges bend exactly as the projection model bends them.

use super::camera::Intrinsics;
use super::chain::Pose;
use super::image::GrayImage;
use super::ini::BoardSpec;
use crate::rng::Rng;
use nalgebra::{Vector2, Vector3};

/// How the frame is rendered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Samples per pixel along each axis (`n × n` per pixel).
    pub supersample: usize,
    /// Optical blur, standard deviation in pixels.
    pub blur_sigma: f64,
    /// Sensor noise, standard deviation in intensity (0-1).
    pub noise_sigma: f64,
    /// Intensity of the black squares.
    pub black: f32,
    /// Intensity of the white squares and the paper's margin.
    pub white: f32,
    /// Intensity of what is behind the board.
    pub background: f32,
    /// The paper's white margin around the squares (m).
    pub margin: f64,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            supersample: 4,
            blur_sigma: 0.7,
            noise_sigma: 0.02,
            black: 0.12,
            white: 0.85,
            background: 0.45,
            margin: 0.02,
        }
    }
}

/// Every sample's undistorted ray `(x, y)` (the ray is `(x, y, 1)`) for one camera.
#[derive(Clone, Debug, PartialEq)]
pub struct RayMap {
    intrinsics: Intrinsics,
    supersample: usize,
    rays: Vec<Option<Vector2<f64>>>,
}

impl RayMap {
    /// The rays of `camera` at `supersample × supersample` samples per pixel.
    pub fn new(camera: &Intrinsics, supersample: usize) -> Self {
        let n = supersample.max(1);
        let (w, h) = (camera.width as usize, camera.height as usize);
        let mut rays = Vec::with_capacity(w * h * n * n);
        for y in 0..h {
            for x in 0..w {
                for sy in 0..n {
                    for sx in 0..n {
                        let u = x as f64 - 0.5 + (sx as f64 + 0.5) / n as f64;
                        let v = y as f64 - 0.5 + (sy as f64 + 0.5) / n as f64;
                        rays.push(camera.unproject(u, v));
                    }
                }
            }
        }
        RayMap {
            intrinsics: *camera,
            supersample: n,
            rays,
        }
    }

    /// The camera these rays belong to.
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }
}

/// The intensity of the printed board at board-frame point `(x, y)`, or `None` off the paper.
fn board_intensity(spec: &BoardSpec, o: &RenderOptions, x: f64, y: f64) -> Option<f32> {
    let s = spec.square;
    let (x0, y0) = (-s - o.margin, -s - o.margin);
    let (x1, y1) = (
        spec.inner_x as f64 * s + o.margin,
        spec.inner_y as f64 * s + o.margin,
    );
    if x < x0 || y < y0 || x > x1 || y > y1 {
        return None;
    }
    // Squares (a, b), a in 0..=inner_x, cover x in [(a-1)s, as]; (0, 0) is black.
    let a = (x / s).floor() + 1.0;
    let b = (y / s).floor() + 1.0;
    let inside = a >= 0.0 && b >= 0.0 && a <= spec.inner_x as f64 && b <= spec.inner_y as f64;
    if inside && (a as i64 + b as i64) % 2 == 0 {
        Some(o.black)
    } else {
        Some(o.white)
    }
}

/// Renders the board at `board` (the board frame in the camera frame) as the camera of
/// `rays` sees it, with `options`' blur and noise (noise drawn from `rng`).
pub fn render_board(
    rays: &RayMap,
    spec: &BoardSpec,
    board: &Pose,
    options: &RenderOptions,
    rng: &mut Rng,
) -> GrayImage {
    let c = rays.intrinsics;
    let (w, h) = (c.width as usize, c.height as usize);
    let n = rays.supersample;
    let normal = board.rotation.column(2).into_owned();
    let plane = normal.dot(&board.translation);
    let mut img = GrayImage::filled(w, h, 0.0);
    let per = (n * n) as f32;
    for (p, px) in img.data.iter_mut().enumerate() {
        let mut acc = 0.0f32;
        for ray in &rays.rays[p * n * n..(p + 1) * n * n] {
            let value = ray.and_then(|r| {
                let dir = Vector3::new(r.x, r.y, 1.0);
                let denom = normal.dot(&dir);
                if denom.abs() < 1e-12 {
                    return None;
                }
                let t = plane / denom;
                if t <= 0.0 {
                    return None;
                }
                let q = board.apply_inverse(&(dir * t));
                board_intensity(spec, options, q.x, q.y)
            });
            acc += value.unwrap_or(options.background);
        }
        *px = acc / per;
    }
    let mut img = img.gaussian_blur(options.blur_sigma);
    for v in img.data.iter_mut() {
        let noisy = *v as f64 + rng.gaussian(options.noise_sigma);
        *v = ((noisy.clamp(0.0, 1.0) * 255.0).round() / 255.0) as f32;
    }
    img
}

/// Where the board's inner corners fall in the image (the projection model), in
/// [`BoardSpec::points`] order; `None` for a corner behind the camera or beyond the model.
pub fn project_corners(
    camera: &Intrinsics,
    spec: &BoardSpec,
    board: &Pose,
) -> Vec<Option<Vector2<f64>>> {
    spec.points()
        .iter()
        .map(|p| camera.project(&board.apply(p)))
        .collect()
}

/// Whether the whole printed board (squares and margin) projects inside the image with
/// `margin_px` pixels to spare, sampled along its outline.
pub fn board_in_view(
    camera: &Intrinsics,
    spec: &BoardSpec,
    board: &Pose,
    options: &RenderOptions,
    margin_px: f64,
) -> bool {
    let s = spec.square;
    let (x0, y0) = (-s - options.margin, -s - options.margin);
    let (x1, y1) = (
        spec.inner_x as f64 * s + options.margin,
        spec.inner_y as f64 * s + options.margin,
    );
    let steps = 40;
    (0..=steps).all(|k| {
        let f = k as f64 / steps as f64;
        [
            Vector3::new(x0 + f * (x1 - x0), y0, 0.0),
            Vector3::new(x0 + f * (x1 - x0), y1, 0.0),
            Vector3::new(x0, y0 + f * (y1 - y0), 0.0),
            Vector3::new(x1, y0 + f * (y1 - y0), 0.0),
        ]
        .iter()
        .all(|p| {
            camera
                .project(&board.apply(p))
                .is_some_and(|uv| camera.contains(&uv, margin_px))
        })
    })
}
