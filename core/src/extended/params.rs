//! The parameters of the extended model, their slots and units, and the selectable sets.

use super::{ModelError, PARAMETERS};
use crate::ImuKind;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// One parameter of the extended model (see the [module docs](super) for its slot and unit).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    /// Slot 0: the tilt joint's start-up offset `theta0` (radians).
    TiltOffset,
    /// Slot 1: the swing joint's start-up offset (radians).
    SwingOffset,
    /// Slot 2: the pan joint's start-up offset (radians).
    PanOffset,
    /// Slot 3: the IMU's misalignment about the sensor's x after the nominal mount (radians).
    MountX,
    /// Slot 4: the misalignment about the sensor's y (radians).
    MountY,
    /// Slot 5: the misalignment about the sensor's z (radians; not separable from the pan
    /// offset on the iCub's chain).
    MountZ,
    /// Slot 6: the accelerometer's bias along the sensor's x (m/s²).
    BiasX,
    /// Slot 7: the bias along the sensor's y (m/s²).
    BiasY,
    /// Slot 8: the bias along the sensor's z (m/s²).
    BiasZ,
    /// Slot 9: the accelerometer's scale error along the sensor's x (the reading is `1 + s`
    /// times the truth).
    ScaleX,
    /// Slot 10: the scale error along the sensor's y.
    ScaleY,
    /// Slot 11: the scale error along the sensor's z.
    ScaleZ,
    /// Slot 12: the chest's pitch from level (radians; an input, not separable from the tilt
    /// offset).
    ChestPitch,
    /// Slot 13: the chest's roll from level (radians; an input).
    ChestRoll,
    /// Slot 14: the body's azimuth `psi` about the vertical, `GR0 = ROTz(psi)` (radians;
    /// orientation IMUs only).
    Azimuth,
}

/// The unit a parameter is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Unit {
    /// Radians (angles: offsets, mount, chest, azimuth).
    Radian,
    /// Metres per second squared (the accelerometer's bias).
    MetrePerSecondSquared,
    /// A dimensionless ratio (the accelerometer's scale error).
    Ratio,
}

impl Parameter {
    /// Every parameter in slot order.
    pub const ALL: [Parameter; PARAMETERS] = [
        Parameter::TiltOffset,
        Parameter::SwingOffset,
        Parameter::PanOffset,
        Parameter::MountX,
        Parameter::MountY,
        Parameter::MountZ,
        Parameter::BiasX,
        Parameter::BiasY,
        Parameter::BiasZ,
        Parameter::ScaleX,
        Parameter::ScaleY,
        Parameter::ScaleZ,
        Parameter::ChestPitch,
        Parameter::ChestRoll,
        Parameter::Azimuth,
    ];

    /// The slot in the parameter vector.
    pub fn index(self) -> usize {
        Parameter::ALL
            .iter()
            .position(|&p| p == self)
            .expect("every parameter has a slot")
    }

    /// The parameter in `slot`.
    pub fn at(slot: usize) -> Parameter {
        Parameter::ALL[slot]
    }

    /// The name in words, as reports say it.
    pub fn name(self) -> &'static str {
        match self {
            Parameter::TiltOffset => "tilt offset",
            Parameter::SwingOffset => "swing offset",
            Parameter::PanOffset => "pan offset",
            Parameter::MountX => "mount x",
            Parameter::MountY => "mount y",
            Parameter::MountZ => "mount z",
            Parameter::BiasX => "bias x",
            Parameter::BiasY => "bias y",
            Parameter::BiasZ => "bias z",
            Parameter::ScaleX => "scale x",
            Parameter::ScaleY => "scale y",
            Parameter::ScaleZ => "scale z",
            Parameter::ChestPitch => "chest pitch",
            Parameter::ChestRoll => "chest roll",
            Parameter::Azimuth => "azimuth",
        }
    }

    /// The unit of the parameter's value.
    pub fn unit(self) -> Unit {
        match self.index() {
            6..=8 => Unit::MetrePerSecondSquared,
            9..=11 => Unit::Ratio,
            _ => Unit::Radian,
        }
    }

    /// The three offsets, the head's zero: what calibration is for.
    pub fn is_offset(self) -> bool {
        self.index() < 3
    }

    /// A value in the units reports print (degrees for angles, m/s², percent for scale).
    pub fn display_value(self, v: f64) -> String {
        match self.unit() {
            Unit::Radian => format!("{:.4}°", v.to_degrees()),
            Unit::MetrePerSecondSquared => format!("{v:.4} m/s²"),
            Unit::Ratio => format!("{:.3}%", 100.0 * v),
        }
    }
}

