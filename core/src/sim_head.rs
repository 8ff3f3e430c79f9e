//! The simulated robot's head, either of the two timed simulators behind one interface:
//! the servo-level head ([`ServoHead`], today's iCub by default: [`crate::icub`]) or the
//! paper's kinematic head ([`TimedHead`]). The hub's simulated robot, the bridge's `sim`
//! link and the console's offline demo drive a [`SimHead`], so which head they simulate is
//! one choice ([`SimHeadPreset`], `[sim] head` in a robot configuration).

use crate::protocol::Fault;
use crate::servo::{ServoHead, ServoPreset};
use crate::timed_head::{FaultError, HeadTiming, TimedHeadError};
use crate::{Joints, Observation, SimConfig, TimedHead};
use serde::{Deserialize, Serialize};

/// Which simulated head: its motion, and the defaults a configuration fills in for it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SimHeadPreset {
    /// Today's iCub ([`crate::icub`]): servo-level motion (sag, creep, ringing, "done" at
    /// the reference's end, the accelerometer seeing the motion).
    #[default]
    Icub,
    /// The paper's kinematic head: straight-line moves at the speed limit, a short damped
    /// settle, readings exact once it has settled.
    Paper,
}

impl SimHeadPreset {
    /// The name in a configuration (`"icub"`, `"paper"`).
    pub fn name(self) -> &'static str {
        match self {
            SimHeadPreset::Icub => "icub",
            SimHeadPreset::Paper => "paper",
        }
    }
}

/// One of the two timed simulated heads (see the module docs). Every method is the one of
/// the head inside.
#[derive(Clone, Debug)]
pub enum SimHead {
    /// The paper's kinematic head.
    Kinematic(Box<TimedHead>),
    /// The servo-level head.
    Servo(Box<ServoHead>),
}

impl From<TimedHead> for SimHead {
    fn from(h: TimedHead) -> Self {
        SimHead::Kinematic(Box::new(h))
    }
}

impl From<ServoHead> for SimHead {
    fn from(h: ServoHead) -> Self {
        SimHead::Servo(Box::new(h))
    }
}

macro_rules! each {
    ($self:ident, $h:ident => $e:expr) => {
        match $self {
            SimHead::Kinematic($h) => $e,
            SimHead::Servo($h) => $e,
        }
    };
}

impl SimHead {
    /// The head `preset` names over `config`: for [`SimHeadPreset::Icub`] the servo-level
    /// head with `servo`'s gains, for [`SimHeadPreset::Paper`] the kinematic head settling
    /// for `settle_s`; the IMU at `imu_rate_hz`.
    pub fn new(
        preset: SimHeadPreset,
        config: SimConfig,
        servo: ServoPreset,
        settle_s: f64,
        imu_rate_hz: f64,
    ) -> Self {
        match preset {
            SimHeadPreset::Icub => ServoHead::new(config, servo.params(), imu_rate_hz).into(),
            SimHeadPreset::Paper => TimedHead::new(
                config,
                HeadTiming {
                    settle: settle_s,
                    imu_rate_hz,
                },
            )
            .into(),
        }
    }

