//! What the two timed simulated heads ([`crate::TimedHead`], the paper's kinematic head, and
//! [`crate::servo::ServoHead`], the servo-level one) share: the faults tests and demos
//! inject, and the checks and shape of a commanded move. One copy, so that both heads
//! refuse, stall, stop short and drop the link by the same rules.

use crate::protocol::Fault;
use crate::timed_head::TimedHeadError;
use crate::{JointLimits, Joints};

/// A fault whose parameters make no sense.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid fault: {0}")]
pub struct FaultError(pub String);

/// Checks a fault's parameters (the same checks [`Faults::arm`] makes).
pub fn check_fault(fault: &Fault) -> Result<(), FaultError> {
    match *fault {
        Fault::ImuStall { seconds }
            if !(seconds.is_finite() && seconds > 0.0 && seconds <= 3600.0) =>
        {
            Err(FaultError("seconds must be within (0, 3600]".into()))
        }
        Fault::StopShort { fraction }
            if !(fraction.is_finite() && (0.0..=1.0).contains(&fraction)) =>
        {
            Err(FaultError("fraction must be within [0, 1]".into()))
        }
        _ => Ok(()),
    }
}

/// Injected faults in force.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Faults {
    /// No IMU samples in `[stall_from, stall_until)`.
    stall_from: f64,
    stall_until: f64,
    /// The next move stops after this fraction of its way.
    stop_short: Option<f64>,
    /// Every advance and command fails from now on.
    dropped: bool,
}

impl Faults {
    /// Arms `fault` at time `now`: an IMU stall covers the samples from `now` on.
    pub fn arm(&mut self, fault: Fault, now: f64) -> Result<(), FaultError> {
        check_fault(&fault)?;
        match fault {
            Fault::ImuStall { seconds } => {
                self.stall_from = now;
                self.stall_until = now + seconds;
            }
            Fault::StopShort { fraction } => self.stop_short = Some(fraction),
            Fault::LinkDrop => self.dropped = true,
            Fault::Clear => {
                self.stall_until = 0.0;
                self.stop_short = None;
            }
        }
        Ok(())
    }

    /// Whether the link was dropped.
    pub fn dropped(&self) -> bool {
        self.dropped
    }

    /// `Err(Dropped)` once the link was dropped.
    pub fn check_link(&self) -> Result<(), TimedHeadError> {
        if self.dropped {
            Err(TimedHeadError::Dropped)
        } else {
            Ok(())
        }
    }

    /// Whether the IMU sample at `t` is lost to a stall.
    pub fn stalls(&self, t: f64) -> bool {
        (self.stall_from..self.stall_until).contains(&t)
    }

    /// Checks a move to `target` at `speed` from `from` and plans it: where it will really
    /// end (short of the target if a stop-short fault is armed, which it uses up) and how
    /// long it lasts (`max |Δ| / speed` over the joints). The simulated controller enforces
    /// its own `limits`, like a real one.
    pub fn plan_move(
        &mut self,
        limits: &JointLimits,
        from: Joints,
        target: Joints,
        speed: Joints,
    ) -> Result<(Joints, f64), TimedHeadError> {
        self.check_link()?;
        limits.check(target)?;
        if !speed.is_finite() || speed.to_array().iter().any(|&s| s <= 0.0) {
            return Err(TimedHeadError::Speed(speed));
        }
        let to = match self.stop_short.take() {
            Some(f) => from + (target - from) * f,
            None => target,
        };
        let delta = to - from;
        let duration = (0..3)
            .map(|i| delta.get(i).abs() / speed.get(i))
            .fold(0.0, f64::max);
        Ok((to, duration))
    }
}
