//! The eyes' joints on the head's control board (issue 21): head axes 3-5 (eyes tilt,
//! version, vergence) on the same `/icub/head` board and through the same calls as the
//! neck, with the limits and speeds the robot's own files give.
//!
//! Nothing is assumed: an eye move is refused until [`EyesSpec`] carries every eye joint's
//! limits and speed (`jntPosMin`/`jntPosMax` of the head part's mechanicals, a speed no
//! higher than the robot declares), and refused outside them, before anything is sent.
//! [`EyeMotion`] is the sans-IO rule that ends a move: time is an argument.

/// Which axes are the eyes, and what they may do.
#[derive(Clone, Debug, PartialEq)]
pub struct EyesSpec {
    /// The head part's axes of eyes tilt, version and vergence (the iCub's 3, 4, 5, or
    /// what the boards' `AxisName`s say).
    pub axes: [usize; 3],
    /// Each eye joint's limits, degrees of the robot's readings (`None`: unknown).
    pub limits_deg: [Option<(f64, f64)>; 3],
    /// Each eye joint's reference speed for headcal's moves, deg/s (`None`: unknown).
    pub speed_deg_s: [Option<f64>; 3],
    /// How close to the target an axis must come, degrees.
    pub tolerance_deg: f64,
    /// How long the encoders must stay there before the move is over, s.
    pub settle_s: f64,
    /// How long a move may take before it is a fault, s.
    pub timeout_s: f64,
}

/// The eye joints' names, in [`EyesSpec`]'s order.
pub const EYE_JOINTS: [&str; 3] = ["eyes tilt", "eyes version", "eyes vergence"];

impl EyesSpec {
    /// The iCub's axes 3-5 with nothing known about their limits or speeds: every move is
    /// refused until the robot's files fill them in.
    pub fn icub_unknown() -> Self {
        EyesSpec {
            axes: [3, 4, 5],
            limits_deg: [None; 3],
            speed_deg_s: [None; 3],
            tolerance_deg: 0.2,
            settle_s: 0.3,
            timeout_s: 15.0,
        }
    }

    /// Why a move of the eyes to `target` (degrees: tilt, version, vergence) may not be
    /// sent, in words; `None` when it may.
    pub fn refusal(&self, target: [f64; 3]) -> Option<String> {
        for k in 0..3 {
            let name = EYE_JOINTS[k];
            let Some((lo, hi)) = self.limits_deg[k] else {
                return Some(format!(
                    "the {name} joint's limits are unknown (the robot's files give no \
                     jntPosMin/jntPosMax for head axis {}): the eyes are not moved",
                    self.axes[k]
                ));
            };
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Some(format!(
                    "the {name} joint's limits [{lo}, {hi}] deg are not valid"
                ));
            }
            match self.speed_deg_s[k] {
                Some(v) if v.is_finite() && v > 0.0 => {}
                Some(v) => return Some(format!("the {name} joint's speed {v} deg/s is not valid")),
                None => {
                    return Some(format!(
                        "the {name} joint's speed is unknown: the eyes are not moved"
                    ));
                }
            }
            let t = target[k];
            if !t.is_finite() || t < lo || t > hi {
                return Some(format!(
                    "{name} to {t:.2} deg is outside its limits [{lo:.2}, {hi:.2}] deg"
                ));
            }
        }
        let mut a = self.axes;
        a.sort_unstable();
        if a[0] == a[1] || a[1] == a[2] {
            return Some(format!(
                "the eyes' axes {:?} are not three different axes",
                self.axes
            ));
        }
        None
    }
}

/// How an eye move stands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EyeMoveState {
    /// No move commanded, or the last one is over.
    Idle,
    /// On its way (or settling).
    Moving,
    /// It did not arrive in time: the caller stops the eyes.
    TimedOut {
        /// The worst axis's distance from its target, degrees.
        off_deg: f64,
    },
}

/// The rule that ends an eye move: the encoders within the tolerance of the target and
/// still there for the settling time; past the timeout it is a fault. Sans-IO: the caller
/// gives the time and the encoders.
#[derive(Clone, Debug, PartialEq)]
pub struct EyeMotion {
    target: Option<[f64; 3]>,
    started: f64,
    arrived: Option<f64>,
    off: f64,
}

