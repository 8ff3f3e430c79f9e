//! The state machine itself: samples in, commands and events out.

use super::UndeterminedJoint;
use super::check::{ChainCheck, ChainCheckReport, CheckStep};
use super::report::{CalibrationReport, IterationEvent, SensorEntries};
use super::stillness::Gate;
use super::{Command, Event, Observation, ObservationError, Verdict};
use crate::estimate::{MeasurementModel, cramer_rao_bound};
use crate::extended::ModelReport;
use crate::imu::PoseAccumulator;
use crate::joints::SETTLED_PAST_LIMIT;
use crate::methods::{Plan, PlanEstimate, Planner, Step};
use crate::{ImuError, ImuKind, Joints, Method, MethodConfig, PoseMeasurement};
use std::collections::VecDeque;

#[derive(Clone, Debug, PartialEq)]
enum State {
    /// Waiting for the head to be still before sampling `wanted` (the stillness gate).
    Settling {
        wanted: usize,
    },
    Sampling {
        wanted: usize,
    },
    Moving {
        target: Joints,
    },
    Done,
}

/// One calibration run, driven from outside (see the [module docs](super)).
pub struct Calibration {
    config: MethodConfig,
    planner: Box<dyn Planner + Send>,
    state: State,
    poses: Vec<PoseMeasurement>,
    acc: PoseAccumulator,
    commands: VecDeque<Command>,
    events: VecDeque<Event>,
    moves: usize,
    samples: usize,
    rejected: usize,
    start_time: Option<f64>,
    last_time: f64,
    last_activity: f64,
    stall_reported: bool,
    estimate: Option<PlanEstimate>,
    bound: Option<Joints>,
    /// Why the sigma and the bound are not meaningful yet, while they are not.
    withheld: Option<String>,
    residual_history: Vec<f64>,
    report: Option<CalibrationReport>,
    /// The chain check while it runs.
    check: Option<ChainCheck>,
    check_report: Option<ChainCheckReport>,
    /// Where the check started (the method starts there too).
    check_start: Option<Joints>,
    /// Samples to take after the move in progress (the chain check's, or the K the planner
    /// chose for the pose; else `samples_per_pose`).
    pending_samples: Option<usize>,
    /// Samples asked for at this pose so far (in commands of at most
    /// [`MAX_SAMPLES_PER_COMMAND`]).
    requested: usize,
    /// The stillness gate while it waits, and the samples asked and received meanwhile.
    gate: Option<Gate>,
    gate_asked: usize,
    gate_got: usize,
    /// Seconds the pose being sampled waited for the head to be still.
    pose_wait: f64,
    /// Samples the driver was asked for (the [`Command::Sample`]s it polled) and has not
    /// fed yet, accepted or refused.
    in_flight: usize,
    /// Samples refused at this pose (the first one is said in a warning).
    refused_here: usize,
}

/// The most samples one [`Command::Sample`] asks for: the bridge protocol's default
/// `max_samples` per `sample` request. A pose that needs more (the chain check under a noisy
/// IMU) gets further commands as each is fed.
pub const MAX_SAMPLES_PER_COMMAND: usize = 100;

impl std::fmt::Debug for Calibration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Calibration")
            .field("method", &self.planner.method())
            .field("state", &self.state)
            .field("poses", &self.poses.len())
            .field("moves", &self.moves)
            .finish()
    }
}

impl Calibration {
    /// A calibration by `method`. The first command samples the pose the head is in now.
    pub fn new(method: Method, config: MethodConfig) -> Self {
        let planner = method.planner(&config);
        Calibration::with_planner(planner, config)
    }

