//! Reading the accelerometer out of the robot's IMU messages.
//!
//! - The multiple-analog-sensors server (`/<robot>/head/inertials/measures:o` on iCub 2.x,
//!   `/<robot>/head/imu/measures:o` on iCub 3) writes a Bottle of 12 fields in the order of
//!   `SensorRPCData` in `multipleAnalogSensorsSerializations.thrift`: gyroscopes, linear
//!   accelerometers, magnetometers, orientation sensors, temperature, 6-axis F/T, contact
//!   load cells, encoder arrays, skin, position, linear velocity, angular accelerometers.
//!   Each field is a list of sensors, each sensor `((values) timestamp)`. YARP 3.5 writes
//!   the first 10 of them (its `SensorStreamingData` ends at position sensors; seen on a
//!   real YARP 3.5 built from PyPI's `yarp-middleware` 3.5.0, `scripts/yarp-real.sh`).
//! - The legacy `/<robot>/inertial` port (gone since YARP 3.8) writes 12 doubles: roll,
//!   pitch, yaw (degrees), accelerations (m/s²), gyroscope (deg/s), magnetometer.
//!
//! Only the accelerometer is used, for gravity's direction: the Euler angles' conventions
//! are unreliable on iCub (issue 5).

use super::bottle::{Value, to_text};

/// The index of the linear accelerometers among the 12 fields.
pub const MAS_ACCELEROMETERS: usize = 1;
/// The number of fields a multiple-analog-sensors message has (YARP 3.8 on).
pub const MAS_FIELDS: usize = 12;
/// The fewest fields a multiple-analog-sensors message has (YARP 3.5).
pub const MAS_FIELDS_MIN: usize = 10;
/// Where the accelerations start in a legacy inertial message.
pub const LEGACY_ACCEL: usize = 3;
/// The number of doubles in a legacy inertial message.
pub const LEGACY_LEN: usize = 12;

/// How the IMU port writes its data.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", tag = "format")]
pub enum ImuFormat {
    /// The multiple-analog-sensors server; `sensor` picks one of its accelerometers.
    MultipleAnalogSensors {
        /// Which of the server's accelerometers (from 0).
        sensor: usize,
    },
    /// The legacy `/inertial` port of 12 doubles.
    Legacy,
}

/// One accelerometer reading: specific force (m/s²) in the sensor frame, and the sensor's
/// own timestamp when it gives one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AccelSample {
    /// Specific force (m/s²), sensor frame.
    pub force: [f64; 3],
    /// The sensor's own timestamp (s), when it gives one.
    pub stamp: Option<f64>,
}

fn finite3(values: &[Value]) -> Option<[f64; 3]> {
    match values {
        [x, y, z, ..] => {
            let f = [x.as_f64()?, y.as_f64()?, z.as_f64()?];
            f.iter().all(|v| v.is_finite()).then_some(f)
        }
        _ => None,
    }
}

/// Why an IMU message has no accelerometer reading in it. The robot's side is at fault,
/// or the configuration's `imu_format` (or its `sensor`) does not match the port.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ImuError {
    /// A legacy `/inertial` message too short for its accelerations.
    #[error(
        "legacy inertial message has {0} values, expected {LEGACY_LEN} (is the port a \
         multiple-analog-sensors one? set imu_format)"
    )]
    LegacyTooShort(usize),
    /// A legacy message's accelerations are not three finite numbers.
    #[error("legacy inertial accelerations are not three finite numbers")]
    LegacyNotFinite,
    /// A multiple-analog-sensors message with the wrong number of fields.
    #[error(
        "measures message has {0} fields, expected {MAS_FIELDS_MIN} (YARP 3.5) to \
         {MAS_FIELDS} (is the port the legacy /inertial one? set imu_format)"
    )]
    FieldCount(usize),
    /// The accelerometers' field is not a list.
    #[error("accelerometer field is not a list")]
    NotAList,
    /// The configured accelerometer is not among those the server writes.
    #[error(
        "accelerometer {sensor} missing: the server has {count} (imu_format's sensor counts \
         from 0)"
    )]
    NoSuchSensor {
        /// The configured sensor.
        sensor: usize,
        /// How many the message has.
        count: usize,
    },
    /// The accelerometer is not `((x y z) timestamp)` with finite numbers.
    #[error("accelerometer is not ((x y z) timestamp) with finite x, y, z: {0}")]
    Malformed(String),
}

