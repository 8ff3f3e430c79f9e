//! The chain check: before the first probe pose, small moves of each joint and the IMU's
//! response verify that the configured chain describes the head (each joint's sign and its
//! axis in the IMU frame, and the IMU's mount), so that a wrong model stops the run before
//! any large move.
//!
//! What it measures is the change of gravity's direction in the IMU frame (row 3 of `GRS`,
//! or the normalised accelerometer) between two poses at rest, against what the model
//! predicts for the same encoder change with the offsets at zero (they are unknown, up to
//! [`ChainCheckConfig::max_offset`]; the thresholds allow for them):
//!
//! 1. at the start pose, the up direction itself: a mount or a base that is wrong by more
//!    than the offsets can explain stops the check before anything moves;
//! 2. tilt and swing by [`ChainCheckConfig::step`] each (a few degrees, inside the limits,
//!    away from the nearer limit): the response must point the model's way (within 60
//!    degrees), not the other way (a reversed sign) nor elsewhere (a wrong axis or mount);
//! 3. pan: about a vertical axis, pan moves no gravity when the head is upright, so the
//!    check first tilts by [`ChainCheckConfig::pan_tilt`] (the tilt joint's sign is known
//!    by then), then pans by [`ChainCheckConfig::pan_step`] and compares as above. It is
//!    skipped (and said so) when tilt or swing failed, so a wrong chain never sees the
//!    larger tilt.
//!
//! Each pose averages enough samples for the response to stand [`ChainCheckConfig::z`]
//! standard deviations of the noise model above the noise (and at least the method's
//! samples per pose). The check does not read a gyroscope: the observations carry none.

mod types;

pub use types::{ChainCheckConfig, ChainCheckReport, Finding, JointFinding};

use crate::kinematics::JointAxis;
use crate::{HeadModel, ImuKind, JointLimits, Joints, NoiseModel, PoseMeasurement};
use nalgebra::{Matrix3x2, Vector3};

/// What the check wants next.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum CheckStep {
    /// Move there, then take this many samples. The move probes `joint` by `step`
    /// (radians) from the pose it is measured against (the start, or the tilted pose for
    /// pan), whatever else changes on the way back there: that is what is said.
    MoveTo {
        target: Joints,
        samples: usize,
        joint: usize,
        step: f64,
    },
    /// Finished.
    Done(ChainCheckReport),
}

/// Where the check is.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Stage {
    /// Waiting for the start pose.
    Start,
    /// Waiting for the pose after the small move of joint 0 or 1.
    Probe(usize),
    /// Waiting for the tilted pose before the pan move (the tilts still to try after it).
    Tilted,
    /// Waiting for the panned pose.
    Panned,
    Done,
}

/// The check's progress: one pose in, one step out.
#[derive(Clone, Debug)]
pub(crate) struct ChainCheck {
    config: ChainCheckConfig,
    head: HeadModel,
    limits: JointLimits,
    /// Standard deviation of one entry of one sample's up direction.
    sigma: f64,
    min_samples: usize,
    stage: Stage,
    start: Option<PoseMeasurement>,
    /// Where the moves are planned from: the start's encoders clamped into the limits (a
    /// head may rest a hair past one); the responses are judged at the encoders measured.
    base: Joints,
    tilted: Option<PoseMeasurement>,
    /// The tilt and swing steps (0: no room), then the pan stage's tilt and pan.
    small: [f64; 2],
    /// Tilts for the pan stage not tried yet, best first.
    pan_tilts: Vec<f64>,
    /// Tilt and swing offsets that explain the up direction at the start (pan at zero):
    /// the model's responses are predicted there.
    guess: Joints,
    pan: (f64, f64),
    findings: Vec<JointFinding>,
    not_checked: Vec<String>,
    start_angle_deg: f64,
    moves: usize,
    samples: usize,
}

