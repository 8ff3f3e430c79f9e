//! Replaying a session recording (`headcal replay`). Two honest ways to re-run an estimator
//! on recorded data, never inventing a measurement:
//!
//! - [`estimate`]: the model-based estimator (Levenberg-Marquardt, with the Cramér-Rao bound)
//!   on every pose the session measured, whatever method chose those poses.
//! - [`rerun`]: a method's own procedure (the core's [`Calibration`]) fed with the recorded
//!   observations. Where it asks for a pose, the recording must hold one within
//!   [`POSE_MATCH`] of it, each used at most once; where it does not, the replay stops there
//!   and says so. The method that made the recording replays in full; another method follows
//!   only as far as it asks for poses the recording visited.

use headcal_core::estimate::cramer_rao_bound;
use headcal_core::imu::PoseAccumulator;
use headcal_core::protocol::RobotDescription;
use headcal_core::{
    Calibration, CalibrationReport, Command, Estimate, Event, Joints, Method, MethodConfig,
    Observation, PoseMeasurement,
};
use serde::Deserialize;
use serde::Serialize;

/// How close (radians, per joint) a recorded pose must be to a method's target to stand in
/// for it: the bridge's own "reached" tolerance.
pub const POSE_MATCH: f64 = 0.01;

/// Why a recording cannot be replayed. All describe the file.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("line {line}: {message}")]
    BadLine { line: usize, message: String },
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
}

#[derive(Deserialize)]
struct Line {
    kind: String,
    #[serde(default)]
    robot: Option<RobotDescription>,
    #[serde(default)]
    session: Option<String>,
    #[serde(default)]
    samples: Option<Vec<Observation>>,
    #[serde(default)]
    encoders: Option<Joints>,
    #[serde(default)]
    message: Option<serde_json::Value>,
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
            let line: Line = serde_json::from_str(raw).map_err(|e| ReplayError::BadLine {
                line: i + 1,
                message: e.to_string(),
            })?;
            match line.kind.as_str() {
                "start" => {
                    robot = line.robot;
                    session = line.session.unwrap_or_default();
                }
                "samples" => {
                    if let (Some(s), Some(last)) = (line.samples, poses.last_mut()) {
                        last.observations.extend(s);
                    }
                }
                "move_done" => poses.push(RecordedPose {
                    reached: line.encoders,
                    observations: Vec::new(),
                }),
                "zero_applied" => {
                    truncated_at_zero = true;
                    break;
                }
                "command" => {
                    if let Some(m) = line.message
                        && m.get("type").and_then(|t| t.as_str()) == Some("report")
                        && let Some(r) = m.get("report")
                    {
                        report = serde_json::from_value(r.clone()).ok();
                    }
                }
                _ => {}
            }
        }
        let robot = robot.ok_or(ReplayError::NoStart)?;
        poses.retain(|p| !p.observations.is_empty());
        if poses.is_empty() {
            return Err(ReplayError::NoSamples);
        }
        Ok(Recording {
            robot,
            session,
            poses,
            report,
            truncated_at_zero,
        })
    }

    /// The method configuration for the recorded robot.
    pub fn config(&self, samples_per_pose: usize) -> MethodConfig {
        crate::client::method_config(&self.robot, samples_per_pose)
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

/// Feeds the recording through `method`'s procedure (see the module docs).
pub fn rerun(
    rec: &Recording,
    method: Method,
    samples_per_pose: usize,
    mut on_event: impl FnMut(&Event),
) -> Rerun {
    let mut calibration = Calibration::new(method, rec.config(samples_per_pose));
    let mut used = vec![false; rec.poses.len()];
    let mut current = 0usize;
    used[0] = true;
    let mut cursor = 0usize; // next observation at the current pose
    let mut now = 0.0;
    let mut stopped_early = None;
    loop {
        while let Some(e) = calibration.poll_event() {
            on_event(&e);
        }
        if calibration.is_finished() {
            break;
        }
        let Some(command) = calibration.poll_command() else {
            calibration.abort();
            continue;
        };
        match command {
            Command::Sample { count } => {
                let obs = &rec.poses[current].observations;
                let mut taken = 0;
                while taken < count && !calibration.is_finished() {
                    let Some(o) = obs.get(cursor) else {
                        stopped_early = Some(format!(
                            "pose {current} of the recording has {} samples; the method wanted more",
                            obs.len()
                        ));
                        calibration.abort();
                        break;
                    };
                    cursor += 1;
                    now += 0.01;
                    if calibration.handle_observation(now, *o).is_ok() {
                        taken += 1;
                    }
                }
            }
            Command::MoveTo { target } => {
                let found = (0..rec.poses.len()).find(|&k| {
                    !used[k]
                        && rec.poses[k]
                            .reached
                            .or_else(|| rec.poses[k].observations.first().map(|o| o.encoders))
                            .is_some_and(|e| (e - target).max_abs() <= POSE_MATCH)
                });
                match found {
                    Some(k) => {
                        used[k] = true;
                        current = k;
                        cursor = 0;
                        now += 1.0;
                        let reached = rec.poses[k].reached.unwrap_or(target);
                        let _ = calibration.handle_motion_done(now, reached);
                    }
                    None => {
                        stopped_early = Some(format!(
                            "{method} asks for the pose ({target:.4}) rad, which the recording never visited"
                        ));
                        calibration.abort();
                    }
                }
            }
            Command::Stop => {}
        }
    }
    while let Some(e) = calibration.poll_event() {
        on_event(&e);
    }
    let report = calibration
        .report()
        .cloned()
        .expect("a finished calibration has a report");
    Rerun {
        report,
        stopped_early,
    }
}