    /// A calibration driven by any planner (for methods defined outside the core).
    pub fn with_planner(planner: Box<dyn Planner + Send>, config: MethodConfig) -> Self {
        let check = config.chain_check.enabled.then(|| {
            ChainCheck::new(
                &config.chain_check,
                config.head,
                config.limits,
                config.imu,
                &config.noise,
                config.samples_per_pose,
            )
        });
        let wanted = check
            .as_ref()
            .map_or(config.samples_per_pose.max(1), ChainCheck::first_samples);
        let mut commands = VecDeque::new();
        commands.push_back(Command::Sample {
            count: wanted.min(MAX_SAMPLES_PER_COMMAND),
        });
        let mut calibration = Calibration {
            acc: PoseAccumulator::new(config.imu),
            config,
            planner,
            state: State::Sampling { wanted },
            poses: Vec::new(),
            commands,
            events: VecDeque::new(),
            moves: 0,
            samples: 0,
            rejected: 0,
            start_time: None,
            last_time: 0.0,
            last_activity: 0.0,
            stall_reported: false,
            estimate: None,
            bound: None,
            withheld: None,
            residual_history: Vec::new(),
            report: None,
            check,
            check_report: None,
            check_start: None,
            pending_samples: None,
            requested: wanted.min(MAX_SAMPLES_PER_COMMAND),
            gate: None,
            gate_asked: 0,
            gate_got: 0,
            pose_wait: 0.0,
            in_flight: 0,
            refused_here: 0,
        };
        if let Some(why) = calibration.planner.refusal() {
            // Refused before anything moves: not even the chain check runs.
            let reason = format!("refused: {why}");
            calibration.commands.clear();
            calibration.check = None;
            calibration.finish(Verdict::Failed { reason }, false);
            return calibration;
        }
        if calibration.config.stillness.enabled {
            // The head may be moving at the start too: the first pose waits as well.
            calibration.commands.clear();
            calibration.settle_then_sample(None, wanted);
        }
        calibration
    }

    /// Waits for the head to be still (asking for samples in small chunks), then samples
    /// `wanted`; `since`: when the move ended (`None`: from the first sample).
    fn settle_then_sample(&mut self, since: Option<f64>, wanted: usize) {
        let gate = Gate::new(
            self.config.stillness,
            self.config.timing.sample_rate_hz,
            since,
        );
        self.gate_asked = gate.chunk();
        self.gate_got = 0;
        self.commands.push_back(Command::Sample {
            count: self.gate_asked,
        });
        self.gate = Some(gate);
        self.state = State::Settling { wanted };
    }

    /// One gyroscope sample (rad/s, sensor frame), where the IMU streams one: the stillness
    /// gate uses it while it waits; otherwise it is ignored.
    pub fn handle_gyro(&mut self, _now: f64, rate: [f64; 3]) {
        if let (State::Settling { .. }, Some(gate)) = (&self.state, self.gate.as_mut())
            && rate.iter().all(|v| v.is_finite())
        {
            gate.push_gyro(rate);
        }
    }

    /// A validated sample while the gate waits: opens it once the head is still, fails the
    /// run when it has waited too long.
    fn settling_sample(&mut self, now: f64, obs: Observation, wanted: usize) {
        let Some(gate) = self.gate.as_mut() else {
            return;
        };
        gate.push(now, obs);
        self.gate_got += 1;
        if self.gate_got < self.gate_asked {
            return;
        }
        let findings = gate.findings(&self.config.noise, self.config.imu);
        if findings.as_ref().is_some_and(|f| f.still()) {
            let pushed = gate.pushed();
            let window = gate.drain();
            self.gate = None;
            let used = &window[window.len().saturating_sub(wanted)..];
            // The wait is the samples before the pose's, at the IMU's rate: what the gate
            // spent, counted (a replay of the same samples counts the same).
            self.pose_wait =
                (pushed - used.len()) as f64 / self.config.timing.sample_rate_hz.max(1e-9);
            self.state = State::Sampling { wanted };
            for (t, o) in used {
                self.acc.push(o.encoders, &o.imu, *t);
            }
            self.requested = self.acc.len();
            if self.acc.len() >= wanted {
                self.complete_pose(now);
            } else {
                let more = (wanted - self.acc.len()).min(MAX_SAMPLES_PER_COMMAND);
                self.requested += more;
                self.commands.push_back(Command::Sample { count: more });
            }
            return;
        }
        if gate.timed_out(now) {
            let waited = now - gate.since.unwrap_or(now);
            let what = findings.map_or_else(
                || "too few samples to tell".to_string(),
                |f| f.describe(self.config.imu),
            );
            self.gate = None;
            self.fail(
                now,
                format!(
                    "the head did not come to rest within {waited:.1} s of the move's end ({what}); check the servos' gains, the joints' load, or the IMU's noise setting"
                ),
            );
            return;
        }
        let chunk = gate.chunk();
        self.gate_asked = chunk;
        self.gate_got = 0;
        self.commands.push_back(Command::Sample { count: chunk });
    }