/// A step of `size` from `from` on joint `j` that stays inside `limits`: the positive way
/// when there is room, else the negative, else shrunk to the larger room; `None` when
/// there is under half a degree.
fn step_within(limits: &JointLimits, from: Joints, j: usize, size: f64) -> Option<f64> {
    let up = limits.max.get(j) - from.get(j);
    let down = from.get(j) - limits.min.get(j);
    let s = if up >= size {
        size
    } else if down >= size {
        -size
    } else if up >= down {
        up
    } else {
        -down
    };
    (s.abs() >= 0.5f64.to_radians()).then_some(s)
}

fn along(j: usize, v: f64) -> Joints {
    let mut a = [0.0; 3];
    a[j] = v;
    Joints::from_array(a)
}

fn signed_degrees(x: f64) -> String {
    format!("{:+.1}°", x.to_degrees())
}

fn array(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl ChainCheck {
    pub fn new(
        config: &ChainCheckConfig,
        head: HeadModel,
        limits: JointLimits,
        imu: ImuKind,
        noise: &NoiseModel,
        samples_per_pose: usize,
    ) -> Self {
        ChainCheck {
            config: config.clone(),
            head,
            limits,
            sigma: noise.entry_variance(imu).max(0.0).sqrt(),
            min_samples: samples_per_pose.max(1),
            stage: Stage::Start,
            start: None,
            base: Joints::ZERO,
            tilted: None,
            small: [0.0; 2],
            pan_tilts: Vec::new(),
            guess: Joints::ZERO,
            pan: (0.0, 0.0),
            findings: Vec::new(),
            not_checked: Vec::new(),
            start_angle_deg: 0.0,
            moves: 0,
            samples: 0,
        }
    }

    /// Samples per pose for a response of `magnitude` to stand `z` sigma above the noise
    /// of the difference of two poses.
    fn samples_for(&self, magnitude: f64) -> usize {
        if self.sigma == 0.0 {
            return self.min_samples;
        }
        let k = 2.0 * (self.config.z * self.sigma / magnitude.max(1e-6)).powi(2);
        let most = self.config.max_samples.max(self.min_samples);
        (k.ceil().min(most as f64) as usize).clamp(self.min_samples, most)
    }

    /// Samples to take at the start pose: enough for the smaller of the tilt and swing
    /// responses the model expects there from zero.
    pub fn first_samples(&self) -> usize {
        let step = self.config.step;
        let weakest = (0..2)
            .map(|j| self.predicted(Joints::ZERO, along(j, step)).norm())
            .fold(f64::INFINITY, f64::min);
        self.samples_for(weakest)
    }

    /// The change of the up direction the model predicts for a move from `from` to `to`
    /// (encoders), at the offsets guessed from the start.
    fn predicted(&self, from: Joints, to: Joints) -> Vector3<f64> {
        self.head.up_in_sensor(to + self.guess) - self.head.up_in_sensor(from + self.guess)
    }

    /// Joint `j`'s axis in the sensor frame, as the model puts it at encoders `e` (with
    /// the guessed offsets). The pan axis's does not depend on the pose.
    fn axis_in_sensor(&self, j: usize, e: Joints) -> Vector3<f64> {
        let q = e + self.guess;
        self.head.body_sensor_rotation(q).transpose() * self.head.level_axes_at(q)[j]
    }

    /// The response the model predicts for moving joint `j` by `step` from a pose that
    /// reads `up`: the measured up direction turned about the joint's axis in the sensor
    /// frame. For pan this needs no knowledge of the offsets at all.
    fn predicted_from(&self, j: usize, from: Joints, up: &Vector3<f64>, step: f64) -> Vector3<f64> {
        let w = JointAxis::new(self.axis_in_sensor(j, from)).expect("a unit axis");
        w.rotation(-step) * up - up
    }

    /// The tilt and swing offsets (pan at zero) that make the model read `up` at encoders
    /// `e`: Gauss-Newton from zero. `None` when it does not converge.
    fn fit_start(&self, e: Joints, up: &Vector3<f64>) -> Option<Joints> {
        let up = up.try_normalize(1e-12)?;
        let mut x = Joints::ZERO;
        for _ in 0..50 {
            let (u, jac) = self.head.up_in_sensor_with_jacobian(e + x);
            let j = Matrix3x2::from_columns(&[jac.column(0), jac.column(1)]);
            let dx = (j.transpose() * j).try_inverse()? * j.transpose() * (up - u);
            x = x + Joints::new(dx[0], dx[1], 0.0);
            if !x.is_finite() || x.max_abs() > 3.0 {
                return None;
            }
            if dx.norm() < 1e-12 {
                break;
            }
        }
        let fitted = self.head.up_in_sensor(e + x);
        (fitted.angle(&up) < 1e-6).then_some(x)
    }

    fn name(&self, j: usize) -> &str {
        &self.config.names[j]
    }

    fn move_to(&mut self, target: Joints, samples: usize, joint: usize, step: f64) -> CheckStep {
        self.moves += 1;
        // The steps were sized to the room there is; the clamp only removes rounding.
        CheckStep::MoveTo {
            target: self.limits.clamp(target),
            samples,
            joint,
            step,
        }
    }

    /// Takes the pose just measured; says what to do next.
    pub fn next(&mut self, pose: &PoseMeasurement) -> CheckStep {
        self.samples += pose.samples;
        match self.stage {
            Stage::Start => {
                self.start = Some(pose.clone());
                let want = self.head.up_in_sensor(pose.encoders);
                self.start_angle_deg = pose.up_vector().angle(&want).to_degrees();
                // Within what start-up offsets of up to max_offset on tilt and swing can
                // tip the head (and the noise of this pose's up direction)?
                let sigma_up = self.sigma / (pose.samples.max(1) as f64).sqrt();
                let m = self.config.max_offset.min(std::f64::consts::FRAC_PI_2);
                let allowed = (m.cos().powi(2)).acos() + 4.0 * sigma_up + 1f64.to_radians();
                // (A NaN angle, from a zero reading, fails too.)
                let within = self.start_angle_deg.to_radians() <= allowed;
                if !within {
                    let reason = format!(
                        "at the start the IMU sees up {:.1}° from where the model expects it, more than start-up offsets of up to {:.0}° explain ({:.1}°): the IMU's mount (imu_link), or where up is (the base link, the torso's angles), does not describe this head; nothing moved",
                        self.start_angle_deg,
                        self.config.max_offset.to_degrees(),
                        allowed.to_degrees()
                    );
                    return self.finish(false, reason);
                }
                // Predict the responses where the start pose's up direction says the head
                // is (tilt and swing; pan's offset cannot be seen from gravity).
                self.guess = self
                    .fit_start(pose.encoders, &pose.up_vector())
                    .filter(|g| g.max_abs() <= 2.0 * m)
                    .unwrap_or(Joints::ZERO);
                self.base = self.limits.clamp(pose.encoders);
                for j in 0..2 {
                    self.small[j] =
                        step_within(&self.limits, self.base, j, self.config.step).unwrap_or(0.0);
                    if self.small[j] == 0.0 {
                        let n = format!("{} (no room inside its limits)", self.name(j));
                        self.not_checked.push(n);
                    }
                }
                self.next_probe(0)
            }
            Stage::Probe(j) => {
                let start = self.start.clone().expect("the start pose was measured");
                self.judge(j, &start, pose);
                self.next_probe(j + 1)
            }
            Stage::Tilted => {
                // How far the pan axis leans from the vertical here, measured: the pan
                // axis in the sensor frame does not depend on the offsets.
                let from = pose.encoders;
                let w = self.axis_in_sensor(2, from);
                let lean = pose.up_vector().angle(&w);
                let lean = lean.min(std::f64::consts::PI - lean);
                if lean < 0.5 * self.config.pan_tilt
                    && let Some(tilt) = self.pan_tilts.pop()
                {
                    // Tilted the wrong way for this head's offsets: try the other.
                    return self.tilt_for_pan(self.base, tilt);
                }
                let Some(pan) = step_within(
                    &self.limits,
                    self.limits.clamp(from),
                    2,
                    self.config.pan_step,
                ) else {
                    let n = format!("{} (no room inside its limits)", self.name(2));
                    self.not_checked.push(n);
                    return self.finish(true, String::new());
                };
                self.pan.1 = pan;
                self.tilted = Some(pose.clone());
                self.stage = Stage::Panned;
                let k =
                    self.samples_for(self.predicted_from(2, from, &pose.up_vector(), pan).norm());
                self.move_to(from + along(2, pan), k, 2, pan)
            }
            Stage::Panned => {
                let tilted = self.tilted.clone().expect("the tilted pose was measured");
                self.judge(2, &tilted, pose);
                if self.findings.iter().all(|f| f.finding == Finding::Agrees) {
                    self.finish(true, String::new())
                } else {
                    let reason = self.mismatch_reason();
                    self.finish(false, reason)
                }
            }
            Stage::Done => self.finish(false, "the chain check had already finished".into()),
        }
    }

    /// The small move of the next joint from `j` on that has room, or the pan stage.
    fn next_probe(&mut self, j: usize) -> CheckStep {
        let start = self.base;
        for j in j..2 {
            if self.small[j] != 0.0 {
                self.stage = Stage::Probe(j);
                let target = start + along(j, self.small[j]);
                let k = self.samples_for(self.predicted(start, target).norm());
                return self.move_to(target, k, j, self.small[j]);
            }
        }
        // Tilt and swing judged: stop on any mismatch before the larger tilt.
        if self.findings.iter().any(|f| f.finding != Finding::Agrees) {
            let n = format!("{} (not tried after the mismatch)", self.name(2));
            self.not_checked.push(n);
            let reason = self.mismatch_reason();
            return self.finish(false, reason);
        }
        // Tilt either way the limits allow, the one that leans the pan axis most first.
        let size = self.config.pan_tilt;
        let room = |t: f64| self.limits.check(start + along(0, t)).is_ok();
        let mut tilts: Vec<f64> = [size, -size].into_iter().filter(|&t| room(t)).collect();
        if tilts.is_empty() {
            tilts.extend(step_within(&self.limits, start, 0, size));
        }
        let lean = |t: f64| {
            let q = start + along(0, t) + self.guess;
            let a = self.head.level_axes_at(q)[2];
            a.cross(&Vector3::z()).norm()
        };
        tilts.sort_by(|a, b| lean(*a).total_cmp(&lean(*b)));
        let Some(tilt) = tilts.pop() else {
            let n = format!("{} (no room to tilt first)", self.name(2));
            self.not_checked.push(n);
            return self.finish(true, String::new());
        };
        self.pan_tilts = tilts;
        self.tilt_for_pan(start, tilt)
    }

    /// Tilts by `tilt` from the start, before the pan move.
    fn tilt_for_pan(&mut self, start: Joints, tilt: f64) -> CheckStep {
        self.pan.0 = tilt;
        self.stage = Stage::Tilted;
        let tilted = start + along(0, tilt);
        let pan = self.config.pan_step;
        let k = self.samples_for(self.predicted(tilted, tilted + along(2, pan)).norm());
        self.move_to(tilted, k, 0, tilt)
    }

    /// Compares the IMU's response between two poses with the model's.
    fn judge(&mut self, j: usize, from: &PoseMeasurement, to: &PoseMeasurement) {
        let measured = to.up_vector() - from.up_vector();
        let step = (to.encoders - from.encoders).get(j);
        let predicted = self.predicted_from(j, from.encoders, &from.up_vector(), step);
        let noise =
            self.sigma * (1.0 / from.samples.max(1) as f64 + 1.0 / to.samples.max(1) as f64).sqrt();
        let snr = if noise > 0.0 {
            measured.norm() / noise
        } else {
            f64::INFINITY
        };
        let angle = if measured.norm() > 0.0 && predicted.norm() > 0.0 {
            measured.angle(&predicted)
        } else {
            std::f64::consts::FRAC_PI_2
        };
        let finding = if snr < 3.0 || measured.norm() < 1e-9 {
            Finding::NoResponse
        } else if angle < std::f64::consts::FRAC_PI_3 {
            Finding::Agrees
        } else if angle > 2.0 * std::f64::consts::FRAC_PI_3 {
            Finding::Reversed
        } else {
            Finding::OtherAxis
        };
        self.findings.push(JointFinding {
            joint: j,
            name: self.name(j).to_string(),
            step,
            measured: array(&measured),
            predicted: array(&predicted),
            angle_deg: angle.to_degrees(),
            snr,
            finding,
        });
    }

    /// The mismatches in words, with their likely fix.
    fn mismatch_reason(&self) -> String {
        let bad: Vec<&JointFinding> = self
            .findings
            .iter()
            .filter(|f| f.finding != Finding::Agrees)
            .collect();
        let both_reversed = bad.len() == 2
            && bad
                .iter()
                .all(|f| f.finding == Finding::Reversed && f.joint < 2);
        if both_reversed {
            return format!(
                "moving {} by {} and {} by {} both turned the IMU the other way: the IMU's mount is likely turned 180° about the vertical (imu_link), or both joints' signs are reversed; stopped before any large move",
                bad[0].name,
                signed_degrees(bad[0].step),
                bad[1].name,
                signed_degrees(bad[1].step)
            );
        }
        let parts: Vec<String> = bad
            .iter()
            .map(|f| {
                let moved = format!("moving {} by {}", f.name, signed_degrees(f.step));
                match f.finding {
                    Finding::Reversed => format!(
                        "{moved} turned the IMU the other way: its sign is reversed, or the URDF does not describe this head"
                    ),
                    Finding::OtherAxis => format!(
                        "{moved} turned the IMU about another axis ({:.0}° from the model's): the joint's axis, its order in the chain or the IMU's mount is wrong",
                        f.angle_deg
                    ),
                    _ => format!(
                        "{moved} did not turn the IMU measurably: the joint did not move (check its index on the board), or the IMU is not on the head"
                    ),
                }
            })
            .collect();
        format!("{}; stopped before any large move", parts.join("; "))
    }

    fn finish(&mut self, passed: bool, reason: String) -> CheckStep {
        self.stage = Stage::Done;
        let mut verdict = if passed {
            let agreed: Vec<String> = self
                .findings
                .iter()
                .map(|f| {
                    format!(
                        "{} {} turned the IMU the model's way (its direction {:.0}° from the predicted one; under 60° agrees)",
                        f.name,
                        signed_degrees(f.step),
                        f.angle_deg
                    )
                })
                .collect();
            let mut v = format!(
                "the chain agrees with the head: up at the start {:.1}° from the model's",
                self.start_angle_deg
            );
            if !agreed.is_empty() {
                v.push_str(&format!("; {}", agreed.join(", ")));
            }
            if self.findings.iter().any(|f| f.joint == 2) {
                v.push_str(&format!(" (pan at {} of tilt)", signed_degrees(self.pan.0)));
            }
            v
        } else {
            reason
        };
        let mut not_checked = self.not_checked.clone();
        not_checked.push("the gyroscope (not read)".into());
        verdict.push_str(&format!("; not checked: {}", not_checked.join(", ")));
        CheckStep::Done(ChainCheckReport {
            passed,
            verdict,
            start_angle_deg: self.start_angle_deg,
            joints: self.findings.clone(),
            not_checked,
            moves: self.moves,
            samples: self.samples,
        })
    }
}
