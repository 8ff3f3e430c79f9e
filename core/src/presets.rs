//! IMU presets: a real sensor's noise per sample at its rate, the spreads of its error
//! sources, and its sample rate, each number with where it comes from. A robot
//! configuration names one (`[imu] preset = "bno055"`); the realistic experiment draws its
//! heads' error sources within a preset's spreads.
//!
//! | preset | IMU | noise per sample | rate | mount | bias | scale |
//! | --- | --- | --- | --- | --- | --- | --- |
//! | `bno055` | BNO055-class MEMS accelerometer | 0.0146 m/s² | 100 Hz | ±1° | ±0.05 m/s² | ±1% |
//! | `xsens-mtx` | Xsens MTx-class orientation sensor (the paper's robot) | 0.05° per entry | 100 Hz | ±1° | — | — |
//! | `paper` | the paper's noise model on an orientation sensor | variance 0.0034 per entry | 100 Hz | ±1° | — | — |
//!
//! Where each number comes from (D: the datasheet or manual; A: an assumption of ours):
//! - **bno055** (Bosch Sensortec, BNO055 data sheet BST-BNO055-DS000-14, rev. 1.4, June
//!   2016): D: the fusion modes read the accelerometer at 100 Hz (Table 3-14);
//!   D: output noise density 150 µg/√Hz, and A: the default 62.5 Hz bandwidth of the fusion
//!   modes as a first-order filter (noise bandwidth 62.5 · π/2 Hz), hence 150 µg/√Hz · g ·
//!   √98 Hz = 0.0146 m/s² per sample; D: sensitivity tolerance ±1% (the scale spread);
//!   A: the bias spread 0.05 m/s² is what remains after the sensor's own offset calibration
//!   (§3.6.4.1, the offset registers) — the datasheet's raw zero-g offset, ±80 mg
//!   (0.78 m/s²), would be far larger; A: the mount spread 1° (a chip soldered on a board in
//!   the head). The noise density, sensitivity tolerance and zero-g offset are Table 0-2's
//!   typical values as we read them; they were not checked against a stored copy here.
//! - **xsens-mtx** (Xsens, "MTi and MTx User Manual and Technical Documentation", MT0100P,
//!   §4.2): D: angular resolution 0.05° (1σ), taken as the noise of each matrix entry;
//!   D: update rate user settable up to 120 Hz, A: 100 Hz; D: the sensor frame is aligned
//!   with the housing only to < 3° (§4.1.1), A: the mount spread 1° (aligned in the head);
//!   D: static accuracy 0.5° roll/pitch, A: not simulated separately (it is the sensor's own
//!   tilt error, which the mount misalignment stands for while the head is still).
//! - **paper**: D: variance 0.0034 per entry (the paper, Section IV-A), A: 100 Hz, A: the
//!   mount spread 1°. The paper's noise on an accelerometer (0.0034 carried over to
//!   0.57 m/s² per component) stays only as the paper experiment's setting
//!   ([`NoiseModel::paper`]).
//!
//! Every preset also has the head's wobble after a move (A: a 2% overshoot dying out over
//! 0.4 s, the shape of the bridge's `sim` link), so readings before 0.4 s are biased.

use crate::extended::ErrorSources;
use crate::rng::Rng;
use crate::sim::Settling;
use crate::{ImuKind, NoiseModel};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A named IMU preset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ImuPreset {
    /// A BNO055-class MEMS accelerometer (newer iCub heads).
    Bno055,
    /// An Xsens MTx-class orientation sensor (the paper's iCub).
    XsensMtx,
    /// The paper's noise model on an orientation sensor.
    Paper,
}

/// The spreads of a preset's error sources: each is drawn uniformly within ±spread.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spreads {
    /// Misalignment about the sensor's x and y (radians); z is not drawn (it is the pan
    /// offset's twin, see [`crate::extended`]).
    pub mount: f64,
    /// Accelerometer bias per axis (m/s²; 0 for orientation sensors).
    pub bias: f64,
    /// Accelerometer scale error per axis (ratio; 0 for orientation sensors).
    pub scale: f64,
}

impl Spreads {
    /// Error sources drawn uniformly within the spreads.
    pub fn draw(&self, rng: &mut Rng) -> ErrorSources {
        let u = |rng: &mut Rng, s: f64| if s > 0.0 { rng.uniform(-s, s) } else { 0.0 };
        ErrorSources {
            mount: [u(rng, self.mount), u(rng, self.mount), 0.0],
            bias: [u(rng, self.bias), u(rng, self.bias), u(rng, self.bias)],
            scale: [u(rng, self.scale), u(rng, self.scale), u(rng, self.scale)],
        }
    }
}