    /// Samples `wanted` at the pose the head is at now, asked for in commands of at most
    /// [`MAX_SAMPLES_PER_COMMAND`].
    fn sample_here(&mut self, wanted: usize) {
        self.state = State::Sampling { wanted };
        self.requested = wanted.min(MAX_SAMPLES_PER_COMMAND);
        self.commands.push_back(Command::Sample {
            count: self.requested,
        });
    }

    /// Samples of the chunk asked for last that have not been taken (refused, or never
    /// sent by the driver): once everything asked for has been fed, they are asked again.
    fn missing(&self) -> usize {
        match self.state {
            State::Sampling { .. } => self.requested.saturating_sub(self.acc.len()),
            State::Settling { .. } => self.gate_asked.saturating_sub(self.gate_got),
            State::Moving { .. } | State::Done => 0,
        }
    }

    /// Whether the chain check is running (its poses are not the method's).
    pub fn is_checking_chain(&self) -> bool {
        self.check.is_some()
    }

    /// The method running.
    pub fn method(&self) -> Method {
        self.planner.method()
    }

    /// The configuration the calibration was started with.
    pub fn config(&self) -> &MethodConfig {
        &self.config
    }

    /// The next thing the driver must do, if any. A driver polls until `None` before it
    /// looks at [`is_finished`](Self::is_finished): an ended run still owes its
    /// [`Command::Stop`].
    ///
    /// A refused sample is not counted: once the driver has fed every sample it was asked
    /// for, the next command asks for the refused ones again (the driver never re-asks).
    #[must_use = "a command the driver drops never reaches the robot (a dropped Stop leaves the head moving)"]
    pub fn poll_command(&mut self) -> Option<Command> {
        if self.commands.is_empty() && self.in_flight == 0 {
            let missing = self.missing();
            if missing > 0 {
                self.commands.push_back(Command::Sample {
                    count: missing.min(MAX_SAMPLES_PER_COMMAND),
                });
            }
        }
        let command = self.commands.pop_front()?;
        if let Command::Sample { count } = command {
            self.in_flight += count;
        }
        Some(command)
    }

    /// The next event to show, if any.
    #[must_use = "events carry the iteration's results and the verdict"]
    pub fn poll_event(&mut self) -> Option<Event> {
        self.events.pop_front()
    }

    /// Whether the run has ended *and* the driver has taken every command it queued. An
    /// aborted or failed run queues [`Command::Stop`] as it ends; it is not finished until
    /// that stop has been polled, so a driver that leaves its loop on `is_finished()` cannot
    /// drop it.
    pub fn is_finished(&self) -> bool {
        self.state == State::Done && self.commands.is_empty()
    }

    /// Whether the run has ended (its verdict and report are known), even if commands are
    /// still to be polled.
    pub fn has_ended(&self) -> bool {
        self.state == State::Done
    }

    /// The final report, once finished.
    pub fn report(&self) -> Option<&CalibrationReport> {
        self.report.as_ref()
    }

    /// The method's latest estimate (after the run, the one its report gives), with its
    /// extended part when the model has one: what a later check at the zero compares with
    /// ([`final_check`](crate::methods::final_check)).
    pub fn estimate(&self) -> Option<&PlanEstimate> {
        self.estimate.as_ref()
    }

    /// Poses measured so far.
    pub fn poses(&self) -> &[PoseMeasurement] {
        &self.poses
    }

