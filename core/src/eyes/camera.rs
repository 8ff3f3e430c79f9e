//! A camera's intrinsics as the iCub's `icubEyes.ini` gives them: a pinhole with OpenCV's
//! radial-tangential distortion (k1, k2, p1, p2), the model YARP's camera calibration fits.

use nalgebra::{Matrix2, Matrix2x3, Vector2, Vector3};

/// Pinhole intrinsics with radial (k1, k2) and tangential (p1, p2) distortion, in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
    /// Focal length along x (pixels).
    pub fx: f64,
    /// Focal length along y (pixels).
    pub fy: f64,
    /// Principal point x (pixels).
    pub cx: f64,
    /// Principal point y (pixels).
    pub cy: f64,
    /// Radial coefficient of r².
    pub k1: f64,
    /// Radial coefficient of r⁴.
    pub k2: f64,
    /// First tangential coefficient.
    pub p1: f64,
    /// Second tangential coefficient.
    pub p2: f64,
}

impl Intrinsics {
    /// iCubGenova11's left camera (robots-configuration `iCubGenova11/icubEyes.ini`,
    /// `[CAMERA_CALIBRATION_LEFT]`, commit f3caa03b).
    pub fn icub_genova11_left() -> Self {
        Intrinsics {
            width: 320,
            height: 240,
            fx: 220.067,
            fy: 219.786,
            cx: 172.046,
            cy: 107.069,
            k1: -0.425445,
            k2: 0.165625,
            p1: -0.00176938,
            p2: -0.000468328,
        }
    }

    /// iCubGenova11's right camera (`[CAMERA_CALIBRATION_RIGHT]`, same file).
    pub fn icub_genova11_right() -> Self {
        Intrinsics {
            width: 320,
            height: 240,
            fx: 220.055,
            fy: 220.119,
            cx: 150.689,
            cy: 121.511,
            k1: -0.418316,
            k2: 0.158383,
            p1: 0.000168463,
            p2: -0.000117819,
        }
    }

    /// The largest undistorted radius (normalised) where the distortion still grows with the
    /// radius: beyond it the model folds back and a point has no unique image.
    pub fn max_radius(&self) -> f64 {
        // d/dr [r (1 + k1 r² + k2 r⁴)] = 1 + 3 k1 r² + 5 k2 r⁴.
        let mut r = 0.0;
        let step = 1e-3;
        while r < 2.0 {
            let s = (r + step) * (r + step);
            if 1.0 + 3.0 * self.k1 * s + 5.0 * self.k2 * s * s <= 0.05 {
                break;
            }
            r += step;
        }
        r
    }

    /// Distorted normalised coordinates of the undistorted `(x, y)`, with the Jacobian.
    pub fn distort(&self, x: f64, y: f64) -> (Vector2<f64>, Matrix2<f64>) {
        let r2 = x * x + y * y;
        let radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
        let dradial = self.k1 + 2.0 * self.k2 * r2; // d radial / d r2
        let xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        let j = Matrix2::new(
            radial + 2.0 * x * x * dradial + 2.0 * self.p1 * y + 6.0 * self.p2 * x,
            2.0 * x * y * dradial + 2.0 * self.p1 * x + 2.0 * self.p2 * y,
            2.0 * x * y * dradial + 2.0 * self.p1 * x + 2.0 * self.p2 * y,
            radial + 2.0 * y * y * dradial + 6.0 * self.p1 * y + 2.0 * self.p2 * x,
        );
        (Vector2::new(xd, yd), j)
    }

    /// The pixel of a point in the camera frame, or `None` behind the camera or beyond
    /// [`max_radius`](Self::max_radius).
    pub fn project(&self, p: &Vector3<f64>) -> Option<Vector2<f64>> {
        self.project_with_jacobian(p).map(|(uv, _)| uv)
    }

    /// The pixel of a camera-frame point and its derivative with respect to the point.
    pub fn project_with_jacobian(
        &self,
        p: &Vector3<f64>,
    ) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        if p.z <= 1e-6 {
            return None;
        }
        let (x, y) = (p.x / p.z, p.y / p.z);
        let rmax = self.max_radius();
        if x * x + y * y > rmax * rmax {
            return None;
        }
        let (d, jd) = self.distort(x, y);
        let uv = Vector2::new(self.fx * d.x + self.cx, self.fy * d.y + self.cy);
        let jn = Matrix2x3::new(1.0 / p.z, 0.0, -x / p.z, 0.0, 1.0 / p.z, -y / p.z);
        let jf = Matrix2::new(self.fx, 0.0, 0.0, self.fy);
        Some((uv, jf * jd * jn))
    }

    /// The undistorted normalised coordinates `(x, y)` (the ray `(x, y, 1)`) of a pixel, by
    /// Newton's method on the distortion; `None` when it does not converge.
    pub fn unproject(&self, u: f64, v: f64) -> Option<Vector2<f64>> {
        let target = Vector2::new((u - self.cx) / self.fx, (v - self.cy) / self.fy);
        let mut x = target;
        for _ in 0..30 {
            let (d, j) = self.distort(x.x, x.y);
            let r = d - target;
            if r.norm() < 1e-12 {
                return Some(x);
            }
            x -= j.try_inverse()? * r;
        }
        let (d, _) = self.distort(x.x, x.y);
        ((d - target).norm() < 1e-9).then_some(x)
    }

    /// Whether a pixel lies inside the image with `margin` pixels to spare.
    pub fn contains(&self, uv: &Vector2<f64>, margin: f64) -> bool {
        uv.x >= margin
            && uv.y >= margin
            && uv.x <= self.width as f64 - 1.0 - margin
            && uv.y <= self.height as f64 - 1.0 - margin
    }
}
