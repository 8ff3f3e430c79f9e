//! Replaying a session recording (`headcal replay`). Two honest ways to re-run an estimator
//! on recorded data, never inventing a measurement:
//!
//! - [`estimate`]: the model-based estimator (Levenberg-Marquardt, with the Cramér-Rao bound)
//!   on every pose the session measured, whatever method chose those poses (but the chain
//!   check's: the replay starts where the method did). A recording keeps every sample the
//!   bridge sent, the stillness gate's wait included: each pose is the samples the
//!   calibration averaged there, its last K (the stored report's count), or without a
//!   report, the samples from where the gate, run again, found the head still
//!   ([`RecordedPose::used`]).
//! - [`rerun`]: a method's own procedure (the core's [`Calibration`]) fed with the recorded
//!   observations. Where it asks for a pose, the recording must hold one within
//!   [`POSE_MATCH`] of it, each used at most once; where it does not, the replay stops there
//!   and says so. The method that made the recording replays in full; another method follows
//!   only as far as it asks for poses the recording visited.

use headcal_core::estimate::cramer_rao_bound;
use headcal_core::imu::PoseAccumulator;
use headcal_core::procedure::{VirtualRobot, drive};
use headcal_core::protocol::{ClientMessage, RobotDescription};
use headcal_core::{
    Calibration, CalibrationReport, Estimate, Event, Joints, Method, MethodConfig, Observation,
    PoseMeasurement,
};
use headcal_hub::record::{RECORDING_VERSION, RecordError, RecordEvent, RecordLine};
use serde::Serialize;

/// How close (radians, per joint) a recorded pose must be to a method's target to stand in
/// for it: the bridge's own "reached" tolerance.
pub const POSE_MATCH: f64 = 0.01;

/// Why a recording cannot be replayed. All describe the file.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("line {line}: {message}")]
    BadLine { line: usize, message: String },
    /// The file was written in another version of the recording format.
    #[error(
        "line {line}: recording format version {found}; this headcal reads version {RECORDING_VERSION} only (replay it with the headcal that recorded it)"
    )]
    Version { line: usize, found: u32 },
    #[error("the recording has no `start` line (not a headcal session recording?)")]
    NoStart,
    #[error("the recording holds no samples")]
    NoSamples,
    #[error("estimation failed: {0}")]
    Estimate(#[from] headcal_core::EstimateError),
}

/// The samples taken at one rest pose (every `samples` reply between two moves).
#[derive(Clone, Debug)]
pub struct RecordedPose {
    /// The encoders at rest after the move here (`None` for the start pose).
    pub reached: Option<Joints>,
    /// The move's target, where the recording holds the `move` command (a servo that sags
    /// ends away from it: the method asked for the target).
    pub target: Option<Joints>,
    /// Every sample received at the pose, oldest first: the stillness gate's wait first,
    /// where it waited, then the samples averaged.
    pub observations: Vec<Observation>,
    /// The robot's clock when each observation was taken (the `samples` line's stamps, or
    /// the line's `t` in recordings without them).
    pub times: Vec<f64>,
    /// The robot's clock when the move here ended (its `move_done` line's `t`).
    pub moved_at: Option<f64>,
    /// How many of the last samples the calibration averaged here, when the stored report
    /// says (`None`: no report, or one whose poses do not match the recording's).
    pub averaged: Option<usize>,
}

impl RecordedPose {
    /// The samples the calibration averaged at this pose, of those it took (valid for
    /// `config`, [`MethodConfig::check_observation`]): the last [`RecordedPose::averaged`]
    /// when the report says; else, with the stillness gate on in `config`, those from where
    /// the gate run again over the pose found the head still (all of them when it never
    /// did); else all of them.
    pub fn used(&self, config: &MethodConfig) -> Vec<Observation> {
        let all = &self.observations[..];
        let from = match self.averaged {
            Some(_) => 0,
            None if config.stillness.enabled => {
                headcal_core::procedure::still_from(config, all).unwrap_or(0)
            }
            None => 0,
        };
        let taken: Vec<Observation> = all[from..]
            .iter()
            .filter(|o| config.check_observation(o).is_ok())
            .copied()
            .collect();
        let keep = self.averaged.unwrap_or(taken.len()).min(taken.len());
        taken[taken.len() - keep..].to_vec()
    }
}