    /// The command in progress: the target of the move, if moving.
    pub fn moving_to(&self) -> Option<Joints> {
        match self.state {
            State::Moving { target } => Some(target),
            _ => None,
        }
    }

    /// Whether samples are wanted now (to sample a pose, or to see that the head is still).
    pub fn is_sampling(&self) -> bool {
        matches!(self.state, State::Sampling { .. } | State::Settling { .. })
    }

    /// The pose being sampled: samples taken so far and samples wanted (`None` while
    /// moving, settling or done). The chain check's poses take many samples (~20 s on a
    /// noisy IMU): a page shows this so a long wait is seen to progress.
    pub fn sampling_progress(&self) -> Option<(usize, usize)> {
        match self.state {
            State::Sampling { wanted } => Some((self.acc.len().min(wanted), wanted)),
            _ => None,
        }
    }

    /// Whether the procedure waits for the head to be still before it samples.
    pub fn is_settling(&self) -> bool {
        matches!(self.state, State::Settling { .. })
    }

    fn touch(&mut self, now: f64) {
        if self.start_time.is_none() {
            self.start_time = Some(now);
        }
        self.last_time = self.last_time.max(now);
        self.last_activity = now;
        self.stall_reported = false;
    }

    /// One IMU sample with its encoders. Refused samples change nothing.
    pub fn handle_observation(
        &mut self,
        now: f64,
        obs: Observation,
    ) -> Result<(), ObservationError> {
        let (wanted, settling) = match self.state {
            State::Done => return Err(ObservationError::Finished),
            State::Moving { .. } => return Err(ObservationError::NotSampling),
            State::Sampling { wanted } => (wanted, false),
            State::Settling { wanted } => (wanted, true),
        };
        self.in_flight = self.in_flight.saturating_sub(1);
        if let Err(e) = self.validate(&obs) {
            self.rejected += 1;
            self.refused_here += 1;
            if self.rejected > self.config.max_rejected_samples {
                let reason = format!(
                    "{} IMU samples refused (last: {e}); check the IMU and its configuration",
                    self.rejected
                );
                self.fail(now, reason);
            } else {
                if self.refused_here == 1 {
                    self.events.push_back(Event::Warning {
                        message: format!(
                            "IMU sample refused ({e}); asking for another (a run ends after {} refused)",
                            self.config.max_rejected_samples + 1
                        ),
                    });
                }
            }
            return Err(e.into());
        }
        self.touch(now);
        self.samples += 1;
        if settling {
            self.settling_sample(now, obs, wanted);
            return Ok(());
        }
        self.acc.push(obs.encoders, &obs.imu, now);
        if self.acc.len() >= wanted {
            self.complete_pose(now);
        } else if self.acc.len() >= self.requested {
            let more = (wanted - self.acc.len()).min(MAX_SAMPLES_PER_COMMAND);
            self.requested += more;
            self.commands.push_back(Command::Sample { count: more });
        }
        Ok(())
    }

    fn validate(&self, obs: &Observation) -> Result<(), ImuError> {
        self.config.check_observation(obs)
    }

    /// The move commanded last has finished at `encoders` (what the encoders read).
    pub fn handle_motion_done(
        &mut self,
        now: f64,
        encoders: Joints,
    ) -> Result<(), ObservationError> {
        let target = match self.state {
            State::Done => return Err(ObservationError::Finished),
            State::Sampling { .. } | State::Settling { .. } => {
                return Err(ObservationError::NotMoving);
            }
            State::Moving { target } => target,
        };
        if let Err(e) = self
            .config
            .validation
            .check_encoders(encoders, &self.config.limits)
        {
            // The head's state is unknown: the run ends here (with its stop and verdict),
            // and says why.
            self.events.push_back(Event::Warning {
                message: format!("the move's end was refused: {e}; stopping the head"),
            });
            self.fail(
                now,
                format!("the encoders at the end of the move to ({target:.3}) were refused: {e}"),
            );
            return Err(e.into());
        }
        self.touch(now);
        let miss = (encoders - target).max_abs();
        if miss > self.config.motion_tolerance {
            self.events.push_back(Event::Warning {
                message: format!(
                    "motion stopped {:.2} degrees short of its target ({target:.3}); using the encoders reached",
                    miss.to_degrees()
                ),
            });
        }
        let wanted = self
            .pending_samples
            .take()
            .unwrap_or(self.config.samples_per_pose.max(1));
        if self.config.stillness.enabled {
            self.settle_then_sample(Some(now), wanted);
        } else {
            self.sample_here(wanted);
        }
        Ok(())
    }