/// What a preset says about its IMU.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PresetSpec {
    /// What the IMU reports (the presets here are accelerometers or full orientations).
    pub kind: ImuKind,
    /// Noise per sample at `rate_hz`.
    pub noise: NoiseModel,
    /// The sample rate (Hz).
    pub rate_hz: f64,
    /// How far the error sources of one unit may be off (the realistic experiment draws within
    /// them).
    pub spreads: Spreads,
    /// The head's wobble after a move.
    pub settling: Settling,
}

impl ImuPreset {
    /// Every preset, in the order the experiment lists them.
    pub const ALL: [ImuPreset; 3] = [ImuPreset::Bno055, ImuPreset::XsensMtx, ImuPreset::Paper];

    /// The name on the command line (`"xsens-mtx"`).
    pub fn name(self) -> &'static str {
        match self {
            ImuPreset::Bno055 => "bno055",
            ImuPreset::XsensMtx => "xsens-mtx",
            ImuPreset::Paper => "paper",
        }
    }

    /// The preset's numbers (see the module docs for their sources).
    pub fn spec(self) -> PresetSpec {
        let g = 9.81;
        let mount = 1f64.to_radians();
        let settling = Settling {
            overshoot: 0.02,
            duration_s: 0.4,
        };
        match self {
            ImuPreset::Bno055 => PresetSpec {
                kind: ImuKind::Accelerometer,
                noise: NoiseModel {
                    orientation_variance: 0.0,
                    accel_std: 150e-6 * 9.80665 * (62.5 * std::f64::consts::FRAC_PI_2).sqrt(),
                    gravity: g,
                },
                rate_hz: 100.0,
                spreads: Spreads {
                    mount,
                    bias: 0.05,
                    scale: 0.01,
                },
                settling,
            },
            ImuPreset::XsensMtx => PresetSpec {
                kind: ImuKind::Orientation,
                noise: NoiseModel {
                    orientation_variance: 0.05f64.to_radians().powi(2),
                    accel_std: 0.0,
                    gravity: g,
                },
                rate_hz: 100.0,
                spreads: Spreads {
                    mount,
                    bias: 0.0,
                    scale: 0.0,
                },
                settling,
            },
            ImuPreset::Paper => PresetSpec {
                kind: ImuKind::Orientation,
                noise: NoiseModel::paper(),
                rate_hz: 100.0,
                spreads: Spreads {
                    mount,
                    bias: 0.0,
                    scale: 0.0,
                },
                settling,
            },
        }
    }
}

impl fmt::Display for ImuPreset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown preset name.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("unknown IMU preset {0:?} (expected bno055, xsens-mtx or paper)")]
pub struct UnknownPreset(pub String);

impl FromStr for ImuPreset {
    type Err = UnknownPreset;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ImuPreset::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| UnknownPreset(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    #[test]
    fn presets_have_their_stated_numbers_and_names() {
        let b = ImuPreset::Bno055.spec();
        assert_eq!(b.kind, ImuKind::Accelerometer);
        // The "about 0.015 m/s² per sample at 100 Hz".
        assert!(
            (b.noise.accel_std - 0.0146).abs() < 0.0002,
            "{}",
            b.noise.accel_std
        );
        let x = ImuPreset::XsensMtx.spec();
        assert!((x.noise.orientation_variance.sqrt().to_degrees() - 0.05).abs() < 1e-12);
        assert_eq!(ImuPreset::Paper.spec().noise, NoiseModel::paper());
        for p in ImuPreset::ALL {
            assert_eq!(p.name().parse::<ImuPreset>().unwrap(), p);
            assert_eq!(
                serde_json::to_string(&p).unwrap(),
                format!("\"{}\"", p.name())
            );
        }
        assert!("mpu6050".parse::<ImuPreset>().is_err());
        let mut rng = Rng::new(3);
        for _ in 0..100 {
            let s = b.spreads.draw(&mut rng);
            assert!(s.mount[0].abs() <= 1f64.to_radians() && s.mount[2] == 0.0);
            assert!(s.bias.iter().all(|v| v.abs() <= 0.05));
            assert!(s.scale.iter().all(|v| v.abs() <= 0.01));
        }
    }
}
