//! Pose design for the eyes: from a grid of head poses within the joints' limits where both
//! cameras see the whole board, the poses chosen one by one to shrink the Cramér-Rao bound
//! of the three offsets most (A-optimal, greedy), and their robot time.

use super::chain::{Eye, HeadAngles};
use super::estimate::{EyesPrior, eyes_fisher, offsets_covariance};
use super::model::{Layout, Rig};
use super::sim::{EyesTruth, in_view};
use crate::Joints;
use crate::timing::MotionTiming;
use nalgebra::DMatrix;

/// The grid searched and the budget.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyesDesignOptions {
    /// Neck pitch, roll and yaw reach (rad, symmetric, clamped to the chain's limits).
    pub neck_reach: [f64; 3],
    /// Eyes' tilt, version and vergence reach (rad).
    pub eyes_reach: [f64; 3],
    /// Grid levels per joint (odd includes zero).
    pub levels: usize,
    /// Poses to choose (each gives one image per eye).
    pub poses: usize,
    /// Pixels the board's corners must keep from the image's border.
    pub margin_px: f64,
}

impl Default for EyesDesignOptions {
    fn default() -> Self {
        EyesDesignOptions {
            neck_reach: [0.25, 0.2, 0.3],
            eyes_reach: [0.2, 0.25, 0.2],
            levels: 3,
            poses: 8,
            margin_px: 8.0,
        }
    }
}

/// Every grid pose where both cameras see the whole board under `nominal`.
pub fn eyes_candidates(rig: &Rig, nominal: &EyesTruth, o: &EyesDesignOptions) -> Vec<HeadAngles> {
    let limits = rig.left_chain.limits();
    let lv = |reach: f64, (lo, hi): (f64, f64)| -> Vec<f64> {
        let n = o.levels.max(1);
        (0..n)
            .map(|k| {
                let f = if n == 1 {
                    0.0
                } else {
                    -1.0 + 2.0 * k as f64 / (n - 1) as f64
                };
                (f * reach).clamp(lo, hi)
            })
            .collect()
    };
    let pitch = lv(o.neck_reach[0], limits[0]);
    let roll = lv(o.neck_reach[1], limits[1]);
    let yaw = lv(o.neck_reach[2], limits[2]);
    let tilt = lv(o.eyes_reach[0], limits[3]);
    let version = lv(o.eyes_reach[1], limits[4]);
    // Vergence is kept non-negative (the eyes never diverge on the iCub).
    let vergence: Vec<f64> = lv(o.eyes_reach[2], (0.0, limits[4].1))
        .into_iter()
        .collect();
    let mut out = Vec::new();
    for &p in &pitch {
        for &r in &roll {
            for &y in &yaw {
                for &t in &tilt {
                    for &v in &version {
                        for &g in &vergence {
                            let q = HeadAngles {
                                neck: [p, r, y],
                                tilt: t,
                                version: v,
                                vergence: g,
                            };
                            if Eye::BOTH
                                .iter()
                                .all(|&e| in_view(rig, nominal, &q, e, o.margin_px))
                                && !out.contains(&q)
                            {
                                out.push(q);
                            }
                        }
                    }
                }
            }
        }
    }
    out
}

/// Poses chosen greedily from the candidates to minimise the trace of the offsets' bound
/// (the zero pose first); empty when no candidate is in view.
pub fn design_eyes_poses(
    rig: &Rig,
    nominal: &EyesTruth,
    prior: &EyesPrior,
    layout: Layout,
    o: &EyesDesignOptions,
) -> Vec<HeadAngles> {
    let candidates = eyes_candidates(rig, nominal, o);
    let x = nominal.parameters(layout);
    let info: Vec<DMatrix<f64>> = candidates
        .iter()
        .map(|q| {
            let poses = [(*q, Eye::Left), (*q, Eye::Right)];
            let mut h = eyes_fisher(rig, layout, &x, &poses, prior)
                .unwrap_or_else(|| DMatrix::zeros(layout.len(), layout.len()));
            // The prior is counted once, below.
            for k in 0..3 {
                h[(Layout::NECK + k, Layout::NECK + k)] -= 1.0 / prior.neck_sigma[k].powi(2);
            }
            h
        })
        .collect();
    let n = layout.len();
    let mut total = DMatrix::zeros(n, n);
    for k in 0..3 {
        total[(Layout::NECK + k, Layout::NECK + k)] = 1.0 / prior.neck_sigma[k].powi(2);
    }
    let mut chosen: Vec<usize> = Vec::new();
    if let Some(z) = candidates.iter().position(|q| *q == HeadAngles::default()) {
        total += &info[z];
        chosen.push(z);
    }
    while chosen.len() < o.poses.min(candidates.len()) {
        let ridge = DMatrix::identity(n, n) * 1e-6 * total.diagonal().max().max(1.0);
        let best = (0..candidates.len())
            .filter(|k| !chosen.contains(k))
            .map(|k| {
                let h = &total + &info[k] + &ridge;
                let score = offsets_covariance(&h, layout).map_or(f64::INFINITY, |c| c.trace());
                (k, score)
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((k, _)) = best else { break };
        total += &info[k];
        chosen.push(k);
    }
    chosen.into_iter().map(|k| candidates[k]).collect()
}

/// Robot seconds to visit `poses` from the zero pose: each move at `timing`'s neck speeds
/// (the eyes at the neck's fastest), its settling, and `frames` camera frames at `fps`.
pub fn eyes_robot_seconds(
    poses: &[HeadAngles],
    timing: &MotionTiming,
    frames: usize,
    fps: f64,
) -> f64 {
    let mut from = HeadAngles::default();
    let eye_speed = timing.speed.to_array().iter().copied().fold(0.0, f64::max);
    let mut total = 0.0;
    for q in poses {
        let neck = timing.move_seconds(
            Joints::new(from.neck[0], from.neck[1], from.neck[2]),
            Joints::new(q.neck[0], q.neck[1], q.neck[2]),
        );
        let eyes = [
            q.tilt - from.tilt,
            q.version - from.version,
            q.vergence - from.vergence,
        ]
        .iter()
        .map(|d| d.abs() / eye_speed)
        .fold(0.0, f64::max);
        total += neck.max(eyes) + timing.settle_s + frames as f64 / fps;
        from = *q;
    }
    total
}