    /// When to call [`Calibration::handle_timeout`] next (driver's clock), if at all.
    pub fn poll_timeout(&self) -> Option<f64> {
        if self.stall_reported || self.start_time.is_none() {
            return None;
        }
        match self.state {
            State::Sampling { .. } | State::Settling { .. } => {
                Some(self.last_activity + self.config.sample_timeout_s)
            }
            State::Moving { .. } => Some(self.last_activity + self.config.move_timeout_s),
            State::Done => None,
        }
    }

    /// Reports a stall when the deadline from [`Calibration::poll_timeout`] has passed.
    pub fn handle_timeout(&mut self, now: f64) {
        let Some(deadline) = self.poll_timeout() else {
            return;
        };
        if now < deadline {
            return;
        }
        let waiting_for = match self.state {
            State::Sampling { wanted } => format!(
                "IMU samples ({} of {wanted} received at this pose)",
                self.acc.len()
            ),
            State::Settling { .. } => "IMU samples to see the head come to rest".to_string(),
            State::Moving { target } => format!("the move to {target:.3} to finish"),
            State::Done => return,
        };
        self.stall_reported = true;
        self.events.push_back(Event::Stalled {
            waiting_for,
            since: self.last_activity,
        });
    }

    /// Stops the calibration: the next command is [`Command::Stop`].
    pub fn abort(&mut self) {
        if self.state == State::Done {
            return;
        }
        self.commands.clear();
        self.commands.push_back(Command::Stop);
        self.finish(Verdict::Aborted, true);
    }

    fn fail(&mut self, now: f64, reason: String) {
        self.touch(now);
        self.commands.clear();
        self.commands.push_back(Command::Stop);
        self.finish(Verdict::Failed { reason }, true);
    }

    fn complete_pose(&mut self, now: f64) {
        (self.in_flight, self.refused_here) = (0, 0);
        let mut m = self.acc.finish().expect("samples were pushed");
        m.wait_s = std::mem::take(&mut self.pose_wait);
        self.acc = PoseAccumulator::new(self.config.imu);
        if self.check.is_some() && self.check_start.is_none() {
            // Where the check comes back to: the start, clamped into the limits for a head
            // that settled a hair past one; a head further out is not moved at all.
            match self
                .config
                .limits
                .clamp_within(m.encoders, SETTLED_PAST_LIMIT)
            {
                Ok(start) => self.check_start = Some(start),
                Err(e) => {
                    self.check = None;
                    self.fail(
                        now,
                        format!(
                            "the head rests outside its joint limits ({e}); move it inside them first, nothing moved"
                        ),
                    );
                    return;
                }
            }
        }
        if let Some(check) = self.check.as_mut() {
            let step = check.next(&m);
            let start = self.check_start.expect("set above");
            self.apply_check(now, step, m.encoders, start);
            return;
        }
        self.poses.push(m);
        let plan = self.planner.plan(&self.poses, self.moves);
        self.apply_plan(now, plan);
    }

