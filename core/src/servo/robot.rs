//! A calibration driven against the servo-level head on virtual time, as a robot's driver
//! does it: a move is commanded at the configured speed, the driver waits for the board's
//! "done" (the reference's end) and then `settle_s` more, and hands the encoders read then
//! to the procedure; samples come at the IMU's rate, each with the gyroscope's.

use super::ServoHead;
use crate::procedure::{VirtualRobot, drive};
use crate::timed_head::TimedHeadError;
use crate::{Calibration, CalibrationReport, Event, Joints, Observation};

/// The servo head behind [`VirtualRobot`]: moves at `speed`, `settle_s` waited after "done".
#[derive(Debug)]
pub struct ServoDriver<'a> {
    head: &'a mut ServoHead,
    speed: Joints,
    settle_s: f64,
    gyro: Option<[f64; 3]>,
}

impl<'a> ServoDriver<'a> {
    /// Drives `head` at `speed` (rad/s per joint), waiting `settle_s` after each "done".
    pub fn new(head: &'a mut ServoHead, speed: Joints, settle_s: f64) -> Self {
        ServoDriver {
            head,
            speed,
            settle_s: settle_s.max(0.0),
            gyro: None,
        }
    }

    fn wait_until(&mut self, t: f64) -> Result<(), TimedHeadError> {
        self.head.advance(t)?;
        self.head.take_imu();
        self.head.take_gyro();
        Ok(())
    }
}

impl VirtualRobot for ServoDriver<'_> {
    type Error = TimedHeadError;

    fn move_to(&mut self, target: Joints) -> Result<(Joints, f64), Self::Error> {
        let start = self.head.now();
        match self.head.start_move(target, self.speed) {
            // A refused target leaves the head where it is (the procedure then sees it).
            Ok(()) | Err(TimedHeadError::Limit(_)) => {}
            Err(e) => return Err(e),
        }
        let done = self.head.done_at().max(start);
        self.wait_until(done + self.settle_s)?;
        Ok((self.head.encoders(), self.head.now() - start))
    }

    fn sample(&mut self) -> Result<(Observation, f64), Self::Error> {
        let start = self.head.now();
        loop {
            let t = self.head.next_event();
            self.head.advance(t)?;
            let gyro = self.head.take_gyro();
            if let Some((_, obs)) = self.head.take_imu().pop() {
                self.gyro = gyro.last().map(|g| g.1);
                return Ok((obs, self.head.now() - start));
            }
        }
    }

    fn gyro(&mut self) -> Option<[f64; 3]> {
        self.gyro.take()
    }
}

/// Drives `calibration` against `head` on virtual time until it finishes (moves at `speed`,
/// `settle_s` after each "done"), calling `on_event` for every event. Returns the final
/// report.
pub fn run_with(
    calibration: &mut Calibration,
    head: &mut ServoHead,
    speed: Joints,
    settle_s: f64,
    on_event: impl FnMut(&Event),
) -> CalibrationReport {
    drive(
        calibration,
        &mut ServoDriver::new(head, speed, settle_s),
        on_event,
    )
    .report
}
