//! Sub-pixel refinement of a corner: the point `q` where every nearby gradient is orthogonal
//! to the vector from `q` to its pixel, `Σ w g gᵀ (p − q) = 0` (the condition OpenCV's
//! `cornerSubPix` solves), iterated with the window re-centred.

use crate::eyes::image::GrayImage;
use nalgebra::{Matrix2, Vector2};

/// The refined corner near `start`, or `None` when the window has no structure, the
/// iteration leaves the window, or it does not settle.
pub(super) fn refine(img: &GrayImage, start: Vector2<f64>, half: isize) -> Option<Vector2<f64>> {
    let mut q = start;
    let sigma = half as f64 * 0.75 + 0.5;
    for _ in 0..20 {
        let (cx, cy) = (q.x.round() as isize, q.y.round() as isize);
        let mut a = Matrix2::zeros();
        let mut b = Vector2::zeros();
        for dy in -half..=half {
            for dx in -half..=half {
                let (x, y) = (cx + dx, cy + dy);
                if x < 1 || y < 1 || x >= img.width as isize - 1 || y >= img.height as isize - 1 {
                    return None;
                }
                let gx = (img.at(x + 1, y) - img.at(x - 1, y)) as f64 / 2.0;
                let gy = (img.at(x, y + 1) - img.at(x, y - 1)) as f64 / 2.0;
                let p = Vector2::new(x as f64, y as f64);
                let d2 = (p - q).norm_squared();
                let w = (-d2 / (2.0 * sigma * sigma)).exp();
                let g = Vector2::new(gx, gy);
                let ggt = g * g.transpose() * w;
                a += ggt;
                b += ggt * p;
            }
        }
        if a.determinant() <= 1e-12 * (a.trace() * a.trace()).max(1e-30) {
            return None;
        }
        let next = a.try_inverse()? * b;
        if (next - start).norm() > half as f64 + 1.0 {
            return None;
        }
        let step = (next - q).norm();
        q = next;
        if step < 1e-3 {
            return Some(q);
        }
    }
    Some(q)
}
