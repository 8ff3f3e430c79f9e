//! The eyes' offsets by maximum likelihood over reprojection error (Levenberg-Marquardt, the
//! crate's [`levenberg_marquardt`]), with the neck's calibration as a Gaussian prior on the
//! neck's offsets, the Cramér-Rao bound, and the combinations the data cannot separate.
//!
//! The eyes' zero is relative to the head frame the neck's calibration defines: the iKin
//! chain after neck yaw, at the neck's estimated zero. Its uncertainty includes the neck's.

use super::chain::{Eye, HeadAngles, Pose};
use super::model::{Layout, Rig, View, board_pose, predict, rotation_vector};
use super::start::board_in_camera;
use crate::estimate::{LeastSquares, levenberg_marquardt};
use nalgebra::{DMatrix, DVector, Matrix3, SymmetricEigen};

/// What is known before the eyes' fit: the neck's calibration and the corners' noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyesPrior {
    /// The neck's estimated offsets (pitch, roll, yaw), rad.
    pub neck_offsets: [f64; 3],
    /// Their 1-sigma, rad (must be positive).
    pub neck_sigma: [f64; 3],
    /// The corners' noise, pixels per coordinate.
    pub pixel_sigma: f64,
}

/// Tuning of the fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyesOptions {
    /// Whether each camera's mounting (pitch, roll) is an unknown.
    pub mount: bool,
    /// Levenberg-Marquardt iterations at most.
    pub max_iterations: usize,
}

impl Default for EyesOptions {
    fn default() -> Self {
        EyesOptions {
            mount: false,
            max_iterations: 100,
        }
    }
}

/// The eyes' offsets and what came with them.
#[derive(Clone, Debug, PartialEq)]
pub struct EyesEstimate {
    /// Tilt, version and vergence offsets (true = encoder + offset), rad, relative to the
    /// head frame the neck's calibration defines.
    pub offsets: [f64; 3],
    /// The neck's offsets as refined by the images (prior plus data), rad.
    pub neck: [f64; 3],
    /// The board's pose in the root frame.
    pub board: Pose,
    /// Each camera's mounting (pitch, roll), left then right, when estimated.
    pub mounts: Option<[(f64, f64); 2]>,
    /// Covariance of the three offsets (everything else marginalised, the neck's prior
    /// included), rad².
    pub covariance: [[f64; 3]; 3],
    /// 1-sigma of tilt, version, vergence, rad.
    pub sigma: [f64; 3],
    /// Weighted squared residuals at the optimum (the prior's included).
    pub chi_square: f64,
    /// Residual count minus unknowns.
    pub dof: usize,
    /// Iterations taken.
    pub iterations: usize,
}

/// Why there is no estimate.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EyesError {
    /// Too few views (the caller's data).
    #[error("too few views: {got} (need at least {need})")]
    TooFewViews {
        /// Views given.
        got: usize,
        /// Views needed.
        need: usize,
    },
    /// A view has a corner count other than the board's (the caller's bug or data).
    #[error("view {view} has {got} corners, the board has {need}")]
    CornerCount {
        /// The view's index.
        view: usize,
        /// Corners in it.
        got: usize,
        /// The board's inner corners.
        need: usize,
    },
    /// The neck's sigma or the pixel noise is not positive (the caller's bug).
    #[error("the prior's sigmas must be positive and finite")]
    BadPrior,
    /// No start for the board's pose could be found from the first view.
    #[error("the first view's corners give no board pose")]
    NoStart,
    /// The views do not determine the offsets; the combinations they leave open, in words.
    #[error("the views do not separate: {}", combinations.join("; "))]
    NotIdentifiable {
        /// Each undetermined combination, described.
        combinations: Vec<String>,
    },
    /// The fit produced a non-finite value or left the model.
    #[error("the fit diverged")]
    Diverged,
}

struct Problem<'a> {
    rig: &'a Rig,
    layout: Layout,
    views: &'a [View],
    prior: &'a EyesPrior,
}

