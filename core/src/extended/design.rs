//! Pose design for the extended model. The objective is the bound on the head's zero (the
//! three offsets, every nuisance marginalised); the nuisances are estimated but are not the
//! goal.
//!
//! Two policies share the candidate grid and the information of each candidate:
//! - **fixed samples** ([`ExtendedDesigner::next_fixed`]): the pose that shrinks the trace of
//!   the offsets' bound the most, K samples per pose as configured (greedy A-optimal);
//! - **time-optimal** ([`ExtendedDesigner::plan`]): poses *and* K per pose to bring the
//!   largest offset 1-sigma to a target in the fewest robot-seconds, by rollout. A greedy
//!   policy takes the cheapest (pose, K) that reaches the target, else the one with the
//!   largest drop of the log-bound per second. Each step tries a short list of first steps
//!   (the greedy policy's best few, and the fixed policy's next pose), completes each with
//!   both policies played forward on the bound (at the current estimate) to the target, the
//!   move back to the zero included, and takes the first step of the quickest. The fixed
//!   policy's own plan is among those tried: the time-optimal design never *plans* to spend
//!   more robot-seconds than the fixed one (what it then spends depends on the noise, as
//!   the estimate it plans at does).
//!
//! Until the poses identify every parameter the bound does not exist: a weak [`DesignPrior`]
//! (used only to rank candidates, never in an estimate) keeps it finite. From the pose on
//! where the data identify everything, the planned bound is the estimate's own (the
//! configured priors included, the design prior left out).

use super::bound::{Bound, Factor, identified};
use super::model::{ExtendedModel, M15, V15};
use super::{PARAMETERS, Parameter};
use crate::estimate::design_candidates;
use crate::timing::MotionTiming;
use crate::{JointLimits, Joints};
use nalgebra::Matrix3;

/// The sample counts the time-optimal design chooses from.
pub const SAMPLE_OPTIONS: [usize; 6] = [10, 25, 50, 100, 200, 400];

/// Within this of a visited pose (radians, every joint) a candidate is that pose again.
const REVISIT: f64 = 0.01;

/// Longest plan played forward (poses).
const MAX_PLAN_POSES: usize = 40;
/// First steps tried by rollout: the cheapest that reach the target at once, and the best
/// by log-bound drop per second.
const SHORTLIST_FINISHING: usize = 3;
const SHORTLIST_RATED: usize = 6;

/// Whether plan `a` is better than `b`: reaching the target first, then fewer seconds (or,
/// when neither reaches it, a lower final bound).
fn better(a: &TimePlan, b: &TimePlan) -> bool {
    match (a.reaches_target, b.reaches_target) {
        (true, true) => a.predicted_seconds < b.predicted_seconds,
        (true, false) => true,
        (false, true) => false,
        (false, false) => a.final_sigma < b.final_sigma,
    }
}

/// Weak prior 1-sigmas used only to rank candidate poses (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DesignPrior {
    /// 1-sigma per parameter slot, in each parameter's unit.
    pub sigma: [f64; PARAMETERS],
}

impl Default for DesignPrior {
    /// Offsets 0.7 rad, mount 0.1 rad, bias 0.5 m/s², scale 5%, chest 0.1 rad, azimuth π:
    /// ten times a realistic head's spreads, so the data decide as soon as they can.
    fn default() -> Self {
        let mut sigma = [0.0; PARAMETERS];
        for (i, s) in sigma.iter_mut().enumerate() {
            *s = match i {
                0..=2 => 0.7,
                3..=5 => 0.1,
                6..=8 => 0.5,
                9..=11 => 0.05,
                12..=13 => 0.1,
                _ => std::f64::consts::PI,
            };
        }
        DesignPrior { sigma }
    }
}

/// A plan's first step and what the whole plan is predicted to cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimePlan {
    /// Where to go next and how many samples to take there; `None` when no pose fits in the
    /// budget. (Whether the target is reached already is the caller's to decide, from its
    /// estimate: the planned bound includes the design prior.)
    pub next: Option<(Joints, usize)>,
    /// Predicted robot-seconds from now to the target, the move to the zero and the
    /// verification there included.
    pub predicted_seconds: f64,
    /// The largest offset 1-sigma the plan ends at (the target, unless the budget or the
    /// plan length ran out first).
    pub final_sigma: f64,
    /// Whether the plan reaches the target within the budget.
    pub reaches_target: bool,
    /// The policy chosen: `"time-optimal"` or `"fixed samples"`.
    pub policy: &'static str,
}

