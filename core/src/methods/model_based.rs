//! Pieces shared by the model-based methods: the estimate tracked pose by pose (the paper's
//! model, or the extended one with its error sources), and the designed probe pose that
//! shrinks the bound the most (or, time-optimal, the pose and K that reach the target on the
//! head's zero in the fewest robot-seconds).

use super::{MethodConfig, PlanEstimate};
use crate::estimate::PoseDesigner;
use crate::extended::{DesignPrior, ExtendedDesigner, PlanGoal, TimePlan, V15};
use crate::{Joints, PoseMeasurement};

/// Candidate grid levels per joint for pose design.
const DESIGN_LEVELS: usize = 5;

/// The model-based estimate over every pose so far, kept warm between poses.
#[derive(Clone, Debug, Default)]
pub(crate) struct ModelTracker {
    estimate: Option<PlanEstimate>,
    /// Why the extended model has no estimate (yet), in words.
    extended_failure: Option<String>,
}

impl ModelTracker {
    /// Re-estimates from every pose: from the previous estimate only (cheap) unless `global`
    /// or there is none yet, then from a grid over the prior box too. With an extended
    /// model, the paper model's estimate starts the extended fit until that one exists.
    pub fn update(&mut self, config: &MethodConfig, poses: &[PoseMeasurement], global: bool) {
        if poses.len() < 2 {
            return;
        }
        if config.model.is_paper() {
            self.update_paper(config, poses, global);
            return;
        }
        let warm = self
            .estimate
            .as_ref()
            .and_then(|e| e.extended.as_ref())
            .map(|e| e.vector());
        match config.extended_estimate(poses, if global { None } else { warm.as_ref() }) {
            Ok(e) => {
                self.estimate = Some(PlanEstimate::from(&e));
                self.extended_failure = None;
            }
            Err(why) => {
                self.extended_failure = Some(why.to_string());
                // Keep the last extended estimate if there is one; else the paper model's,
                // for the design's guess only (it carries no extended part).
                if warm.is_none() {
                    self.update_paper(config, poses, global);
                }
            }
        }
    }

    fn update_paper(&mut self, config: &MethodConfig, poses: &[PoseMeasurement], global: bool) {
        let warm = self.estimate.as_ref().map(|e| e.offsets);
        let result = match (global, warm) {
            (false, Some(w)) => config.tracked_estimate(poses, w),
            _ => config.model_estimate(poses, warm),
        };
        if let Ok(e) = result {
            self.estimate = Some(PlanEstimate::from(&e));
        }
    }

    pub fn estimate(&self) -> Option<&PlanEstimate> {
        self.estimate.as_ref()
    }

    /// Why the extended model has no estimate from the last update, if it has none.
    pub fn extended_failure(&self) -> Option<&str> {
        self.extended_failure.as_deref()
    }

    /// Whether every joint's 1-sigma is already within the configured target (for an
    /// extended model: the extended estimate's, every nuisance marginalised).
    pub fn precise_enough(&self, config: &MethodConfig) -> bool {
        let Some(e) = self.estimate.as_ref() else {
            return false;
        };
        if !config.model.is_paper() && e.extended.is_none() {
            return false;
        }
        e.sigma.is_some_and(|s| s.max_abs() <= config.target_sigma)
    }

    /// The full parameter vector to design at: the extended estimate, else the paper
    /// model's offsets with no error sources, else zero.
    pub fn design_point(&self, config: &MethodConfig) -> V15 {
        match self.estimate.as_ref() {
            Some(PlanEstimate {
                extended: Some(e), ..
            }) => e.vector(),
            Some(e) => config.start_vector(e.offsets, e.psi),
            None => config.start_vector(Joints::ZERO, None),
        }
    }
}

/// Greedy probe poses inside the joint limits: A-optimal for the paper's model, on the head's
/// zero for the extended one, or time-optimal.
#[derive(Clone, Debug)]
pub(crate) struct ProbeDesign {
    paper: PoseDesigner,
    extended: ExtendedDesigner,
}

/// The next probe: where, and how many samples (`None`: the configured K).
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Probe {
    At(Joints, Option<usize>),
    /// No pose fits in what is left of the time budget; the reason says how far it got.
    OutOfTime(String),
}