impl fmt::Display for Parameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Which error sources a method estimates beside the offsets (a method config). Written
/// `offsets`, `offsets+mount`, `offsets+mount+bias+scale`, ... (`offsets` may be left out:
/// `+mount+bias`). Bias and scale are the accelerometer's; an orientation IMU takes `mount`
/// only. The mount is its x and y parts (z is not separable from the pan offset).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct ParameterSet {
    /// Estimate the IMU's mount misalignment (its x and y parts).
    pub mount: bool,
    /// Estimate the accelerometer's bias (accelerometers only).
    pub bias: bool,
    /// Estimate the accelerometer's scale errors (accelerometers only).
    pub scale: bool,
}

impl ParameterSet {
    /// The paper's model: the three offsets only.
    pub const OFFSETS: ParameterSet = ParameterSet {
        mount: false,
        bias: false,
        scale: false,
    };

    /// What a realistic head needs: the IMU's misalignment and, for an accelerometer, its
    /// bias and scale. A 1° misalignment moves the zero by 1°, a 0.05 m/s² bias by about
    /// 0.3°, a 1% scale error by up to about 0.3°: all far above an iCub's encoder tick
    /// (0.087°) and above the noise's bound at K = 100 samples per pose.
    pub fn recommended(kind: ImuKind) -> Self {
        match kind {
            ImuKind::Orientation => ParameterSet {
                mount: true,
                ..ParameterSet::OFFSETS
            },
            ImuKind::Accelerometer => ParameterSet {
                mount: true,
                bias: true,
                scale: true,
            },
        }
    }

    /// Whether the set is the paper's model, the offsets alone.
    pub fn is_offsets_only(&self) -> bool {
        *self == ParameterSet::OFFSETS
    }

    /// Refuses bias or scale for an orientation IMU.
    pub fn check(&self, kind: ImuKind) -> Result<(), ModelError> {
        if kind == ImuKind::Orientation && (self.bias || self.scale) {
            return Err(ModelError::AccelerometerOnly(*self));
        }
        Ok(())
    }

    /// The parameters estimated for an IMU of `kind`, in slot order (the azimuth is a
    /// nuisance of every orientation IMU).
    pub fn parameters(&self, kind: ImuKind) -> Vec<Parameter> {
        let mut v = vec![
            Parameter::TiltOffset,
            Parameter::SwingOffset,
            Parameter::PanOffset,
        ];
        if self.mount {
            v.extend([Parameter::MountX, Parameter::MountY]);
        }
        if kind == ImuKind::Accelerometer {
            if self.bias {
                v.extend([Parameter::BiasX, Parameter::BiasY, Parameter::BiasZ]);
            }
            if self.scale {
                v.extend([Parameter::ScaleX, Parameter::ScaleY, Parameter::ScaleZ]);
            }
        }
        if kind == ImuKind::Orientation {
            v.push(Parameter::Azimuth);
        }
        v
    }

    /// Which slots are estimated, as a mask.
    pub fn mask(&self, kind: ImuKind) -> [bool; PARAMETERS] {
        let mut m = [false; PARAMETERS];
        for p in self.parameters(kind) {
            m[p.index()] = true;
        }
        m
    }
}

impl fmt::Display for ParameterSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("offsets")?;
        for (on, name) in [
            (self.mount, "mount"),
            (self.bias, "bias"),
            (self.scale, "scale"),
        ] {
            if on {
                write!(f, "+{name}")?;
            }
        }
        Ok(())
    }
}

impl FromStr for ParameterSet {
    type Err = ModelError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut set = ParameterSet::OFFSETS;
        for part in s.split(['+', ',']).map(str::trim) {
            match part {
                "" | "offsets" => {}
                "mount" => set.mount = true,
                "bias" => set.bias = true,
                "scale" => set.scale = true,
                _ => return Err(ModelError::UnknownSet(s.to_string())),
            }
        }
        Ok(set)
    }
}

impl TryFrom<String> for ParameterSet {
    type Error = ModelError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<ParameterSet> for String {
    fn from(s: ParameterSet) -> String {
        s.to_string()
    }
}