impl Default for EyeMotion {
    fn default() -> Self {
        EyeMotion {
            target: None,
            started: 0.0,
            arrived: None,
            off: f64::INFINITY,
        }
    }
}

impl EyeMotion {
    /// A move to `target` (degrees) commanded at `now`.
    pub fn start(&mut self, now: f64, target: [f64; 3]) {
        *self = EyeMotion {
            target: Some(target),
            started: now,
            arrived: None,
            off: f64::INFINITY,
        };
    }

    /// The eyes were stopped: no move is in progress.
    pub fn stop(&mut self) {
        *self = EyeMotion::default();
    }

    /// The eye encoders (degrees) read at `now`.
    pub fn on_encoders(&mut self, now: f64, deg: [f64; 3], spec: &EyesSpec) {
        let Some(t) = self.target else { return };
        self.off = (0..3).map(|k| (deg[k] - t[k]).abs()).fold(0.0, f64::max);
        if self.off <= spec.tolerance_deg {
            self.arrived.get_or_insert(now);
        } else {
            self.arrived = None;
        }
    }

    /// Where the move stands at `now`; a finished move returns [`EyeMoveState::Idle`] once.
    pub fn poll(&mut self, now: f64, spec: &EyesSpec) -> EyeMoveState {
        if self.target.is_none() {
            return EyeMoveState::Idle;
        }
        if self.arrived.is_some_and(|at| now - at >= spec.settle_s) {
            self.stop();
            return EyeMoveState::Idle;
        }
        if now - self.started > spec.timeout_s {
            let off_deg = self.off;
            self.stop();
            return EyeMoveState::TimedOut { off_deg };
        }
        EyeMoveState::Moving
    }

    /// Whether a move is in progress.
    pub fn is_moving(&self) -> bool {
        self.target.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn known() -> EyesSpec {
        EyesSpec {
            limits_deg: [Some((-30.0, 30.0)), Some((-30.0, 30.0)), Some((0.0, 50.0))],
            speed_deg_s: [Some(20.0); 3],
            ..EyesSpec::icub_unknown()
        }
    }

    #[test]
    fn unknown_limits_or_speeds_refuse_every_move() {
        let r = EyesSpec::icub_unknown().refusal([0.0; 3]).unwrap();
        assert!(
            r.contains("limits are unknown") && r.contains("eyes tilt"),
            "{r}"
        );
        let mut s = known();
        s.speed_deg_s[2] = None;
        let r = s.refusal([0.0, 0.0, 5.0]).unwrap();
        assert!(
            r.contains("eyes vergence") && r.contains("speed is unknown"),
            "{r}"
        );
    }

    #[test]
    fn a_target_outside_the_limits_is_refused_and_inside_is_not() {
        let s = known();
        assert_eq!(s.refusal([5.0, -5.0, 10.0]), None);
        let r = s.refusal([0.0, 0.0, -1.0]).unwrap();
        assert!(r.contains("eyes vergence to -1.00 deg is outside"), "{r}");
        assert!(s.refusal([f64::NAN, 0.0, 5.0]).is_some());
    }

    #[test]
    fn a_move_ends_when_the_encoders_settle_and_times_out_otherwise() {
        let s = known();
        let mut m = EyeMotion::default();
        m.start(0.0, [5.0, 0.0, 10.0]);
        m.on_encoders(0.5, [4.95, 0.0, 10.0], &s);
        assert_eq!(m.poll(0.6, &s), EyeMoveState::Moving);
        m.on_encoders(0.9, [5.0, 0.0, 10.0], &s);
        assert_eq!(m.poll(0.9, &s), EyeMoveState::Idle);
        assert!(!m.is_moving());
        m.start(1.0, [5.0, 0.0, 10.0]);
        m.on_encoders(2.0, [1.0, 0.0, 10.0], &s);
        assert_eq!(m.poll(16.5, &s), EyeMoveState::TimedOut { off_deg: 4.0 });
    }
}