/// A parsed recording.
#[derive(Clone, Debug)]
pub struct Recording {
    pub robot: RobotDescription,
    pub session: String,
    pub poses: Vec<RecordedPose>,
    /// The report the client stored, if any (the last one).
    pub report: Option<CalibrationReport>,
    /// Set when the recording goes on after an `apply_zero`; only what came before is used,
    /// since the encoder frame changed there.
    pub truncated_at_zero: bool,
    /// Poses of the chain check before the method, left out of `poses` (the report says
    /// how many moves it made: its poses are those and the start).
    pub chain_check_poses: usize,
}

impl Recording {
    /// Parses JSONL text as written by the bridge's recorder.
    pub fn parse(text: &str) -> Result<Recording, ReplayError> {
        let mut robot = None;
        let mut session = String::new();
        let mut poses = vec![RecordedPose {
            reached: None,
            target: None,
            observations: Vec::new(),
            times: Vec::new(),
            moved_at: None,
            averaged: None,
        }];
        let mut targets = std::collections::HashMap::new();
        let mut report = None;
        let mut truncated_at_zero = false;
        for (i, raw) in text.lines().enumerate() {
            if raw.trim().is_empty() {
                continue;
            }
            let line = RecordLine::parse(raw).map_err(|e| match e {
                RecordError::Version { found } => ReplayError::Version { line: i + 1, found },
                RecordError::Json(e) => ReplayError::BadLine {
                    line: i + 1,
                    message: e.to_string(),
                },
            })?;
            match line.event {
                RecordEvent::Start {
                    robot: r,
                    session: s,
                    ..
                } => {
                    robot = Some(r);
                    session = s;
                }
                RecordEvent::Samples { samples, times, .. } => {
                    if let Some(last) = poses.last_mut() {
                        let stamps =
                            (0..samples.len()).map(|k| times.get(k).copied().unwrap_or(line.t));
                        last.times.extend(stamps);
                        last.observations.extend(samples);
                    }
                }
                RecordEvent::MoveDone { id, encoders, .. } => poses.push(RecordedPose {
                    reached: Some(encoders),
                    target: targets.remove(&id),
                    observations: Vec::new(),
                    times: Vec::new(),
                    moved_at: Some(line.t),
                    averaged: None,
                }),
                RecordEvent::Command {
                    message: ClientMessage::Move { id, target },
                } => {
                    targets.insert(id, target);
                }
                RecordEvent::ZeroApplied { .. } => {
                    truncated_at_zero = true;
                    break;
                }
                RecordEvent::Command {
                    message: ClientMessage::Report { report: r, .. },
                } => report = Some(*r),
                RecordEvent::Command { .. }
                | RecordEvent::Stopped { .. }
                | RecordEvent::Error { .. }
                | RecordEvent::End { .. } => {}
            }
        }
        let robot = robot.ok_or(ReplayError::NoStart)?;
        poses.retain(|p| !p.observations.is_empty());
        // The chain check's poses are not the method's: the replay starts where it did.
        let chain_check_poses = report
            .as_ref()
            .and_then(|r: &CalibrationReport| r.chain_check.as_ref())
            .map_or(0, |c| (c.moves + 1).min(poses.len()));
        poses.drain(..chain_check_poses);
        if poses.is_empty() {
            return Err(ReplayError::NoSamples);
        }
        // The report's poses are the method's, in order: each says how many samples it
        // averaged (the last ones: the gate's wait comes first).
        if let Some(r) = report.as_ref().filter(|r| {
            r.poses.len() == poses.len()
                && r.poses
                    .iter()
                    .zip(&poses)
                    .all(|(m, p)| m.samples <= p.observations.len())
        }) {
            for (p, m) in poses.iter_mut().zip(&r.poses) {
                p.averaged = Some(m.samples);
            }
        }
        Ok(Recording {
            robot,
            session,
            poses,
            report,
            truncated_at_zero,
            chain_check_poses,
        })
    }

    /// The method configuration for the recorded robot, without the chain check (its
    /// poses are not replayed).
    pub fn config(&self, samples_per_pose: usize) -> MethodConfig {
        let mut c = crate::client::method_config(&self.robot, samples_per_pose);
        c.chain_check.enabled = false;
        c
    }

    /// Every pose's samples averaged, as the estimators consume them (the samples the
    /// calibration averaged, [`RecordedPose::used`]).
    pub fn measurements(&self) -> Vec<PoseMeasurement> {
        let config = self.config(1);
        self.poses
            .iter()
            .filter_map(|p| {
                let used = p.used(&config);
                let first = used.first()?;
                let mut acc = PoseAccumulator::new(first.imu.kind());
                for (k, o) in used.iter().enumerate() {
                    acc.push(o.encoders, &o.imu, k as f64);
                }
                acc.finish()
            })
            .collect()
    }
}