impl Problem<'_> {
    fn weight(&self) -> f64 {
        1.0 / (self.prior.pixel_sigma * self.prior.pixel_sigma)
    }

    fn accumulate(&self, x: &DVector<f64>, jac: bool) -> Option<(DMatrix<f64>, DVector<f64>, f64)> {
        let n = self.layout.len();
        let mut h = DMatrix::zeros(n, n);
        let mut g = DVector::zeros(n);
        let mut cost = 0.0;
        let w = self.weight();
        for v in self.views {
            let (uv, j) = predict(self.rig, self.layout, x, v, jac)?;
            let mut r = DVector::zeros(2 * uv.len());
            for (i, (p, o)) in uv.iter().zip(&v.corners).enumerate() {
                r[2 * i] = p.x - o.x;
                r[2 * i + 1] = p.y - o.y;
            }
            cost += w * r.norm_squared();
            if let Some(j) = j {
                h += w * j.transpose() * &j;
                g += w * j.transpose() * &r;
            }
        }
        for k in 0..3 {
            let s2 = self.prior.neck_sigma[k] * self.prior.neck_sigma[k];
            let r = x[Layout::NECK + k] - self.prior.neck_offsets[k];
            cost += r * r / s2;
            h[(Layout::NECK + k, Layout::NECK + k)] += 1.0 / s2;
            g[Layout::NECK + k] += r / s2;
        }
        Some((h, g, cost))
    }
}

impl LeastSquares for Problem<'_> {
    fn normal(&self, x: &DVector<f64>) -> (DMatrix<f64>, DVector<f64>, f64) {
        let n = self.layout.len();
        self.accumulate(x, true)
            .unwrap_or_else(|| (DMatrix::identity(n, n), DVector::zeros(n), f64::INFINITY))
    }

    fn cost(&self, x: &DVector<f64>) -> f64 {
        self.accumulate(x, false).map_or(f64::INFINITY, |t| t.2)
    }
}

/// The Fisher information of every unknown at `x` for views taken at `poses` (encoders and
/// eye), the neck's prior included. It is the inverse of the Cramér-Rao bound.
pub fn eyes_fisher(
    rig: &Rig,
    layout: Layout,
    x: &DVector<f64>,
    poses: &[(HeadAngles, Eye)],
    prior: &EyesPrior,
) -> Option<DMatrix<f64>> {
    let views: Vec<View> = poses
        .iter()
        .map(|&(encoders, eye)| View {
            encoders,
            eye,
            corners: vec![nalgebra::Vector2::zeros(); rig.board.corners()],
        })
        .collect();
    let p = Problem {
        rig,
        layout,
        views: &views,
        prior,
    };
    p.accumulate(x, true).map(|t| t.0)
}

/// The bound on the three offsets' covariance (everything else marginalised) from the
/// Fisher information, or the combinations it leaves undetermined.
pub fn offsets_covariance(h: &DMatrix<f64>, layout: Layout) -> Result<Matrix3<f64>, EyesError> {
    let n = h.nrows();
    // Scale to unit diagonal so the test of rank does not depend on units.
    let d: Vec<f64> = (0..n).map(|i| h[(i, i)].max(1e-300).sqrt()).collect();
    let scaled = DMatrix::from_fn(n, n, |r, c| h[(r, c)] / (d[r] * d[c]));
    let eig = SymmetricEigen::new(scaled.clone());
    let max = eig.eigenvalues.max();
    let weak: Vec<usize> = (0..n)
        .filter(|&k| eig.eigenvalues[k] < 1e-10 * max)
        .collect();
    if !weak.is_empty() {
        let combinations = weak
            .iter()
            .map(|&k| describe(&eig.eigenvectors.column(k).into_owned(), layout))
            .collect();
        return Err(EyesError::NotIdentifiable { combinations });
    }
    let inv = scaled.cholesky().ok_or(EyesError::NotIdentifiable {
        combinations: vec!["the information matrix is not positive definite".into()],
    })?;
    let inv = inv.inverse();
    Ok(Matrix3::from_fn(|r, c| inv[(r, c)] / (d[r] * d[c])))
}

/// Words for a direction the data leave open: which unknowns move together, and how.
fn describe(v: &DVector<f64>, layout: Layout) -> String {
    let mut parts: Vec<(f64, usize)> = v
        .iter()
        .enumerate()
        .filter(|(_, c)| c.abs() > 0.15)
        .map(|(k, c)| (*c, k))
        .collect();
    parts.sort_by(|a, b| b.0.abs().total_cmp(&a.0.abs()));
    let text: Vec<String> = parts
        .iter()
        .map(|(c, k)| format!("{:+.2} x {}", c, layout.name(*k)))
        .collect();
    format!(
        "these move together without changing any image: {}",
        text.join(", ")
    )
}