    /// How the head moves, in words: "servo dynamics" or "kinematic".
    pub fn dynamics(&self) -> &'static str {
        match self {
            SimHead::Kinematic(_) => "kinematic",
            SimHead::Servo(_) => "servo dynamics",
        }
    }

    /// The simulated head's configuration (its truth included).
    pub fn config(&self) -> &SimConfig {
        each!(self, h => h.config())
    }

    /// The ground truth a calibration should find.
    pub fn true_offsets(&self) -> Joints {
        each!(self, h => h.true_offsets())
    }

    /// The head's clock.
    pub fn now(&self) -> f64 {
        each!(self, h => h.now())
    }

    /// What the encoders read now (quantised).
    pub fn encoders(&self) -> Joints {
        each!(self, h => h.encoders())
    }

    /// Whether an injected fault has dropped the link.
    pub fn is_dropped(&self) -> bool {
        each!(self, h => h.is_dropped())
    }

    /// The board's "moving": the kinematic head until it has settled, the servo head while
    /// its reference runs (it may still sag and ring after).
    pub fn is_moving(&self) -> bool {
        each!(self, h => h.is_moving())
    }

    /// When something next happens by itself (an IMU sample, the end of a move).
    pub fn next_event(&self) -> f64 {
        each!(self, h => h.next_event())
    }

    /// Advances the head to `now`, taking the IMU samples due on the way.
    pub fn advance(&mut self, now: f64) -> Result<(), TimedHeadError> {
        each!(self, h => h.advance(now))
    }

    /// IMU samples taken since the last call, oldest first, each with its time.
    pub fn take_imu(&mut self) -> Vec<(f64, Observation)> {
        each!(self, h => h.take_imu())
    }

    /// Starts a move to `target` at `speed` (rad/s per joint), inside the head's limits.
    pub fn start_move(&mut self, target: Joints, speed: Joints) -> Result<(), TimedHeadError> {
        each!(self, h => h.start_move(target, speed))
    }

    /// Stops the motion where it is.
    pub fn stop(&mut self) -> Result<(), TimedHeadError> {
        each!(self, h => h.stop())
    }

    /// Arms `fault` at time `now`.
    pub fn inject(&mut self, fault: Fault, now: f64) -> Result<(), FaultError> {
        each!(self, h => h.inject(fault, now))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    #[test]
    fn the_icub_head_is_done_at_the_reference_end_and_still_moving_after() {
        let config = crate::icub::sim_config(3);
        let speed = crate::icub::speed();
        let mut h = SimHead::new(SimHeadPreset::Icub, config, ServoPreset::Soft, 0.3, 100.0);
        assert_eq!(h.dynamics(), "servo dynamics");
        let target = Joints::new(3f64.to_radians(), 0.0, 0.0);
        h.start_move(target, speed).unwrap();
        // 3 degrees at 10 deg/s: the reference ends at 0.3 s.
        h.advance(0.299).unwrap();
        assert!(h.is_moving());
        h.advance(0.301).unwrap();
        assert!(!h.is_moving(), "done at the reference's end");
        let SimHead::Servo(s) = &h else {
            panic!("the iCub preset is the servo head")
        };
        assert!(
            s.rates().max_abs() > 1e-3,
            "the soft servo still moves after done: {}",
            s.rates()
        );
        // The kinematic head: moving until it has settled.
        let mut p = SimHead::new(
            SimHeadPreset::Paper,
            SimConfig::default(),
            ServoPreset::Stiff,
            0.3,
            100.0,
        );
        assert_eq!(p.dynamics(), "kinematic");
        p.start_move(Joints::new(0.05, 0.0, 0.0), Joints::splat(0.5))
            .unwrap();
        p.advance(0.35).unwrap();
        assert!(p.is_moving(), "0.1 s of travel, then 0.3 s of settling");
        p.advance(0.41).unwrap();
        assert!(!p.is_moving());
    }

    #[test]
    fn both_heads_stall_the_imu_stop_short_and_drop_the_link_alike() {
        for preset in [SimHeadPreset::Icub, SimHeadPreset::Paper] {
            let config = crate::icub::sim_config(5);
            let mut h = SimHead::new(preset, config, ServoPreset::Stiff, 0.3, 100.0);
            h.advance(0.0).unwrap();
            h.take_imu();
            h.inject(Fault::ImuStall { seconds: 0.5 }, 0.405).unwrap();
            h.advance(0.405).unwrap();
            assert_eq!(
                h.take_imu().len(),
                40,
                "{preset:?}: samples before the stall"
            );
            h.advance(0.8).unwrap();
            assert!(h.take_imu().is_empty(), "{preset:?}");
            h.advance(1.0).unwrap();
            assert_eq!(h.take_imu().len(), 10, "{preset:?}: 0.91 to 1.00 s");
            h.inject(Fault::StopShort { fraction: 0.5 }, 1.0).unwrap();
            h.start_move(Joints::new(0.2, 0.0, 0.0), Joints::splat(1.0))
                .unwrap();
            h.advance(5.0).unwrap();
            assert!(
                (h.encoders().tilt - 0.1).abs() < 0.002,
                "{preset:?}: {}",
                h.encoders()
            );
            let outside = Joints::new(0.3, 0.0, 0.0);
            assert!(matches!(
                h.start_move(outside, Joints::splat(1.0)),
                Err(TimedHeadError::Limit(_))
            ));
            assert!(matches!(
                h.start_move(Joints::ZERO, Joints::new(1.0, 0.0, 1.0)),
                Err(TimedHeadError::Speed(_))
            ));
            assert!(
                h.inject(Fault::ImuStall { seconds: f64::NAN }, 1.0)
                    .is_err()
            );
            assert!(h.inject(Fault::StopShort { fraction: 2.0 }, 1.0).is_err());
            h.inject(Fault::LinkDrop, 5.0).unwrap();
            assert!(h.is_dropped());
            assert_eq!(h.next_event(), f64::INFINITY);
            assert_eq!(h.advance(5.1), Err(TimedHeadError::Dropped));
            assert_eq!(h.stop(), Err(TimedHeadError::Dropped));
            assert_eq!(
                h.start_move(Joints::ZERO, Joints::splat(1.0)),
                Err(TimedHeadError::Dropped)
            );
        }
    }
}