/// The model-based estimate from every recorded pose, with the bound at it.
#[derive(Clone, Debug, Serialize)]
pub struct Reestimate {
    pub estimate: Estimate,
    pub bound: Option<Joints>,
    pub poses: usize,
    pub samples: usize,
}

/// Re-estimates the offsets from all the recording's poses.
pub fn estimate(rec: &Recording) -> Result<Reestimate, ReplayError> {
    let config = rec.config(1);
    let poses = rec.measurements();
    let estimate = config.model_estimate(&poses, None)?;
    let var = config.noise.entry_variance(config.imu);
    let weights: Vec<(Joints, f64)> = poses
        .iter()
        .map(|p| (p.encoders, p.samples as f64 / var.max(1e-12)))
        .collect();
    let bound = cramer_rao_bound(&config.measurement_model(), estimate.offsets, &weights)
        .ok()
        .map(|c| Joints::new(c[(0, 0)].sqrt(), c[(1, 1)].sqrt(), c[(2, 2)].sqrt()));
    Ok(Reestimate {
        estimate,
        bound,
        samples: poses.iter().map(|p| p.samples).sum(),
        poses: poses.len(),
    })
}

/// The outcome of re-running a method on a recording.
#[derive(Clone, Debug, Serialize)]
pub struct Rerun {
    pub report: CalibrationReport,
    /// Why the replay stopped before the method finished, if it did.
    pub stopped_early: Option<String>,
}

/// Why a recording cannot answer what the method asks.
#[derive(Debug, thiserror::Error)]
enum ReplayStop {
    /// The method asks for a pose the recording never visited.
    #[error("{method} asks for the pose ({target:.4}) rad, which the recording never visited")]
    PoseNotVisited { method: Method, target: Joints },
    /// The method wants more samples at a pose than the recording has.
    #[error("pose {pose} of the recording has {have} samples; the method wanted more")]
    OutOfSamples { pose: usize, have: usize },
}

/// The recording as a robot: a move goes to the recorded pose at that target (each pose
/// used once), a sample is the next recorded observation there; its clock is the recorded
/// robot time of each (the live run's clock, so the method decides as it did live).
struct Replayed<'a> {
    rec: &'a Recording,
    method: Method,
    used: Vec<bool>,
    current: usize,
    /// Next observation at the current pose.
    cursor: usize,
    /// The recorded robot time of the last move's end or sample.
    clock: f64,
}

impl VirtualRobot for Replayed<'_> {
    type Error = ReplayStop;

    fn move_to(&mut self, target: Joints) -> Result<(Joints, f64), ReplayStop> {
        let poses = &self.rec.poses;
        let found = (0..poses.len()).find(|&k| {
            !self.used[k]
                && poses[k]
                    .target
                    .or(poses[k].reached)
                    .or_else(|| poses[k].observations.first().map(|o| o.encoders))
                    .is_some_and(|e| (e - target).max_abs() <= POSE_MATCH)
        });
        let Some(k) = found else {
            return Err(ReplayStop::PoseNotVisited {
                method: self.method,
                target,
            });
        };
        self.used[k] = true;
        self.current = k;
        self.cursor = 0;
        self.clock = poses[k]
            .moved_at
            .or_else(|| poses[k].times.first().copied())
            .unwrap_or(self.clock);
        Ok((poses[k].reached.unwrap_or(target), 0.0))
    }

    fn sample(&mut self) -> Result<(Observation, f64), ReplayStop> {
        let obs = &self.rec.poses[self.current].observations;
        let o = obs.get(self.cursor).ok_or(ReplayStop::OutOfSamples {
            pose: self.current,
            have: obs.len(),
        })?;
        self.clock = self.rec.poses[self.current]
            .times
            .get(self.cursor)
            .copied()
            .unwrap_or(self.clock);
        self.cursor += 1;
        Ok((*o, 0.0))
    }

    fn clock(&self) -> Option<f64> {
        Some(self.clock)
    }
}