    fn apply_plan(&mut self, now: f64, plan: Plan) {
        let last = self.poses.last().expect("a pose was measured");
        let residual = self.config.head.upright_residual(&last.up_vector());
        let residual_norm = residual[0].hypot(residual[1]);
        self.residual_history.push(residual_norm);
        if let Some(e) = plan.estimate.clone() {
            self.bound = self.bound_of(&e);
            self.estimate = Some(e);
        }
        self.withheld = self
            .estimate
            .as_ref()
            .and_then(|e| super::uncertainty_withheld(&self.config, &self.poses, e.offsets));
        let finished_by_method = plan.step == Step::Finish;
        let mut verdict = plan.verdict;
        let mut next = None;
        let (target, samples) = match plan.step {
            Step::MoveTo(target) => (Some(target), None),
            Step::Probe { target, samples } => (Some(target), Some(samples)),
            Step::Finish => (None, None),
        };
        if let Some(target) = target {
            if self.moves >= self.config.max_moves {
                verdict = Verdict::NotConverged {
                    reason: format!(
                        "move budget of {} spent before the method finished",
                        self.config.max_moves
                    ),
                };
            } else {
                // A method's target from a start a hair past a limit is taken at the limit.
                match self.config.limits.clamp_within(target, SETTLED_PAST_LIMIT) {
                    Ok(clamped) => next = Some(clamped),
                    Err(e) => {
                        verdict = Verdict::Failed {
                            reason: format!("refused a move outside the joint limits: {e}"),
                        };
                    }
                }
            }
        }
        self.events.push_back(Event::Iteration(IterationEvent {
            iteration: self.poses.len() - 1,
            encoders: last.encoders,
            entries: SensorEntries::of(last),
            residual,
            residual_norm,
            estimate: self.estimate.as_ref().map(|e| e.offsets),
            sigma: self.sigma(),
            bound: self.shown_bound(),
            next,
            verdict: verdict.clone(),
            moves: self.moves,
            time: now,
            samples: last.samples,
            robot_seconds: self.start_time.map_or(0.0, |t| now - t),
            uncertainty_withheld: self.withheld.clone(),
            undetermined: self.undetermined(),
            wait_s: last.wait_s,
        }));
        match next {
            Some(target) => {
                self.pending_samples = samples;
                self.moves += 1;
                self.state = State::Moving { target };
                self.commands.push_back(Command::MoveTo { target });
            }
            None => {
                if !verdict.is_final() {
                    verdict = Verdict::NotConverged {
                        reason: "the method stopped without a verdict".into(),
                    };
                }
                self.finish(verdict, !finished_by_method);
            }
        }
    }

    /// Carries out the chain check's step from the pose at `here`.
    fn apply_check(&mut self, now: f64, step: CheckStep, here: Joints, start: Joints) {
        let names = &self.config.chain_check.names;
        match step {
            CheckStep::MoveTo {
                target,
                samples,
                joint,
                step,
            } => {
                let target = match self.config.limits.clamp_within(target, SETTLED_PAST_LIMIT) {
                    Ok(t) => t,
                    Err(e) => {
                        self.check = None;
                        self.fail(
                            now,
                            format!("chain check: refused a move outside the joint limits: {e}"),
                        );
                        return;
                    }
                };
                // The joint the move probes, not the one that changes most from here (the
                // swing probe also takes tilt back to the start).
                self.events.push_back(Event::ChainCheck {
                    message: format!(
                        "chain check: moving {} by {:+.1}°, {samples} samples",
                        names[joint],
                        step.to_degrees()
                    ),
                    passed: None,
                });
                self.pending_samples = Some(samples);
                self.state = State::Moving { target };
                self.commands.push_back(Command::MoveTo { target });
            }
            CheckStep::Done(report) => {
                self.check = None;
                self.events.push_back(Event::ChainCheck {
                    message: format!("chain check: {}", report.verdict),
                    passed: Some(report.passed),
                });
                let passed = report.passed;
                let reason = format!("chain check: {}", report.verdict);
                self.check_report = Some(report);
                if !passed {
                    self.commands.clear();
                    self.finish(Verdict::Failed { reason }, true);
                    return;
                }
                let wanted = self.config.samples_per_pose.max(1);
                if (here - start).max_abs() > 1e-12 {
                    // Back to the start pose, where the method begins.
                    self.pending_samples = Some(wanted);
                    self.state = State::Moving { target: start };
                    self.commands.push_back(Command::MoveTo { target: start });
                } else {
                    self.sample_here(wanted);
                }
            }
        }
    }

