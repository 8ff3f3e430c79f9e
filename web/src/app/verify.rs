//! After the calibration: move to the estimated zero, wait for the head to be still, check
//! the IMU reads there what the fitted model predicts at the encoders reached (the core's
//! own final check), and only then apply the zero on the robot.

use super::{App, AppError, Level, VERIFY_SAMPLES, VERIFY_SETTLE_S, Verify, VerifyResult};
use crate::robot::RobotRequest;
use headcal_core::Observation;
use headcal_core::imu::PoseAccumulator;
use headcal_core::methods::{PlanEstimate, final_check};

impl App {
    /// Why Verify may not start now, if it may not: a trusted result of this session and
    /// zero, nothing under way, and the checks a start needs.
    pub fn verify_blocked(&self, now: f64) -> Option<String> {
        let Some(report) = self.report.as_ref() else {
            return Some("run a calibration first".into());
        };
        if report.zero_pose.is_none() {
            return Some("the calibration gave no estimate".into());
        }
        if !report.verdict.is_success() {
            return Some("the calibration did not converge".into());
        }
        if let Some(why) = self.result_blocked() {
            return Some(why);
        }
        if self.is_busy() {
            return Some("busy".into());
        }
        // Not the stillness a run needs before it starts: a servo head creeps for seconds
        // after a run, and Verify waits for it at the zero pose before it samples.
        if let Some(why) = self.control_blocked() {
            return Some(why);
        }
        let imu = self.imu_status(now);
        if !imu.live {
            return Some("the IMU stream is not live".into());
        }
        self.confirmations_missing()
    }

    /// At the zero pose, each frame: sample once the head is still, or give up after
    /// [`VERIFY_SETTLE_S`] saying why it is not still.
    pub(super) fn verify_settle(&mut self, now: f64) {
        let Some(Verify::Settling { since }) = self.verify else {
            return;
        };
        let status = self.imu_status(now);
        if status.still {
            self.verify = Some(Verify::Sampling {
                count: VERIFY_SAMPLES,
            });
            self.outbox.push_back(RobotRequest::Sample {
                count: VERIFY_SAMPLES,
            });
        } else if now - since > VERIFY_SETTLE_S {
            self.verify = None;
            let why = status
                .why_not_still()
                .unwrap_or_else(|| "it did not settle".into());
            self.say(
                now,
                Level::Error,
                format!(
                    "verify not done: the head was not still {VERIFY_SETTLE_S:.0} s after reaching the zero pose ({why}); check the head, then press Verify again"
                ),
            );
        }
    }

    /// Moves to the estimated zero pose and samples there: upright, at the noise floor?
    pub fn start_verify(&mut self, now: f64) -> Result<(), AppError> {
        let target = self
            .report
            .as_ref()
            .and_then(|r| r.zero_pose)
            .ok_or(AppError::NoEstimate)?;
        if let Some(why) = self.verify_blocked(now) {
            return Err(AppError::Blocked(why));
        }
        if let Err(e) = self.config.limits.check(target) {
            let e = AppError::from(e);
            self.say(now, Level::Error, e.to_string());
            return Err(e);
        }
        self.verify = Some(Verify::Moving { target });
        self.outbox.push_back(RobotRequest::Move { target });
        self.say(
            now,
            Level::Info,
            "verifying: moving to the estimated zero pose",
        );
        Ok(())
    }

    /// Why Apply zero may not be pressed now, if it may not.
    pub fn apply_blocked(&self) -> Option<String> {
        if self.applied.is_some() {
            return Some("already applied".into());
        }
        if let Some(why) = self.result_blocked() {
            return Some(why);
        }
        if let Some(r) = self.report.as_ref()
            && r.offsets.is_some()
            && r.applicable_offsets().is_none()
        {
            return Some(format!(
                "nothing to apply: {}",
                r.undetermined_words().unwrap_or_default()
            ));
        }
        if !matches!(
            self.verify,
            Some(Verify::Done(VerifyResult { pass: true, .. }))
        ) {
            return Some("verify first".into());
        }
        if self.is_busy() {
            return Some("busy".into());
        }
        self.control_blocked()
    }

    /// Applies the verified result's zero on the robot. The robot takes an absolute zero:
    /// the result's offsets on top of the zero it was computed in. A joint the data cannot
    /// determine keeps the zero it had (tilt and swing alone, when pan is undetermined).
    pub fn apply_zero(&mut self, now: f64) -> Result<(), AppError> {
        if let Some(why) = self.apply_blocked() {
            return Err(AppError::Blocked(why));
        }
        let report = self.report.as_ref().ok_or(AppError::NoEstimate)?;
        let offsets = report.applicable_offsets().ok_or(AppError::NoEstimate)?;
        let (level, said) = match report.undetermined_words() {
            Some(why) => (
                Level::Warn,
                format!(
                    "applying the zero of the determined joints only ({why}: its zero stays as it is)"
                ),
            ),
            None => (Level::Info, "applying the zero on the robot".into()),
        };
        let base = self.origin.as_ref().map_or(self.robot_zero, |o| o.zero);
        self.outbox.push_back(RobotRequest::ApplyZero {
            offsets: base + offsets,
        });
        self.say(now, level, said);
        Ok(())
    }

    /// The check on the samples taken at the zero pose: the core's final check (the one the
    /// methods end with) of this session's estimate, the extended model's when it has one,
    /// at the mean encoders the head reached.
    pub(super) fn verify_result(&self, samples: &[Observation]) -> VerifyResult {
        let (config, estimate) = match self.calibration.as_ref() {
            Some(c) => (c.config().clone(), c.estimate().cloned()),
            None => (self.config.clone(), None),
        };
        // A report without its run's estimate (none today) is checked on its offsets.
        let estimate = estimate.or_else(|| {
            let r = self.report.as_ref()?;
            Some(PlanEstimate {
                offsets: r.offsets?,
                sigma: r.sigma,
                psi: r.psi,
                extended: None,
                undetermined: Vec::new(),
                fit: None,
            })
        });
        let mut acc = PoseAccumulator::new(config.imu);
        for (i, s) in samples.iter().enumerate() {
            acc.push(s.encoders, &s.imu, i as f64);
        }
        let Some(at) = acc.finish() else {
            return VerifyResult {
                residual: f64::NAN,
                floor: 0.0,
                off_zero_deg: f64::NAN,
                extended: false,
                samples: 0,
                pass: false,
            };
        };
        let check = final_check(&config, &at, estimate.as_ref());
        VerifyResult {
            residual: check.residual,
            floor: check.threshold,
            off_zero_deg: check.off_zero_deg,
            extended: check.extended,
            samples: samples.len(),
            pass: check.passed(),
        }
    }
}