/// Feeds the recording through `method`'s procedure (see the module docs).
pub fn rerun(
    rec: &Recording,
    method: Method,
    samples_per_pose: usize,
    on_event: impl FnMut(&Event),
) -> Rerun {
    let mut calibration = Calibration::new(method, rec.config(samples_per_pose));
    let mut used = vec![false; rec.poses.len()];
    used[0] = true;
    let mut robot = Replayed {
        rec,
        method,
        used,
        current: 0,
        cursor: 0,
        clock: rec.poses[0].times.first().copied().unwrap_or(0.0),
    };
    let driven = drive(&mut calibration, &mut robot, on_event);
    Rerun {
        report: driven.report,
        stopped_early: driven.stopped.map(|why| why.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unknown_format_version_is_refused_with_its_line() {
        let text = "{\"t\":0,\"kind\":\"end\",\"reason\":\"x\"}\n{\"version\":9,\"t\":1,\"kind\":\"teleport\"}\n";
        let e = Recording::parse(text).unwrap_err();
        assert!(
            matches!(e, ReplayError::Version { line: 2, found: 9 }),
            "{e}"
        );
        let said = e.to_string();
        assert!(
            said.contains("line 2") && said.contains("version 9"),
            "{said}"
        );
        let e = Recording::parse("{\"t\":0,\"kind\":\"teleport\"}").unwrap_err();
        assert!(matches!(e, ReplayError::BadLine { line: 1, .. }), "{e}");
        assert!(matches!(
            Recording::parse("{\"t\":0,\"kind\":\"end\",\"reason\":\"x\"}"),
            Err(ReplayError::NoStart)
        ));
    }

    use headcal_core::experiment::servo::{Driving, ServoCase, case_config, case_head};
    use headcal_core::protocol::ClientMessage;
    use headcal_core::servo::{ServoDriver, ServoHead, ServoPreset};
    use headcal_hub::record::RecordLine;

    /// The servo head behind a recorder: every move and sample written as the bridge's
    /// recorder writes them.
    struct Recorded<'a> {
        inner: ServoDriver<'a>,
        lines: Vec<RecordLine>,
        t: f64,
    }

    impl Recorded<'_> {
        fn line(&mut self, event: RecordEvent) {
            self.lines.push(RecordLine {
                version: RECORDING_VERSION,
                t: self.t,
                event,
            });
        }
    }

    impl VirtualRobot for Recorded<'_> {
        type Error = headcal_core::timed_head::TimedHeadError;
        fn move_to(&mut self, target: Joints) -> Result<(Joints, f64), Self::Error> {
            let id = self.lines.len() as u64;
            self.line(RecordEvent::Command {
                message: ClientMessage::Move { id, target },
            });
            let (encoders, dt) = self.inner.move_to(target)?;
            self.t += dt;
            self.line(RecordEvent::MoveDone {
                id,
                encoders,
                reached: true,
            });
            Ok((encoders, dt))
        }
        fn sample(&mut self) -> Result<(Observation, f64), Self::Error> {
            let (obs, dt) = self.inner.sample()?;
            self.t += dt;
            self.line(RecordEvent::Samples {
                id: self.lines.len() as u64,
                samples: vec![obs],
                times: vec![self.t],
                mean: obs.imu,
                spread: 0.0,
            });
            Ok((obs, dt))
        }
    }

    /// The soft servo's robot as a bridge describes it (the realistic iCub, a BNO055).
    fn soft_robot() -> RobotDescription {
        let c = case_config(Method::Designed, true, Driving::Gate);
        RobotDescription {
            name: "soft servo".into(),
            link: "test".into(),
            head: c.head,
            limits: c.limits,
            speed_limit: c.timing.speed,
            imu: c.imu,
            imu_rate_hz: c.timing.sample_rate_hz,
            encoder_resolution: headcal_core::servo::ENCODER_TICK,
            noise: c.noise,
            joint_names: Joints::NAMES.map(String::from),
            max_offset: 10f64.to_radians(),
            target_sigma: None,
        }
    }

    /// A run on the soft servo with the stillness gate on, recorded; returns the recording's
    /// text and the live report.
    fn recorded_soft_run(with_report: bool) -> (String, CalibrationReport) {
        let robot = soft_robot();
        let config = MethodConfig::for_robot(&robot, 10);
        assert!(
            config.stillness.enabled,
            "a robot's runs wait for stillness"
        );
        let case = ServoCase {
            servo: ServoPreset::Soft,
            sources: false,
        };
        let mut head = ServoHead::new(
            case_head(case, 3),
            ServoPreset::Soft.params(),
            robot.imu_rate_hz,
        );
        let mut robot_io = Recorded {
            inner: ServoDriver::new(&mut head, robot.speed_limit, 0.0),
            lines: Vec::new(),
            t: 0.0,
        };
        robot_io.line(RecordEvent::Start {
            session: "s1".into(),
            client: "test".into(),
            protocol: 1,
            robot: robot.clone(),
            zero: Joints::ZERO,
        });
        let mut calibration = Calibration::new(Method::Designed, config);
        let driven = drive(&mut calibration, &mut robot_io, |_| {});
        assert!(driven.stopped.is_none(), "{:?}", driven.stopped);
        let report = driven.report;
        if with_report {
            robot_io.line(RecordEvent::Command {
                message: ClientMessage::Report {
                    id: 99,
                    report: Box::new(report.clone()),
                },
            });
        }
        let text: String = robot_io
            .lines
            .iter()
            .map(|l| serde_json::to_string(l).unwrap() + "\n")
            .collect();
        (text, report)
    }

    #[test]
    fn a_recording_with_the_stillness_gates_wait_replays_to_the_same_estimate() {
        let (text, live) = recorded_soft_run(true);
        assert!(
            live.wait_seconds() > 0.5,
            "the soft servo makes the gate wait: {} s",
            live.wait_seconds()
        );
        let rec = Recording::parse(&text).unwrap();
        assert_eq!(rec.poses.len(), live.poses.len());
        // The recording holds more samples than were averaged: the gate's wait.
        let recorded: usize = rec.poses.iter().map(|p| p.observations.len()).sum();
        let averaged: usize = live.poses.iter().map(|p| p.samples).sum();
        assert!(recorded > averaged, "{recorded} vs {averaged}");
        // Each pose is what the run averaged there, to rounding.
        let replayed = rec.measurements();
        for (r, l) in replayed.iter().zip(&live.poses) {
            assert_eq!(r.samples, l.samples);
            for i in 0..3 {
                assert!((r.up[i] - l.up[i]).abs() < 1e-12, "{r:?} vs {l:?}");
            }
        }
        // The same estimator on the run's own poses and on the replayed ones.
        let config = rec.config(1);
        let want = config.model_estimate(&live.poses, None).unwrap();
        let got = estimate(&rec).unwrap().estimate;
        let sigma = want.sigma.max_abs();
        assert!(
            (got.offsets - want.offsets).max_abs() <= 1e-6 * sigma,
            "{:?} vs {:?}",
            got.offsets,
            want.offsets
        );
        // Grouping every recorded sample into its pose (the gate's wait included) would
        // not: the test can tell.
        let mut all = rec.clone();
        for p in &mut all.poses {
            p.averaged = Some(p.observations.len());
        }
        let wrong = estimate(&all).unwrap().estimate;
        assert!(
            (wrong.offsets - want.offsets).max_abs() > 1e-3 * sigma,
            "the wait's samples change the estimate: {:?} vs {:?}",
            wrong.offsets,
            want.offsets
        );
        // The method's own procedure fed with the recording: the gate runs again on the
        // same samples and the run ends where the recorded one did.
        let again = rerun(&rec, Method::Designed, 10, |_| {});
        assert!(again.stopped_early.is_none(), "{:?}", again.stopped_early);
        assert_eq!(again.report.offsets, live.offsets);
    }

    #[test]
    fn without_a_report_the_gate_run_again_leaves_its_wait_out() {
        let (text, live) = recorded_soft_run(false);
        let rec = Recording::parse(&text).unwrap();
        assert!(rec.poses.iter().all(|p| p.averaged.is_none()));
        let config = rec.config(1);
        let window = (config.stillness.window_s * config.timing.sample_rate_hz).round() as usize;
        let mut waited = 0;
        // Without the report the chain check's poses are not told apart: the method's are
        // the last ones.
        let skip = rec.poses.len() - live.poses.len();
        for (k, (p, l)) in rec.poses[skip..].iter().zip(&live.poses).enumerate() {
            let used = p.used(&config);
            // The samples averaged are the last of those found still.
            assert!(
                used.len() >= l.samples,
                "pose {k}: {} < {}",
                used.len(),
                l.samples
            );
            let taken: Vec<Observation> = p
                .observations
                .iter()
                .filter(|o| config.check_observation(o).is_ok())
                .copied()
                .collect();
            assert_eq!(
                used[used.len() - l.samples..],
                taken[taken.len() - l.samples..],
                "pose {k}"
            );
            // Where the gate waited longer than one window, that wait is left out.
            if taken.len() > l.samples + window {
                waited += 1;
                assert!(
                    used.len() < taken.len(),
                    "pose {k}: the wait's {} samples kept",
                    taken.len() - l.samples
                );
            }
        }
        assert!(waited > 0, "the soft servo made the gate wait at some pose");
    }
}