/// The eyes' offsets from `views` of one static board.
pub fn estimate_eyes(
    rig: &Rig,
    views: &[View],
    prior: &EyesPrior,
    options: &EyesOptions,
) -> Result<EyesEstimate, EyesError> {
    let need = 3;
    if views.len() < need {
        return Err(EyesError::TooFewViews {
            got: views.len(),
            need,
        });
    }
    if let Some((i, v)) = views
        .iter()
        .enumerate()
        .find(|(_, v)| v.corners.len() != rig.board.corners())
    {
        return Err(EyesError::CornerCount {
            view: i,
            got: v.corners.len(),
            need: rig.board.corners(),
        });
    }
    let ok = |s: f64| s.is_finite() && s > 0.0;
    if !ok(prior.pixel_sigma) || !prior.neck_sigma.iter().all(|s| ok(*s)) {
        return Err(EyesError::BadPrior);
    }
    let layout = Layout {
        mount: options.mount,
    };
    let mut x = DVector::zeros(layout.len());
    for k in 0..3 {
        x[Layout::NECK + k] = prior.neck_offsets[k];
    }
    // The board's start: its pose in the first view's camera at the eyes' zero offsets.
    let first = &views[0];
    let in_cam = board_in_camera(rig.camera(first.eye), &rig.board, &first.corners)
        .ok_or(EyesError::NoStart)?;
    let cam = rig
        .chain(first.eye)
        .camera(&super::model::true_angles(&first.encoders, &x));
    let rotation = cam.rotation * in_cam.rotation;
    let w = rotation_vector(&rotation);
    let t = cam.apply(&in_cam.translation);
    for k in 0..3 {
        x[Layout::BOARD_ROTATION + k] = w[k];
        x[Layout::BOARD_TRANSLATION + k] = t[k];
    }
    let problem = Problem {
        rig,
        layout,
        views,
        prior,
    };
    let (x, cost, iterations) = levenberg_marquardt(&problem, x, options.max_iterations);
    if !cost.is_finite() || x.iter().any(|v| !v.is_finite()) {
        return Err(EyesError::Diverged);
    }
    let (h, _, _) = problem.normal(&x);
    let full = offsets_covariance(&h, layout)?;
    let residuals = views.len() * 2 * rig.board.corners() + 3;
    Ok(EyesEstimate {
        offsets: [x[0], x[1], x[2]],
        neck: [x[3], x[4], x[5]],
        board: board_pose(&x),
        mounts: layout.mount.then(|| [(x[12], x[13]), (x[14], x[15])]),
        covariance: std::array::from_fn(|r| std::array::from_fn(|c| full[(r, c)])),
        sigma: std::array::from_fn(|k| full[(k, k)].sqrt()),
        chi_square: cost,
        dof: residuals.saturating_sub(layout.len()),
        iterations,
    })
}

/// The corners' noise the residuals of `estimate` say, pixels per coordinate: the fit's
/// weighted chi-square per degree of freedom scales the noise it was weighted with.
pub fn residual_pixel_sigma(estimate: &EyesEstimate, weighted_with: f64) -> f64 {
    weighted_with * (estimate.chi_square / estimate.dof.max(1) as f64).sqrt()
}

/// The eyes' offsets when the corners' noise is not known beforehand (a detector's): one fit
/// weighted with `prior.pixel_sigma`, then one weighted with the noise its residuals say, so
/// that the neck's prior and the images are balanced as the data show and the sigmas are
/// the detector's, not a guess. Returns the second fit and the noise it used.
pub fn estimate_eyes_self_weighted(
    rig: &Rig,
    views: &[View],
    prior: &EyesPrior,
    options: &EyesOptions,
) -> Result<(EyesEstimate, f64), EyesError> {
    let first = estimate_eyes(rig, views, prior, options)?;
    let sigma = residual_pixel_sigma(&first, prior.pixel_sigma);
    if !sigma.is_finite() || sigma <= 0.0 {
        return Err(EyesError::Diverged);
    }
    let again = EyesPrior {
        pixel_sigma: sigma,
        ..*prior
    };
    Ok((estimate_eyes(rig, views, &again, options)?, sigma))
}
