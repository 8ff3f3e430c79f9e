//! A simulated head at the level of its servos: what a real position-controlled neck does,
//! which the kinematic heads ([`crate::sim`], [`crate::timed_head`]) do not.
//!
//! - **Servos**: per joint a damped second-order servo of finite stiffness following its
//!   reference ([`ServoParams::natural_hz`], [`ServoParams::damping`]), loaded by the gravity
//!   torque of the head's lumped mass ([`ServoParams::com`]): the head **sags** by up to
//!   [`ServoParams::sag`] and the integral term **creeps** it back over a few
//!   [`ServoParams::creep_s`] (see [`dynamics`] for the equations).
//! - **References**: a minimum-jerk profile from where the reference is to the target,
//!   lasting `max |Δ| / speed` at the commanded speed. The head is "moving" while its
//!   reference runs, and **done** at the reference's end, whatever the head is still doing
//!   (as an iCub's boards report it): a driver that samples at "done" sees sag and ringing.
//! - **Encoders** read the joints' true displacement, quantised to
//!   [`SimConfig::encoder_resolution`] ([`ENCODER_TICK`] for the presets' heads).
//! - **The IMU** at its rate, on the grid `k / rate`: an accelerometer reads the specific
//!   force at its place in the head ([`ServoParams::imu`]), so the head's acceleration
//!   shows in it, with the configuration's misalignment, bias, scale and noise; an
//!   orientation sensor its orientation with the configuration's noise; and a **gyroscope**
//!   stream ([`ServoHead::take_gyro`]) with [`ServoParams::gyro_std`] of noise.
//!
//! The interface is [`crate::TimedHead`]'s (`advance`, `next_event`, `start_move`, `stop`,
//! `take_imu`, `inject`, …), so whatever drives the timed head drives this one; [`run_with`]
//! drives a [`crate::Calibration`] on it on virtual time. Time is an argument; the noise comes
//! from the configuration's seed.

mod body;
pub(crate) mod dynamics;
mod head;
mod robot;
#[cfg(test)]
mod tests;

pub use head::ServoHead;
pub use robot::{ServoDriver, run_with};

use serde::{Deserialize, Serialize};

/// One encoder tick of a 12-bit absolute encoder on the joint: 360/4096 degrees.
pub const ENCODER_TICK: f64 = std::f64::consts::TAU / 4096.0;

/// The servos, the head's load, and where the IMU sits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ServoParams {
    /// Each servo's natural frequency (Hz).
    pub natural_hz: f64,
    /// Each servo's damping ratio (1: critically damped).
    pub damping: f64,
    /// Static deflection of a joint under gravity's full lever (radians): the sag at "done"
    /// where the head's mass is horizontal from the joint's axis.
    pub sag: f64,
    /// Time constant of the integral's creep back after a move (seconds): the sag is about 5%
    /// of its value `3 · creep_s` after "done".
    pub creep_s: f64,
    /// The head's centre of mass from the neck's centre (m), `[forward, up]` in the level
    /// body frame at zero (forward: the way the first joint swings the head).
    pub com: [f64; 2],
    /// The IMU's place in the head (m), `[forward, up]` likewise.
    pub imu: [f64; 2],
    /// The gyroscope's noise per sample and axis (rad/s).
    pub gyro_std: f64,
    /// The integration step (s).
    pub step_s: f64,
}

/// The two servo presets of issue 18's cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ServoPreset {
    /// Stiff gains: at most 0.06° of sag at "done", a well-damped settle.
    Stiff,
    /// An iCub's soft gains: 0.4-1.0° of sag at "done" creeping back over about 4 s, and
    /// still ringing 0.3 s after a 1-3° move (the accelerometer 0.5-1.2 m/s² from rest).
    Soft,
}

impl ServoPreset {
    /// Both presets.
    pub const ALL: [ServoPreset; 2] = [ServoPreset::Stiff, ServoPreset::Soft];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ServoPreset::Stiff => "stiff",
            ServoPreset::Soft => "soft",
        }
    }

    /// The preset's numbers (tuned to issue 18's measured envelopes; the servo tests check
    /// them).
    pub fn params(self) -> ServoParams {
        let common = ServoParams {
            natural_hz: 0.0,
            damping: 0.0,
            sag: 0.0,
            creep_s: 1.3,
            com: [0.05, 0.015],
            imu: [0.03, 0.10],
            // A BNO055-class gyroscope: 0.014 °/s/√Hz over a 47 Hz filter, about 0.12 °/s.
            gyro_std: 0.12f64.to_radians(),
            step_s: 0.001,
        };
        match self {
            ServoPreset::Stiff => ServoParams {
                natural_hz: 20.0,
                damping: 0.7,
                sag: 0.05f64.to_radians(),
                ..common
            },
            ServoPreset::Soft => ServoParams {
                natural_hz: 4.0,
                damping: 0.08,
                sag: 0.8f64.to_radians(),
                ..common
            },
        }
    }
}

impl std::fmt::Display for ServoPreset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
