//! Levenberg-Marquardt on any weighted least-squares problem given by its Gauss-Newton
//! normal equations: the one iteration the neck's estimator and the eyes' estimator share.

use nalgebra::{DMatrix, DVector};

/// A weighted least-squares problem as Levenberg-Marquardt sees it.
pub trait LeastSquares {
    /// The normal equations at `x`: `(JᵀWJ, JᵀWr, cost)` with `r` the residuals and `cost`
    /// `rᵀWr`; the step solves `(JᵀWJ + λ diag) δ = −JᵀWr`.
    fn normal(&self, x: &DVector<f64>) -> (DMatrix<f64>, DVector<f64>, f64);
    /// The cost `rᵀWr` alone at `x` (non-finite when the model cannot be evaluated).
    fn cost(&self, x: &DVector<f64>) -> f64;
}

/// Levenberg-Marquardt from `x` for at most `max_iterations` steps: the damped step is taken
/// when it does not raise the cost (then the damping falls by 3), refused otherwise (then it
/// rises by 4); it stops on a negligible step or decrease. Returns the point, its cost and
/// the iterations taken.
pub fn levenberg_marquardt<P: LeastSquares + ?Sized>(
    problem: &P,
    mut x: DVector<f64>,
    max_iterations: usize,
) -> (DVector<f64>, f64, usize) {
    let (mut h, mut g, mut cost) = problem.normal(&x);
    let n = x.len();
    let mut lambda = 1e-3;
    let mut it = 0;
    while it < max_iterations {
        it += 1;
        let mut a = h.clone();
        for i in 0..n {
            a[(i, i)] += lambda * h[(i, i)].max(1e-9);
        }
        let Some(delta) = a.cholesky().map(|c| c.solve(&(-&g))) else {
            lambda *= 10.0;
            continue;
        };
        let candidate = &x + &delta;
        let next = problem.cost(&candidate);
        if next.is_finite() && next <= cost {
            let decrease = cost - next;
            x = candidate;
            (h, g, cost) = problem.normal(&x);
            lambda = (lambda / 3.0).max(1e-12);
            if delta.norm() < 1e-12 || decrease <= 1e-14 * (1.0 + cost) {
                break;
            }
        } else {
            lambda *= 4.0;
            if lambda > 1e12 {
                break;
            }
        }
    }
    (x, cost, it)
}
