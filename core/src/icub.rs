//! Today's iCub head, the default simulated robot (`headcal serve --robot sim` without a
//! configuration, the console's offline demo): the neck chain, joint limits and speed of
//! the official model **iCubGazeboV2_7** (the current iCub's head, v2.7), a BNO055 IMU with
//! error sources drawn from a seed, and the servo-level dynamics ([`crate::servo`]).
//!
//! The numbers are transcribed from `icub-models` 3.2.0 (PyPI `icub-models`, CC-BY-SA 4.0),
//! `share/iCub/robots/iCubGazeboV2_7/model.urdf`, read with `headcal model --urdf`; the file
//! itself is not in this repository. `core/tests/icub_models.rs` holds [`chain`] and
//! [`NECK_RANGE_DEG`] against that file where the package is installed
//! (`scripts/setup.sh`):
//! - `neck_pitch` axis `-x`, `neck_roll` `+z`, `neck_yaw` `+y` in `chest` at zero (origins
//!   with `rpy="0 0 0"`); limits `-0.6981..0.3840`, `±0.3491`, `±0.8727` rad
//!   (-40..22, ±20, ±50 degrees);
//! - `chest` in `root_link` with the torso at zero: `chest`'s `+y` is up (`root_link` +z,
//!   REP 103), its `+z` is `root_link`'s `-x`;
//! - `head_imu_0` on `head` with `rpy="-1.5708 0 -3.1416"`.
//!
//! The speed is the iCub calibrators' 10 deg/s (robots-configuration, e.g.
//! `iCubGenova09/calibrators/head-calib.xml`, `velocityHome` 10 on every head joint): the
//! URDF's `velocity="50000"` is no real limit.

use crate::extended::ErrorSources;
use crate::presets::ImuPreset;
use crate::rng::Rng;
use crate::servo::{ENCODER_TICK, ServoPreset};
use crate::{Axis, HeadModel, JointAxis, JointLimits, Joints, SimConfig};

/// The official model the default head is transcribed from.
pub const MODEL: &str = "iCubGazeboV2_7";

/// The neck's range in [`MODEL`] (degrees, true angles): pitch, roll, yaw.
pub const NECK_RANGE_DEG: [[f64; 2]; 3] = [[-40.0, 22.0], [-20.0, 20.0], [-50.0, 50.0]];

/// The margin kept inside each joint's range (degrees).
pub const MARGIN_DEG: f64 = 2.0;

/// The largest start-up offset expected (degrees): the commanded range shrinks by it too,
/// so a head that far off stays inside its range; the simulated offsets are drawn within it.
pub const MAX_OFFSET_DEG: f64 = 5.0;

/// The iCub calibrators' head speed (deg/s), every move's speed.
pub const SPEED_DEG_S: f64 = 10.0;

/// The IMU of the default head (the newer iCub heads' BNO055).
pub const IMU: ImuPreset = ImuPreset::Bno055;

/// The default head's servos.
pub const SERVO: ServoPreset = ServoPreset::Stiff;

/// What the default simulated head is, in the words the robot's hello uses.
pub const SIM_NAME: &str =
    "simulated iCub head (iCubGazeboV2_7 chain, BNO055, stiff servo dynamics)";

/// [`MODEL`]'s neck chain from `chest` to `head_imu_0`, with the torso at zero.
pub fn chain() -> HeadModel {
    HeadModel {
        axes: [
            JointAxis::principal(Axis::X, true),
            JointAxis::principal(Axis::Z, false),
            JointAxis::principal(Axis::Y, false),
        ],
        mount: [[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, -1.0, 0.0]],
        base: [[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
    }
}

/// The commanded range (encoder displacement): [`NECK_RANGE_DEG`] shrunk by
/// [`MARGIN_DEG`] and [`MAX_OFFSET_DEG`] on each side.
pub fn limits() -> JointLimits {
    let shrink = MARGIN_DEG.to_radians() + MAX_OFFSET_DEG.to_radians();
    let r = NECK_RANGE_DEG.map(|[lo, hi]| [lo.to_radians() + shrink, hi.to_radians() - shrink]);
    JointLimits {
        min: Joints::new(r[0][0], r[1][0], r[2][0]),
        max: Joints::new(r[0][1], r[1][1], r[2][1]),
    }
}

/// Every joint's speed (rad/s).
pub fn speed() -> Joints {
    Joints::splat(SPEED_DEG_S.to_radians())
}

/// An IMU's error sources drawn from `seed` within `preset`'s spreads, on a stream of the
/// seed of their own (the truth's offsets stay those of the same seed without a preset).
pub fn sources(preset: ImuPreset, seed: u64) -> ErrorSources {
    preset
        .spec()
        .spreads
        .draw(&mut Rng::derive(seed, 0x50_75_72_63))
}

/// The default simulated head drawn from `seed`: [`chain`], [`limits`], a [`IMU`] with
/// its noise and [`sources`], 12-bit encoders, start-up offsets within ±[`MAX_OFFSET_DEG`]
/// and a random azimuth. Drive it with [`SERVO`]'s dynamics (see [`crate::SimHead`]).
pub fn sim_config(seed: u64) -> SimConfig {
    let spec = IMU.spec();
    SimConfig {
        head: chain(),
        imu: spec.kind,
        noise: spec.noise,
        encoder_resolution: ENCODER_TICK,
        limits: limits(),
        sources: sources(IMU, seed),
        ..SimConfig::random(seed, MAX_OFFSET_DEG.to_radians())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    #[test]
    fn the_default_head_is_a_valid_chain_inside_its_range() {
        let h = chain();
        assert!(h.is_valid());
        assert_eq!(h.paper_form(), Ok(()));
        // At zero, the IMU's z points down: the accelerometer reads -g on z at rest.
        let up = h.up_in_sensor(Joints::ZERO);
        assert!(
            (up - nalgebra::Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12,
            "{up}"
        );
        let l = limits();
        let deg = |j: Joints| j.to_degrees().to_array().map(|v| (v * 1e9).round() / 1e9);
        assert_eq!(deg(l.min), [-33.0, -13.0, -43.0]);
        assert_eq!(deg(l.max), [15.0, 13.0, 43.0]);
        let c = sim_config(7);
        assert!(c.offsets.max_abs() <= MAX_OFFSET_DEG.to_radians());
        assert!(c.sources.mount[0] != 0.0 && c.sources.bias[2] != 0.0);
        assert_eq!(sim_config(7).sources, c.sources, "seeded");
        assert_ne!(sim_config(8).sources, c.sources);
    }
}