    /// The bound's 1-sigma for the poses so far, at the estimate (for an extended model:
    /// its full parameter vector, every nuisance marginalised).
    fn bound_of(&self, estimate: &PlanEstimate) -> Option<Joints> {
        if self.config.model.is_paper() {
            return self.bound_at(estimate.offsets);
        }
        let x = estimate.extended.as_ref()?.vector();
        self.config.extended_bound(&x, &self.poses)
    }

    /// The paper model's bound's 1-sigma for the poses so far, at the given offsets.
    fn bound_at(&self, offsets: Joints) -> Option<Joints> {
        let model = MeasurementModel {
            head: self.config.head,
            full_matrix: self.config.imu == ImuKind::Orientation,
        };
        let var = self.config.noise.entry_variance(self.config.imu);
        if var <= 0.0 {
            return None;
        }
        let poses: Vec<(Joints, f64)> = self
            .poses
            .iter()
            .map(|p| (p.encoders, p.samples as f64 / var))
            .collect();
        let c = cramer_rao_bound(&model, offsets, &poses).ok()?;
        Some(Joints::new(
            c[(0, 0)].sqrt(),
            c[(1, 1)].sqrt(),
            c[(2, 2)].sqrt(),
        ))
    }

    /// The extended model's report, when the estimate has an extended part.
    fn model_report(&self) -> Option<ModelReport> {
        let ext = self.estimate.as_ref()?.extended.as_ref()?;
        Some(ModelReport::build(
            &self.config.extended_model(),
            self.config.model.set,
            &self.config.model.chest,
            ext,
            &MethodConfig::visited(&self.poses),
        ))
    }

    /// The estimate's sigma, unless withheld as not meaningful yet.
    fn sigma(&self) -> Option<Joints> {
        self.estimate
            .as_ref()
            .and_then(|e| e.sigma)
            .filter(|_| self.withheld.is_none())
    }

    /// The bound, unless withheld as not meaningful yet.
    fn shown_bound(&self) -> Option<Joints> {
        self.bound.filter(|_| self.withheld.is_none())
    }

    /// The joints the estimate cannot determine: the planner's own findings, and every
    /// joint whose (meaningful) sigma is over [`UNDETERMINED_SIGMA`](super::UNDETERMINED_SIGMA).
    fn undetermined(&self) -> Vec<UndeterminedJoint> {
        let Some(e) = self.estimate.as_ref() else {
            return Vec::new();
        };
        let mut out = e.undetermined.clone();
        if let Some(s) = self.sigma() {
            for u in UndeterminedJoint::from_sigma(s, "the estimate's own uncertainty is too large")
            {
                if !out.iter().any(|o| o.joint == u.joint) {
                    out.push(u);
                }
            }
        }
        out.sort_by_key(|u| u.joint.index());
        out
    }

    fn finish(&mut self, verdict: Verdict, partial: bool) {
        self.state = State::Done;
        let offsets = self.estimate.as_ref().map(|e| e.offsets);
        let report = CalibrationReport {
            method: self.planner.method(),
            verdict,
            offsets,
            sigma: self.sigma(),
            bound: self.shown_bound(),
            zero_pose: offsets.map(|o| -o),
            psi: self.estimate.as_ref().and_then(|e| e.psi),
            iterations: self.poses.len(),
            moves: self.moves,
            samples: self.samples,
            rejected_samples: self.rejected,
            robot_seconds: self.start_time.map_or(0.0, |t| self.last_time - t),
            residual_history: self.residual_history.clone(),
            poses: self.poses.clone(),
            chain_check: self.check_report.clone(),
            model: self.model_report(),
            undetermined: self.undetermined(),
            partial,
            uncertainty_withheld: self.withheld.clone(),
            target_sigma: self.config.time_optimal.then_some(self.config.target_sigma),
        };
        self.events
            .push_back(Event::Finished(Box::new(report.clone())));
        self.report = Some(report);
    }
}
