//! After the calibration: move to the estimated zero, check the head reads upright at the
//! noise floor, and only then apply the zero on the robot.

use super::{App, AppError, Level, Verify, VerifyResult};
use crate::robot::RobotRequest;
use headcal_core::Observation;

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
        self.motion_blocked(now)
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

    pub(super) fn verify_result(&self, samples: &[Observation]) -> VerifyResult {
        let n = samples.len().max(1);
        let mut up = nalgebra::Vector3::zeros();
        for s in samples {
            up += s.imu.up();
        }
        up /= n as f64;
        let head = self.config.head;
        let res = head.upright_residual(&up);
        let residual = res[0].hypot(res[1]);
        let r33 = up.z / up.norm().max(1e-12);
        // The core's own check (3.5 sigma of the residual, the estimate's uncertainty
        // included): a correct calibration fails it about once in 500.
        let noise = (self.config.noise.entry_variance(self.config.imu) / n as f64).sqrt();
        let sigma = self.report.as_ref().and_then(|r| r.sigma);
        let floor = headcal_core::methods::upright_threshold(noise, sigma);
        VerifyResult {
            r33,
            residual,
            floor,
            samples: samples.len(),
            pass: residual <= floor && r33 > 0.99,
        }
    }
}