impl ProbeDesign {
    pub fn new(config: &MethodConfig) -> Self {
        ProbeDesign {
            paper: PoseDesigner::new(config.measurement_model(), &config.limits, DESIGN_LEVELS),
            extended: ExtendedDesigner::new(
                config.extended_model(),
                config.free_slots(),
                &config.limits,
                DESIGN_LEVELS,
                &DesignPrior::default(),
                &config.model.priors,
            )
            .with_sample_floor(config.sample_floor()),
        }
    }

    /// The next probe pose given every pose so far, at the tracker's estimate.
    pub fn next(
        &self,
        config: &MethodConfig,
        poses: &[PoseMeasurement],
        tracker: &ModelTracker,
    ) -> Probe {
        if config.time_optimal {
            return self.next_timed(config, poses, tracker);
        }
        if config.model.is_paper() {
            let guess = tracker.estimate().map(|e| e.offsets);
            return Probe::At(self.paper_next(config, poses, guess), None);
        }
        let x = tracker.design_point(config);
        let visited = config.visited_effective(poses);
        Probe::At(
            self.extended
                .next_fixed(&x, &visited, config.samples_per_pose.max(1)),
            None,
        )
    }

    /// The paper model's A-optimal pose with the configured K, at `guess`.
    pub fn paper_next(
        &self,
        config: &MethodConfig,
        poses: &[PoseMeasurement],
        guess: Option<Joints>,
    ) -> Joints {
        let var = config.noise.entry_variance(config.imu).max(1e-12);
        let weight = config.samples_per_pose.max(1) as f64 / var;
        let visited: Vec<(Joints, f64)> = poses
            .iter()
            .map(|p| (p.encoders, p.samples as f64 / var))
            .collect();
        self.paper
            .next(guess.unwrap_or(Joints::ZERO), &visited, weight)
    }

    /// The time-optimal plan's first step (see [`ExtendedDesigner::plan`]).
    pub fn plan(
        &self,
        config: &MethodConfig,
        poses: &[PoseMeasurement],
        tracker: &ModelTracker,
    ) -> TimePlan {
        let x = tracker.design_point(config);
        let visited = config.visited_effective(poses);
        let from = poses.last().map_or(Joints::ZERO, |p| p.encoders);
        let left = config
            .time_budget_s
            .map_or(f64::INFINITY, |b| b - elapsed(config, poses));
        // The stillness gate's waits so far, spent after the driver's settling, stand for
        // the wait of the poses to come.
        let waits: Vec<f64> = poses.iter().skip(1).map(|p| p.wait_s).collect();
        let mut timing = config.timing;
        if !waits.is_empty() {
            timing.settle_s += waits.iter().sum::<f64>() / waits.len() as f64;
        }
        let goal = PlanGoal {
            from,
            timing,
            target: config.target_sigma,
            budget_s: left,
            fixed_samples: config.samples_per_pose.max(1),
            zero: config.limits.clamp(-Joints::new(x[0], x[1], x[2])),
        };
        self.extended.plan(&x, &visited, &goal)
    }

    fn next_timed(
        &self,
        config: &MethodConfig,
        poses: &[PoseMeasurement],
        tracker: &ModelTracker,
    ) -> Probe {
        let plan = self.plan(config, poses, tracker);
        match plan.next {
            Some((target, k)) => Probe::At(target, Some(k)),
            None => Probe::OutOfTime(format!(
                "no further pose fits in the time budget of {:.1} s ({:.1} s spent); the bound reached {:.4}° (target {:.4}°)",
                config.time_budget_s.unwrap_or(f64::INFINITY),
                elapsed(config, poses),
                tracker
                    .estimate()
                    .and_then(|e| e.sigma)
                    .map_or(f64::NAN, |s| s.max_abs().to_degrees()),
                config.target_sigma.to_degrees()
            )),
        }
    }
}

/// Robot-seconds spent so far as the poses' clocks say: from the start of the first pose's
/// samples to the last sample.
pub(crate) fn elapsed(config: &MethodConfig, poses: &[PoseMeasurement]) -> f64 {
    match (poses.first(), poses.last()) {
        (Some(a), Some(b)) => b.time - a.time + config.timing.sample_seconds(a.samples),
        _ => 0.0,
    }
}