/// Where a time-optimal plan starts from and what it aims for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanGoal {
    /// The encoders now (where the next move starts).
    pub from: Joints,
    /// Moves, settling and sampling: what each pose costs in robot-seconds.
    pub timing: MotionTiming,
    /// The largest offset 1-sigma to reach (radians).
    pub target: f64,
    /// Robot-seconds left.
    pub budget_s: f64,
    /// K of the fixed policy played forward for comparison, and of the verification at
    /// the zero.
    pub fixed_samples: usize,
    /// Where the plan ends: the estimated zero pose, where the verification samples.
    pub zero: Joints,
}

/// Pose design over a fixed candidate grid for the extended model.
#[derive(Clone, Debug)]
pub struct ExtendedDesigner {
    model: ExtendedModel,
    free: [bool; PARAMETERS],
    candidates: Vec<Joints>,
    /// The design prior (free slots only).
    prior: M15,
    /// The estimate's own priors, and the identity on the fixed slots.
    known: M15,
    parameters: Vec<Parameter>,
    /// What one pose's samples are worth beyond which K does not help: a pose of K samples
    /// counts as `1 / (1/K + floor)` samples (the encoders' tick,
    /// [`MethodConfig::effective_samples`](crate::MethodConfig::effective_samples)); 0: K.
    floor: f64,
}

