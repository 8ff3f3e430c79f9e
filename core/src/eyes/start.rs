//! A start for the board's pose: the plane-to-image homography of one view (direct linear
//! transform on undistorted corners), decomposed into the board's pose in that camera.

use super::camera::Intrinsics;
use super::chain::Pose;
use super::ini::BoardSpec;
use nalgebra::{DMatrix, Matrix3, Vector2, Vector3};

/// The board's pose in the camera frame from its corners in one image, or `None` when the
/// corners do not give a homography.
pub fn board_in_camera(
    cam: &Intrinsics,
    spec: &BoardSpec,
    corners: &[Vector2<f64>],
) -> Option<Pose> {
    let points = spec.points();
    if corners.len() != points.len() || points.len() < 4 {
        return None;
    }
    let mut a = DMatrix::zeros(2 * points.len(), 9);
    for (i, (p, c)) in points.iter().zip(corners).enumerate() {
        let n = cam.unproject(c.x, c.y)?;
        let (x, y) = (p.x, p.y);
        let row = [x, y, 1.0, 0.0, 0.0, 0.0, -n.x * x, -n.x * y, -n.x];
        let row2 = [0.0, 0.0, 0.0, x, y, 1.0, -n.y * x, -n.y * y, -n.y];
        for k in 0..9 {
            a[(2 * i, k)] = row[k];
            a[(2 * i + 1, k)] = row2[k];
        }
    }
    let svd = (a.transpose() * &a).symmetric_eigen();
    let (min, _) = svd
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))?;
    let h = svd.eigenvectors.column(min);
    let hm = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let (h1, h2, h3) = (hm.column(0), hm.column(1), hm.column(2));
    let mut lambda = 1.0 / h1.norm();
    if h3.z * lambda < 0.0 {
        lambda = -lambda;
    }
    let r1: Vector3<f64> = h1 * lambda;
    let r2: Vector3<f64> = h2 * lambda;
    let r3 = r1.cross(&r2);
    let r = Matrix3::from_columns(&[r1, r2, r3]);
    let svd = r.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut rot = u * vt;
    if rot.determinant() < 0.0 {
        rot = -rot;
    }
    Some(Pose {
        rotation: rot,
        translation: h3 * lambda,
    })
}
