//! The eyes' calibration as a sans-IO state machine (issue 21): visit each designed pose,
//! wait for the head to be still, take one frame per eye begun after it settled, keep the
//! board's corners, then fit. Time is an argument; images and moves are the driver's.
//!
//! A frame where the board is not found is tried again (up to [`EyesRun::tries`] frames a
//! camera); then that view is lost and said so, and the fit runs on what was seen.

use super::chain::{Eye, HeadAngles};
use super::estimate::{
    EyesError, EyesEstimate, EyesOptions, EyesPrior, estimate_eyes_self_weighted,
};
use super::model::{Rig, View};
use nalgebra::Vector2;

/// What the driver does next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EyesCommand {
    /// Move the head (neck and eyes, encoders in rad) to this pose; then call
    /// [`EyesRun::arrived`].
    Move(HeadAngles),
    /// Hand a frame of this eye begun at or after `after` (caller's clock) to
    /// [`EyesRun::frame`].
    Grab {
        /// The camera.
        eye: Eye,
        /// The earliest time the frame may have been begun.
        after: f64,
    },
    /// Every pose was visited: call [`EyesRun::finish`].
    Finish,
}

/// The eyes' run over `poses`.
#[derive(Clone, Debug, PartialEq)]
pub struct EyesRun {
    poses: Vec<HeadAngles>,
    index: usize,
    eye: Eye,
    arrived_at: Option<f64>,
    tries_left: usize,
    /// Frames a camera may take to show the board at one pose.
    pub tries: usize,
    /// How long the head is left still before a frame counts, s.
    pub settle_s: f64,
    views: Vec<View>,
    lost: Vec<String>,
}

impl EyesRun {
    /// A run over `poses` (encoders, rad).
    pub fn new(poses: Vec<HeadAngles>) -> Self {
        EyesRun {
            poses,
            index: 0,
            eye: Eye::Left,
            arrived_at: None,
            tries_left: 3,
            tries: 3,
            settle_s: 0.2,
            views: Vec::new(),
            lost: Vec::new(),
        }
    }

    /// What to do now.
    pub fn next(&self) -> EyesCommand {
        match (self.poses.get(self.index), self.arrived_at) {
            (None, _) => EyesCommand::Finish,
            (Some(q), None) => EyesCommand::Move(*q),
            (Some(_), Some(at)) => EyesCommand::Grab {
                eye: self.eye,
                after: at + self.settle_s,
            },
        }
    }

    /// The head reached the current pose and is still, at `now`.
    pub fn arrived(&mut self, now: f64) {
        if self.index < self.poses.len() && self.arrived_at.is_none() {
            self.arrived_at = Some(now);
            self.tries_left = self.tries.max(1);
            self.eye = Eye::Left;
        }
    }

    /// The asked frame's board corners at encoders `encoders` (as read with the frame),
    /// or why the board was not found in it.
    pub fn frame(&mut self, encoders: HeadAngles, corners: Result<Vec<Vector2<f64>>, String>) {
        let EyesCommand::Grab { eye, .. } = self.next() else {
            return;
        };
        match corners {
            Ok(corners) => {
                self.views.push(View {
                    encoders,
                    eye,
                    corners,
                });
                self.next_camera();
            }
            Err(why) => {
                self.tries_left = self.tries_left.saturating_sub(1);
                if self.tries_left == 0 {
                    self.lost.push(format!(
                        "pose {} ({:?} eye): the board was not found in {} frames ({why})",
                        self.index + 1,
                        eye,
                        self.tries
                    ));
                    self.next_camera();
                }
            }
        }
    }

    fn next_camera(&mut self) {
        self.tries_left = self.tries.max(1);
        if self.eye == Eye::Left {
            self.eye = Eye::Right;
        } else {
            self.eye = Eye::Left;
            self.index += 1;
            self.arrived_at = None;
        }
    }

    /// The poses to visit.
    pub fn poses(&self) -> &[HeadAngles] {
        &self.poses
    }

    /// The views kept so far.
    pub fn views(&self) -> &[View] {
        &self.views
    }

    /// The views lost, in words.
    pub fn lost(&self) -> &[String] {
        &self.lost
    }

    /// The fit over the views kept, and the corners' noise its residuals say.
    pub fn finish(
        &self,
        rig: &Rig,
        prior: &EyesPrior,
        options: &EyesOptions,
    ) -> Result<(EyesEstimate, f64), EyesError> {
        estimate_eyes_self_weighted(rig, &self.views, prior, options)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_pose_is_moved_to_then_both_eyes_grabbed_after_settling_and_a_miss_is_retried() {
        let q = |t: f64| HeadAngles {
            tilt: t,
            ..HeadAngles::default()
        };
        let mut run = EyesRun::new(vec![q(0.1), q(0.2)]);
        assert_eq!(run.next(), EyesCommand::Move(q(0.1)));
        run.arrived(5.0);
        assert_eq!(
            run.next(),
            EyesCommand::Grab {
                eye: Eye::Left,
                after: 5.2
            }
        );
        run.frame(q(0.1), Err("no board".into()));
        assert!(matches!(
            run.next(),
            EyesCommand::Grab { eye: Eye::Left, .. }
        ));
        run.frame(q(0.1), Ok(vec![Vector2::zeros()]));
        assert!(matches!(
            run.next(),
            EyesCommand::Grab {
                eye: Eye::Right,
                ..
            }
        ));
        for _ in 0..3 {
            run.frame(q(0.1), Err("no board".into()));
        }
        assert_eq!(run.next(), EyesCommand::Move(q(0.2)));
        assert_eq!(run.lost().len(), 1);
        assert!(
            run.lost()[0].contains("pose 1 (Right eye)"),
            "{:?}",
            run.lost()
        );
        run.arrived(9.0);
        run.frame(q(0.2), Ok(vec![]));
        run.frame(q(0.2), Ok(vec![]));
        assert_eq!(run.next(), EyesCommand::Finish);
        assert_eq!(run.views().len(), 3);
    }
}