fn worst(v: &[f64; 3]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

impl ExtendedDesigner {
    /// The same designer with each pose's worth capped: K samples count as
    /// `1 / (1/K + floor)` (see [`MethodConfig::effective_samples`]).
    ///
    /// [`MethodConfig::effective_samples`]: crate::MethodConfig::effective_samples
    pub fn with_sample_floor(mut self, floor: f64) -> Self {
        self.floor = if floor.is_finite() {
            floor.max(0.0)
        } else {
            0.0
        };
        self
    }

    /// What K samples at one pose are worth (see [`ExtendedDesigner::with_sample_floor`]).
    fn worth(&self, k: usize) -> f64 {
        let k = k.max(1) as f64;
        1.0 / (1.0 / k + self.floor)
    }

    /// A designer for the slots in `free` over a grid of `levels` per joint within `limits`.
    pub fn new(
        model: ExtendedModel,
        free: [bool; PARAMETERS],
        limits: &JointLimits,
        levels: usize,
        prior: &DesignPrior,
        priors: &[super::Prior],
    ) -> Self {
        let mut p = M15::zeros();
        let mut known = M15::zeros();
        for i in 0..PARAMETERS {
            if free[i] {
                p[(i, i)] = 1.0 / prior.sigma[i].powi(2);
            } else {
                known[(i, i)] = 1.0;
            }
        }
        for q in priors {
            let i = q.parameter.index();
            known[(i, i)] += 1.0 / (q.sigma * q.sigma);
        }
        ExtendedDesigner {
            model,
            free,
            candidates: design_candidates(limits, levels),
            prior: p,
            known,
            parameters: (0..PARAMETERS)
                .filter(|&i| free[i])
                .map(Parameter::at)
                .collect(),
            floor: 0.0,
        }
    }

    /// The candidate poses (encoder displacements, radians) the designer picks from.
    pub fn candidates(&self) -> &[Joints] {
        &self.candidates
    }

    /// The information of `visited` (`(encoders, samples)`) over the free slots with the
    /// estimate's priors: the inverse of the bound the estimate will have. While that does
    /// not identify every free slot, the design prior is added (so the planned bound exists;
    /// once the data identify everything, the plan's bound is the estimate's).
    fn information(&self, x: &V15, visited: &[(Joints, f64)]) -> M15 {
        let f = self.data_information(x, visited);
        if identified(&f, &self.parameters) {
            f
        } else {
            f + self.prior
        }
    }

    /// The information of `visited` over the free slots with the estimate's priors (the
    /// identity on fixed slots), without the design prior.
    fn data_information(&self, x: &V15, visited: &[(Joints, f64)]) -> M15 {
        let mut f = self.model.fisher(x, visited);
        for i in 0..PARAMETERS {
            for j in 0..PARAMETERS {
                if !(self.free[i] && self.free[j]) {
                    f[(i, j)] = 0.0;
                }
            }
        }
        f + self.known
    }

    fn bound(&self, x: &V15, visited: &[(Joints, f64)]) -> Option<Bound> {
        Bound::new(
            &self.information(x, visited),
            self.data_information(x, visited),
            &self.parameters,
        )
    }

    /// One sample's information at `e` as a factor over the free slots.
    fn factor(&self, x: &V15, e: Joints) -> Factor {
        let (_, j) = self.model.predict_with_jacobian(x, e);
        let mut u = j.transpose() * self.model.sample_weight.sqrt();
        for (i, on) in self.free.iter().enumerate() {
            if !on {
                u.row_mut(i).fill(0.0);
            }
        }
        u
    }

    /// Every candidate's factor at `x`, zero for a candidate already visited: a pose
    /// sampled again reads the same encoder ticks, so its rounding is not a new draw and the
    /// design does not count on it (the estimators weight each pose as one draw).
    fn candidate_factors(&self, x: &V15, visited: &[(Joints, f64)]) -> Vec<Factor> {
        self.candidates
            .iter()
            .map(|&c| {
                if visited.iter().any(|(e, _)| (*e - c).max_abs() <= REVISIT) {
                    Factor::zeros()
                } else {
                    self.factor(x, c)
                }
            })
            .collect()
    }

    /// The bound's 1-sigma on the offsets for `visited` at `x` (design prior included).
    pub fn offsets_sigma(&self, x: &V15, visited: &[(Joints, f64)]) -> Option<Joints> {
        let b = self.bound(x, visited)?;
        let v = b.offsets_variance();
        Some(Joints::new(v[0].sqrt(), v[1].sqrt(), v[2].sqrt()))
    }

    /// The candidate that shrinks the trace of the offsets' bound the most with `samples`
    /// samples, given `visited`, at the parameters `x`.
    pub fn next_fixed(&self, x: &V15, visited: &[(Joints, f64)], samples: usize) -> Joints {
        let Some(bound) = self.bound(x, visited) else {
            return self.candidates[0];
        };
        let factors = self.candidate_factors(x, visited);
        self.best_fixed(&bound, &factors, self.worth(samples)).0
    }

    fn best_fixed(&self, bound: &Bound, factors: &[Factor], k: f64) -> (Joints, usize) {
        let mut best = (f64::INFINITY, 0);
        for (i, u) in factors.iter().enumerate() {
            let v = bound.after(u, k).variance;
            let score = v[0] + v[1] + v[2];
            if score < best.0 {
                best = (score, i);
            }
        }
        (self.candidates[best.1], best.1)
    }

    /// While the data do not identify every parameter: the (pose, K) with the largest
    /// D-optimal gain (the whole covariance's log-determinant drop) per second, K from
    /// `ks`. Returns (candidate, K, cost).
    fn best_identifying(
        &self,
        bound: &Bound,
        factors: &[Factor],
        at: Joints,
        timing: &MotionTiming,
        ks: &[usize],
    ) -> (usize, usize, f64) {
        let mut best = (f64::NEG_INFINITY, 0, ks[0], 1.0);
        for (i, u) in factors.iter().enumerate() {
            let move_s = timing.move_seconds(at, self.candidates[i]) + timing.settle_s;
            for &k in ks {
                let cost = move_s + timing.sample_seconds(k);
                let rate = bound.after(u, self.worth(k)).log_det_gain / cost;
                if rate > best.0 {
                    best = (rate, i, k, cost);
                }
            }
        }
        (best.1, best.2, best.3)
    }

    /// The time-optimal step having visited `visited`, at the parameters `x`, towards `goal`
    /// (see the module docs).
    pub fn plan(&self, x: &V15, visited: &[(Joints, f64)], goal: &PlanGoal) -> TimePlan {
        let PlanGoal {
            from,
            ref timing,
            target,
            budget_s,
            fixed_samples,
            zero,
        } = *goal;
        let target_var = target * target;
        let Some(start) = self.bound(x, visited) else {
            return TimePlan {
                next: None,
                predicted_seconds: 0.0,
                final_sigma: f64::INFINITY,
                reaches_target: false,
                policy: "time-optimal",
            };
        };
        let factors = self.candidate_factors(x, visited);
        let fixed_k = fixed_samples.max(1);
        let var = worst(&start.offsets_variance());
        let mut firsts = self.shortlist(&start, &factors, from, timing, var, target_var);
        let (_, fixed_first) = self.best_fixed(&start, &factors, self.worth(fixed_k));
        firsts.push((fixed_first, fixed_k));
        if !start.identified {
            for ks in [&[fixed_k][..], &SAMPLE_OPTIONS[..]] {
                let (i, k, _) = self.best_identifying(&start, &factors, from, timing, ks);
                firsts.push((i, k));
            }
        }
        let home = |at: Joints| timing.pose_seconds(at, zero, fixed_k);
        let mut best: Option<TimePlan> = None;
        for (i, k) in firsts {
            let c = self.candidates[i];
            let cost = timing.pose_seconds(from, c, k);
            if cost + home(c) > budget_s {
                continue;
            }
            let mut b = start.clone();
            b.add(&factors[i], self.worth(k), &self.parameters);
            let mut factors = factors.clone();
            factors[i] = Factor::zeros();
            let factors = &factors[..];
            let after = worst(&b.offsets_variance());
            let plan = if after <= target_var && b.identified {
                TimePlan {
                    next: Some((c, k)),
                    predicted_seconds: cost + home(c),
                    final_sigma: after.max(0.0).sqrt(),
                    reaches_target: true,
                    policy: "time-optimal",
                }
            } else {
                let left = budget_s - cost;
                let end = (zero, fixed_k);
                let fast = self.play(&b, factors, c, timing, target_var, left, end, None);
                let fixed = self.play(&b, factors, c, timing, target_var, left, end, Some(fixed_k));
                let rest = if better(&fixed, &fast) { fixed } else { fast };
                TimePlan {
                    next: Some((c, k)),
                    predicted_seconds: cost + rest.predicted_seconds,
                    final_sigma: rest.final_sigma,
                    reaches_target: rest.reaches_target,
                    policy: "time-optimal",
                }
            };
            if best.as_ref().is_none_or(|b| better(&plan, b)) {
                best = Some(plan);
            }
        }
        best.unwrap_or(TimePlan {
            next: None,
            predicted_seconds: 0.0,
            final_sigma: var.max(0.0).sqrt(),
            reaches_target: false,
            policy: "time-optimal",
        })
    }

    /// The first steps worth a rollout: the cheapest few that reach the target at once, and
    /// the few with the largest drop of the log-bound per second.
    fn shortlist(
        &self,
        bound: &Bound,
        factors: &[Factor],
        at: Joints,
        timing: &MotionTiming,
        var: f64,
        target_var: f64,
    ) -> Vec<(usize, usize)> {
        let mut finishing: Vec<(f64, usize, usize)> = Vec::new();
        let mut rated: Vec<(f64, usize, usize)> = Vec::new();
        for (i, u) in factors.iter().enumerate() {
            let move_s = timing.move_seconds(at, self.candidates[i]) + timing.settle_s;
            for &k in &SAMPLE_OPTIONS {
                let w = worst(&bound.after(u, self.worth(k)).variance).max(1e-300);
                let cost = move_s + timing.sample_seconds(k);
                if w <= target_var {
                    finishing.push((cost, i, k));
                } else {
                    rated.push(((var.max(1e-300) / w).ln() / cost, i, k));
                }
            }
        }
        finishing.sort_by(|a, b| a.0.total_cmp(&b.0));
        rated.sort_by(|a, b| b.0.total_cmp(&a.0));
        finishing
            .iter()
            .filter(|&&(_, i, k)| {
                bound.identified_after(&factors[i], self.worth(k), &self.parameters)
            })
            .take(SHORTLIST_FINISHING)
            .chain(rated.iter().take(SHORTLIST_RATED))
            .map(|&(_, i, k)| (i, k))
            .collect()
    }

    /// Plays one policy forward on the bound: `Some(k)` the fixed policy with K = k, `None`
    /// the time-optimal one.
    #[allow(clippy::too_many_arguments)]
    fn play(
        &self,
        start: &Bound,
        factors: &[Factor],
        from: Joints,
        timing: &MotionTiming,
        target_var: f64,
        budget_s: f64,
        (zero, verify_k): (Joints, usize),
        fixed: Option<usize>,
    ) -> TimePlan {
        let mut factors = factors.to_vec();
        let factors = &mut factors[..];
        let mut bound = start.clone();
        let mut at = from;
        let mut spent = 0.0;
        let mut first = None;
        let mut var = worst(&bound.offsets_variance());
        let home = |at: Joints| timing.pose_seconds(at, zero, verify_k);
        for _ in 0..MAX_PLAN_POSES {
            let step = match fixed {
                Some(k) if !bound.identified => {
                    self.best_identifying(&bound, factors, at, timing, &[k])
                }
                None if !bound.identified => {
                    self.best_identifying(&bound, factors, at, timing, &SAMPLE_OPTIONS)
                }
                Some(k) => {
                    let (c, i) = self.best_fixed(&bound, factors, self.worth(k));
                    (i, k, timing.pose_seconds(at, c, k))
                }
                None => self.best_timed(&bound, factors, at, timing, var, target_var),
            };
            let (i, k, cost) = step;
            if spent + cost + home(self.candidates[i]) > budget_s {
                break;
            }
            bound.add(&factors[i], self.worth(k), &self.parameters);
            factors[i] = Factor::zeros();
            spent += cost;
            at = self.candidates[i];
            first.get_or_insert((at, k));
            var = worst(&bound.offsets_variance());
            if var <= target_var && bound.identified {
                break;
            }
        }
        TimePlan {
            next: first,
            predicted_seconds: spent + home(at),
            final_sigma: if bound.identified {
                var.max(0.0).sqrt()
            } else {
                f64::INFINITY
            },
            reaches_target: var <= target_var && bound.identified,
            policy: "time-optimal",
        }
    }

    /// The time-optimal policy's step once the data identify every parameter: the cheapest
    /// (pose, K) that reaches the target, else the largest drop of the log-bound per second.
    /// Returns (candidate, K, cost).
    fn best_timed(
        &self,
        bound: &Bound,
        factors: &[Factor],
        at: Joints,
        timing: &MotionTiming,
        var: f64,
        target_var: f64,
    ) -> (usize, usize, f64) {
        let mut finishing: Option<(f64, usize, usize)> = None;
        let mut rate: (f64, usize, usize, f64) = (f64::NEG_INFINITY, 0, SAMPLE_OPTIONS[0], 1.0);
        for (i, u) in factors.iter().enumerate() {
            let move_s = timing.move_seconds(at, self.candidates[i]) + timing.settle_s;
            for &k in &SAMPLE_OPTIONS {
                let w = worst(&bound.after(u, self.worth(k)).variance).max(1e-300);
                let cost = move_s + timing.sample_seconds(k);
                if w <= target_var {
                    if finishing.is_none_or(|f| cost < f.0) {
                        finishing = Some((cost, i, k));
                    }
                    continue;
                }
                let gain = (var.max(1e-300) / w).ln() / cost;
                if gain > rate.0 {
                    rate = (gain, i, k, cost);
                }
            }
        }
        match finishing {
            Some((cost, i, k)) => (i, k, cost),
            None => (rate.1, rate.2, rate.3),
        }
    }
}

/// The offsets' covariance from the information of the free slots of `model` at `x` for
/// `visited`, without any design prior: the Cramér-Rao bound. `None` when not identifiable.
pub fn offsets_bound(
    model: &ExtendedModel,
    free: &[bool; PARAMETERS],
    x: &V15,
    visited: &[(Joints, f64)],
    priors: &[super::Prior],
) -> Option<Matrix3<f64>> {
    let mut f = model.fisher(x, visited);
    for i in 0..PARAMETERS {
        for j in 0..PARAMETERS {
            if !(free[i] && free[j]) {
                f[(i, j)] = if i == j { 1.0 } else { 0.0 };
            }
        }
    }
    for p in priors {
        let i = p.parameter.index();
        f[(i, i)] += 1.0 / (p.sigma * p.sigma);
    }
    let params: Vec<Parameter> = (0..PARAMETERS)
        .filter(|&i| free[i])
        .map(Parameter::at)
        .collect();
    if !super::Identifiability::of(&f, &params).identifiable() {
        return None;
    }
    let cov = super::fit::covariance(&f)?;
    Some(cov.fixed_view::<3, 3>(0, 0).into_owned())
}