/// Extracts the accelerometer from one IMU message.
pub fn accelerometer(items: &[Value], format: ImuFormat) -> Result<AccelSample, ImuError> {
    match format {
        ImuFormat::Legacy => {
            if items.len() < LEGACY_LEN {
                return Err(ImuError::LegacyTooShort(items.len()));
            }
            let force = finite3(&items[LEGACY_ACCEL..]).ok_or(ImuError::LegacyNotFinite)?;
            Ok(AccelSample { force, stamp: None })
        }
        ImuFormat::MultipleAnalogSensors { sensor } => {
            if !(MAS_FIELDS_MIN..=MAS_FIELDS).contains(&items.len()) {
                return Err(ImuError::FieldCount(items.len()));
            }
            let sensors = items[MAS_ACCELEROMETERS]
                .as_list()
                .ok_or(ImuError::NotAList)?;
            let one = sensors.get(sensor).ok_or(ImuError::NoSuchSensor {
                sensor,
                count: sensors.len(),
            })?;
            let bad = || ImuError::Malformed(one.to_string());
            let [values, stamp] = one.as_list().ok_or_else(bad)? else {
                return Err(bad());
            };
            let force = values.as_list().and_then(finite3).ok_or_else(bad)?;
            Ok(AccelSample {
                force,
                stamp: stamp.as_f64(),
            })
        }
    }
}

/// Describes a message for an error (its text form, cut short).
pub fn describe(items: &[Value]) -> String {
    let mut s = to_text(items);
    if s.len() > 120 {
        let cut = (0..=120)
            .rev()
            .find(|&i| s.is_char_boundary(i))
            .unwrap_or(0);
        s.truncate(cut);
        s.push_str("...");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sensor(v: [f64; 3], t: f64) -> Value {
        Value::List(vec![
            Value::List(v.iter().map(|&x| Value::Float64(x)).collect()),
            Value::Float64(t),
        ])
    }

    #[test]
    fn mas_accelerometer_is_field_two() {
        let mut fields = vec![Value::List(vec![]); MAS_FIELDS];
        fields[0] = Value::List(vec![sensor([9.0, 9.0, 9.0], 1.0)]);
        fields[1] = Value::List(vec![
            sensor([0.1, -0.2, 9.8], 2.5),
            sensor([1.0, 2.0, 3.0], 2.5),
        ]);
        let a = accelerometer(&fields, ImuFormat::MultipleAnalogSensors { sensor: 0 }).unwrap();
        assert_eq!(
            a,
            AccelSample {
                force: [0.1, -0.2, 9.8],
                stamp: Some(2.5)
            }
        );
        let b = accelerometer(&fields, ImuFormat::MultipleAnalogSensors { sensor: 1 }).unwrap();
        assert_eq!(b.force, [1.0, 2.0, 3.0]);
        assert_eq!(
            accelerometer(&fields, ImuFormat::MultipleAnalogSensors { sensor: 2 }),
            Err(ImuError::NoSuchSensor {
                sensor: 2,
                count: 2
            })
        );
        // YARP 3.5 writes 10 fields (multipleAnalogSensorsSerializations.thrift of the
        // yarp-middleware 3.5.0 sdist ends at PositionSensors; seen on a real 3.5).
        let mas = ImuFormat::MultipleAnalogSensors { sensor: 0 };
        assert_eq!(accelerometer(&fields[..10], mas).unwrap(), a);
        assert_eq!(
            accelerometer(&fields[..9], mas),
            Err(ImuError::FieldCount(9))
        );
        let mut thirteen = fields.clone();
        thirteen.push(Value::List(vec![]));
        assert_eq!(accelerometer(&thirteen, mas), Err(ImuError::FieldCount(13)));
        let mut flat = fields.clone();
        flat[1] = Value::Float64(1.0);
        assert_eq!(accelerometer(&flat, mas), Err(ImuError::NotAList));
        let mut short = fields.clone();
        short[1] = Value::List(vec![Value::List(vec![Value::Float64(1.0)])]);
        assert!(matches!(
            accelerometer(&short, mas),
            Err(ImuError::Malformed(_))
        ));
    }

    #[test]
    fn legacy_accelerations_follow_the_euler_angles() {
        let v: Vec<Value> = (0..12).map(|i| Value::Float64(f64::from(i))).collect();
        assert_eq!(
            accelerometer(&v, ImuFormat::Legacy).unwrap().force,
            [3.0, 4.0, 5.0]
        );
        assert_eq!(
            accelerometer(&v[..11], ImuFormat::Legacy),
            Err(ImuError::LegacyTooShort(11))
        );
        let mut nan = v.clone();
        nan[4] = Value::Float64(f64::NAN);
        assert_eq!(
            accelerometer(&nan, ImuFormat::Legacy),
            Err(ImuError::LegacyNotFinite)
        );
    }
}
