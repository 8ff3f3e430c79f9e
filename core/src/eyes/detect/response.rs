//! Saddle candidates: local maxima of the Hessian's negative determinant, and the ring test
//! that tells an X-junction from an L-corner.

use super::DetectOptions;
use crate::eyes::image::GrayImage;
use nalgebra::Vector2;

/// The saddle response `-(Ixx·Iyy - Ixy²)` of a smoothed image, per pixel.
fn saddle_response(img: &GrayImage) -> Vec<f32> {
    let (w, h) = (img.width as isize, img.height as isize);
    let mut out = vec![0.0f32; img.data.len()];
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let c = img.at(x, y);
            let ixx = img.at(x + 1, y) - 2.0 * c + img.at(x - 1, y);
            let iyy = img.at(x, y + 1) - 2.0 * c + img.at(x, y - 1);
            let ixy = (img.at(x + 1, y + 1) - img.at(x + 1, y - 1) - img.at(x - 1, y + 1)
                + img.at(x - 1, y - 1))
                / 4.0;
            out[(y * w + x) as usize] = ixy * ixy - ixx * iyy;
        }
    }
    out
}

/// Whether the ring of `radius` around `(x, y)` is an X-junction's: enough contrast, and
/// point-symmetric (each sample like the one opposite), which an L-corner of the board's
/// outline and a straight edge are not (they are dark on one side, bright on the other).
pub(super) fn is_x_junction(img: &GrayImage, x: f64, y: f64, radius: f64) -> bool {
    const N: usize = 16;
    let ring: Vec<f64> = (0..N)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / N as f64;
            img.sample(x + radius * a.cos(), y + radius * a.sin())
        })
        .collect();
    let (lo, hi) = ring
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(*v), h.max(*v))
        });
    let contrast = hi - lo;
    if contrast < 0.08 {
        return false;
    }
    let asymmetry = (0..N / 2)
        .map(|k| (ring[k] - ring[k + N / 2]).abs())
        .sum::<f64>()
        / (N / 2) as f64;
    asymmetry < 0.2 * contrast
}

/// Whole-pixel positions of saddle candidates (local maxima of the response), strongest first.
pub(super) fn saddle_candidates(smooth: &GrayImage, o: &DetectOptions) -> Vec<Vector2<f64>> {
    let r = saddle_response(smooth);
    let (w, h) = (smooth.width as isize, smooth.height as isize);
    let max = r.iter().copied().fold(0.0f32, f32::max);
    let floor = (o.relative_threshold as f32 * max).max(1e-4);
    let mut found: Vec<(f32, Vector2<f64>)> = Vec::new();
    let edge = 3;
    for y in edge..h - edge {
        for x in edge..w - edge {
            let v = r[(y * w + x) as usize];
            if v < floor {
                continue;
            }
            let mut is_max = true;
            'n: for dy in -2..=2isize {
                for dx in -2..=2isize {
                    if (dx, dy) == (0, 0) {
                        continue;
                    }
                    let u = r[((y + dy) * w + x + dx) as usize];
                    // Ties broken towards the first in scan order.
                    if u > v || (u == v && (dy < 0 || (dy == 0 && dx < 0))) {
                        is_max = false;
                        break 'n;
                    }
                }
            }
            if is_max {
                found.push((v, Vector2::new(x as f64, y as f64)));
            }
        }
    }
    found.sort_by(|a, b| b.0.total_cmp(&a.0));
    found.into_iter().map(|(_, p)| p).collect()
}
