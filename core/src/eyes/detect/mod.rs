//! Checkerboard corners on a grey image, without OpenCV: saddle points of the smoothed image
//! (the Hessian's negative determinant), kept only where a ring around them alternates
//! dark-bright-dark-bright (an X-junction, not an L-corner of the board's outline), refined
//! to sub-pixel by the gradient-orthogonality condition (as OpenCV's `cornerSubPix`), then
//! assembled into the board's grid. A board is reported only when exactly its
//! `inner_x × inner_y` grid is found, so a board partly out of view gives nothing.

mod grid;
mod response;
mod subpixel;

use super::image::GrayImage;
use super::ini::BoardSpec;
use nalgebra::Vector2;

pub use grid::GridError;

/// Tuning of the detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectOptions {
    /// Smoothing before the saddle response (pixels).
    pub smoothing: f64,
    /// Candidates below this fraction of the strongest response are dropped.
    pub relative_threshold: f64,
    /// Radius of the ring that tells an X-junction (pixels).
    pub ring_radius: f64,
    /// Half-width of the sub-pixel refinement window (pixels).
    pub refine_half_width: isize,
}

impl Default for DetectOptions {
    fn default() -> Self {
        DetectOptions {
            smoothing: 1.0,
            relative_threshold: 0.05,
            ring_radius: 2.5,
            refine_half_width: 2,
        }
    }
}

/// A board found in an image: its inner corners in [`BoardSpec::points`] order.
#[derive(Clone, Debug, PartialEq)]
pub struct Detection {
    /// Corner `(i, j)` is at `corners[j * inner_x + i]` (pixels).
    pub corners: Vec<Vector2<f64>>,
}

/// Finds the board's inner corners, or says why there is no board.
///
/// The grid's first axis is the board's `inner_x` one, oriented to the right in the image
/// (positive x component); the second is oriented so that the grid keeps the board's
/// handedness (down in the image when the first points right): a board seen from the front,
/// rolled by less than 90 degrees, is labelled as [`BoardSpec::points`] labels it.
pub fn detect_board(
    image: &GrayImage,
    spec: &BoardSpec,
    options: &DetectOptions,
) -> Result<Detection, GridError> {
    let smooth = image.gaussian_blur(options.smoothing);
    let candidates = response::saddle_candidates(&smooth, options);
    let fine = image.gaussian_blur(0.6);
    // The ring test near the refined point: the best of small shifts, as the refinement of a
    // small square squeezed by the distortion can sit half a pixel off.
    let is_x = |p: &Vector2<f64>| {
        [0.6, 0.8, 1.2, 1.6].iter().any(|f| {
            (-3..=3).any(|dy| {
                (-3..=3).any(|dx| {
                    response::is_x_junction(
                        &smooth,
                        p.x + dx as f64 * 0.25,
                        p.y + dy as f64 * 0.25,
                        f * options.ring_radius,
                    )
                })
            })
        })
    };
    let refined: Vec<Vector2<f64>> = candidates
        .iter()
        .filter_map(|c| subpixel::refine(&fine, *c, options.refine_half_width))
        .filter(is_x)
        .collect();
    let refined = dedup(refined, 1.5);
    let accept = |c: &[Vector2<f64>]| is_checkered(&smooth, c, spec);
    grid::assemble(&refined, spec, &accept).map(|corners| Detection { corners })
}

/// Whether the squares between the grid's corners alternate dark and bright as a
/// checkerboard's do: every square of one colour darker than every square of the other by a
/// clear margin. A lattice of noise or clutter does not.
fn is_checkered(img: &GrayImage, c: &[Vector2<f64>], spec: &BoardSpec) -> bool {
    let nx = spec.inner_x;
    let mut even: Vec<f64> = Vec::new();
    let mut odd: Vec<f64> = Vec::new();
    for j in 0..spec.inner_y - 1 {
        for i in 0..nx - 1 {
            let k = j * nx + i;
            let centre = (c[k] + c[k + 1] + c[k + nx] + c[k + nx + 1]) / 4.0;
            let v = img.sample(centre.x, centre.y);
            if (i + j) % 2 == 0 {
                even.push(v);
            } else {
                odd.push(v);
            }
        }
    }
    let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let gap = (min(&odd) - max(&even)).max(min(&even) - max(&odd));
    let spread = max(&even).max(max(&odd)) - min(&even).min(min(&odd));
    gap > 0.1 && gap > 0.3 * spread
}

/// Drops points within `radius` of an earlier one.
fn dedup(points: Vec<Vector2<f64>>, radius: f64) -> Vec<Vector2<f64>> {
    let mut out: Vec<Vector2<f64>> = Vec::with_capacity(points.len());
    for p in points {
        if out.iter().all(|q| (q - p).norm() > radius) {
            out.push(p);
        }
    }
    out
}
