//! Replaying a session recording (`headcal replay`). Two honest ways to re-run an estimator
//! on recorded data, never inventing a measurement:
//!
//! - [`estimate`]: the model-based estimator (Levenberg-Marquardt, with the Cramér-Rao bound)
//!   on every pose the session measured, whatever method chose those poses (but the chain
//!   check's: the replay starts where the method did).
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
    pub observations: Vec<Observation>,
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
            observations: Vec::new(),
        }];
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
                RecordEvent::Samples { samples, .. } => {
                    if let Some(last) = poses.last_mut() {
                        last.observations.extend(samples);
                    }
                }
                RecordEvent::MoveDone { encoders, .. } => poses.push(RecordedPose {
                    reached: Some(encoders),
                    observations: Vec::new(),
                }),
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

    /// Every pose's samples averaged, as the estimators consume them.
    pub fn measurements(&self) -> Vec<PoseMeasurement> {
        self.poses
            .iter()
            .filter_map(|p| {
                let first = p.observations.first()?;
                let mut acc = PoseAccumulator::new(first.imu.kind());
                for (k, o) in p.observations.iter().enumerate() {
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
/// used once), a sample is the next recorded observation there.
struct Replayed<'a> {
    rec: &'a Recording,
    method: Method,
    used: Vec<bool>,
    current: usize,
    /// Next observation at the current pose.
    cursor: usize,
}

impl VirtualRobot for Replayed<'_> {
    type Error = ReplayStop;

    fn move_to(&mut self, target: Joints) -> Result<(Joints, f64), ReplayStop> {
        let poses = &self.rec.poses;
        let found = (0..poses.len()).find(|&k| {
            !self.used[k]
                && poses[k]
                    .reached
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
        Ok((poses[k].reached.unwrap_or(target), 1.0))
    }

    fn sample(&mut self) -> Result<(Observation, f64), ReplayStop> {
        let obs = &self.rec.poses[self.current].observations;
        let o = obs.get(self.cursor).ok_or(ReplayStop::OutOfSamples {
            pose: self.current,
            have: obs.len(),
        })?;
        self.cursor += 1;
        Ok((*o, 0.01))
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
}
