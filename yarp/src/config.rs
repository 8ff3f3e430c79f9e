//! How to find the robot and talk to it ([`YarpConfig`]: name server, robot prefix, port
//! names, timeouts; serde, so the bridge's configuration file can hold it as `[yarp]`), and
//! what the head is ([`HeadSpec`]: joint numbering, limits, speeds, IMU noise; the bridge
//! fills it from its robot configuration).

use super::bottle::Generation;
use super::imu::ImuFormat;
use super::motion::{Completion, MoveDoneRule};
use headcal_core::{HeadModel, JointLimits, Joints, NoiseModel};
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// What makes a [`HeadSpec`] or a [`YarpConfig`] unsafe or unusable, said with the key to
/// fix (the bridge fills the spec from its robot configuration, the config is its `[link]`
/// table).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The head's joint limits are not finite with min <= max.
    #[error("joint limits are not finite with min <= max (check [limits])")]
    Limits,
    /// A speed limit is not a finite positive number.
    #[error("speed limits must be finite and positive (check speed_limit)")]
    SpeedLimit,
    /// Two chain joints map to the same YARP axis.
    #[error(
        "the three joints must map to three different YARP axes, not {0:?} (check \
         joints.indices)"
    )]
    SharedAxis([usize; 3]),
    /// The settling time is outside [0, 10] s.
    #[error("the settling time must be within [0, 10] s, not {0}")]
    SettleTime(f64),
    /// The head model is degenerate (not three rotation axes and a rotation mount).
    #[error("the head model is not valid (check [joints] axes and mount, or [model])")]
    HeadModel,
    /// A joint sign other than +1 or -1.
    #[error("[link] signs must each be +1 or -1, not {0:?}")]
    Signs([f64; 3]),
    /// A timeout or period that is not a finite positive number of seconds.
    #[error("[link] {key} must be a positive number of seconds, not {value}")]
    Timeout {
        /// The key in `[link]`.
        key: &'static str,
        /// Its value.
        value: f64,
    },
    /// A port prefix that does not start with `/`.
    #[error("[link] {key} is a port prefix and starts with '/', not {value:?}")]
    Prefix {
        /// `robot` or `local`.
        key: &'static str,
        /// Its value.
        value: String,
    },
    /// The arrival tolerance is outside (0, 5] degrees.
    #[error("[link] arrival_tolerance_deg must be within (0, 5] degrees, not {0}")]
    ArrivalTolerance(f64),
    /// The still tolerance is not positive or exceeds the arrival tolerance.
    #[error(
        "[link] still_tolerance_deg must be positive and at most arrival_tolerance_deg \
         ({arrival}), not {still}"
    )]
    StillTolerance {
        /// `still_tolerance_deg`.
        still: f64,
        /// `arrival_tolerance_deg`.
        arrival: f64,
    },
}

/// The head behind the link, in the core's terms.
#[derive(Clone, Debug, PartialEq)]
pub struct HeadSpec {
    /// Shown in the description ("iCub head").
    pub name: String,
    /// The chain's axes and the IMU mount.
    pub head: HeadModel,
    /// YARP axis of each chain joint (tilt, swing, pan). iCub: 0 pitch, 1 roll, 2 yaw.
    pub axes: [usize; 3],
    /// Limits on commanded encoder displacement (radians); the link refuses moves outside.
    pub limits: JointLimits,
    /// Largest joint speed (rad/s); faster requests are slowed to it.
    pub speed_limit: Joints,
    /// Time the head takes to come to rest (s): a move counts as over this long after the
    /// board reports it done, or once the encoders have been at the target and still for
    /// this long (`YarpConfig::move_done`).
    pub settle_s: f64,
    /// The IMU's nominal rate (Hz), for the description.
    pub imu_rate_hz: f64,
    /// The noise the estimators assume for this IMU.
    pub noise: NoiseModel,
    /// The joints' names (the URDF's), for the chain check's messages.
    pub joint_names: [String; 3],
    /// The largest start-up offset the configuration expects (radians).
    pub max_offset: f64,
}

impl HeadSpec {
    /// The iCub 2 head, with limits inside its neck's range (pitch about -40..30 degrees,
    /// roll -20..20, yaw -45..45) and a margin: ±26, ±19, ±40 degrees.
    pub fn icub() -> HeadSpec {
        HeadSpec {
            name: "iCub head".into(),
            head: HeadModel::icub(),
            axes: [0, 1, 2],
            limits: JointLimits::symmetric(Joints::new(0.45, 0.33, 0.7)),
            speed_limit: Joints::splat(0.35),
            settle_s: 0.3,
            imu_rate_hz: 100.0,
            noise: NoiseModel::paper(),
            joint_names: ["neck_pitch".into(), "neck_roll".into(), "neck_yaw".into()],
            max_offset: 5f64.to_radians(),
        }
    }

    /// Checks what would make the link unsafe.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !self.limits.is_valid() {
            return Err(ConfigError::Limits);
        }
        if !self.speed_limit.is_finite() || self.speed_limit.to_array().iter().any(|&s| s <= 0.0) {
            return Err(ConfigError::SpeedLimit);
        }
        let mut a = self.axes;
        a.sort_unstable();
        if a[0] == a[1] || a[1] == a[2] {
            return Err(ConfigError::SharedAxis(self.axes));
        }
        if !(self.settle_s.is_finite() && (0.0..=10.0).contains(&self.settle_s)) {
            return Err(ConfigError::SettleTime(self.settle_s));
        }
        if !self.head.is_valid() {
            return Err(ConfigError::HeadModel);
        }
        Ok(())
    }
}

/// Where the robot is and how to talk to it. Port names may contain `{robot}`, replaced by
/// [`YarpConfig::robot`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct YarpConfig {
    /// The YARP name server, `host:port` (YARP's default port is 10000; `yarp where`
    /// prints it).
    pub name_server: String,
    /// The robot prefix: `/icub` for a real iCub, `/icubSim` for the simulator.
    pub robot: String,
    /// `None`: detect from which RPC port the name server knows.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub generation: Option<Generation>,
    /// The 3.x classic control-board RPC port.
    pub rpc_v3: String,
    /// The 4.x thrift control-board RPC port.
    pub rpc_v4: String,
    /// The encoder stream (a vector of doubles, degrees).
    pub state: String,
    /// The IMU's streaming port.
    pub imu_port: String,
    /// How the IMU port writes its data (multiple-analog-sensors, or the legacy `/inertial`).
    pub imu_format: ImuFormat,
    /// Prefix of the names this bridge connects as (each connection gets its own name:
    /// YARP drops an older input that reuses a sender name).
    pub local: String,
    /// Sign of each chain joint relative to its YARP axis (+1 or -1): the model's joint
    /// angle is `sign * YARP angle`. +1 for the iCub (not checked on a real robot).
    pub signs: [f64; 3],
    /// Connecting to the name server or a port (s).
    pub connect_timeout_s: f64,
    /// Waiting for an RPC reply (s).
    pub reply_timeout_s: f64,
    /// Longest silence of a stream before the link fails (s).
    pub stream_timeout_s: f64,
    /// Longest a move may take before the link stops the head and fails (s).
    pub move_timeout_s: f64,
    /// How often a move's completion is asked for (s).
    pub motion_check_s: f64,
    /// How often a failed link tries to reconnect (s).
    pub reconnect_s: f64,
    /// What ends a move: the board's done flag, the encoders settling at the target, or
    /// either (the default: YARP's `fakeMotionControl` never reports a move done).
    pub move_done: MoveDoneRule,
    /// The encoders count as arrived within this distance of the target, on every neck
    /// joint (degrees). Keep it under the bridge's "reached" tolerance (0.01 rad, 0.57°).
    pub arrival_tolerance_deg: f64,
    /// The encoders count as still while they stay within this distance of where they
    /// were when the settling window began (degrees): a few encoder counts.
    pub still_tolerance_deg: f64,
}

impl Default for YarpConfig {
    fn default() -> Self {
        YarpConfig {
            name_server: "127.0.0.1:10000".into(),
            robot: "/icub".into(),
            generation: None,
            rpc_v3: "{robot}/head/rpc:i".into(),
            rpc_v4: "{robot}/head/nws/rpc:i".into(),
            state: "{robot}/head/state:o".into(),
            imu_port: "{robot}/head/inertials/measures:o".into(),
            imu_format: ImuFormat::MultipleAnalogSensors { sensor: 0 },
            local: "/headcal".into(),
            signs: [1.0, 1.0, 1.0],
            connect_timeout_s: 2.0,
            reply_timeout_s: 1.0,
            stream_timeout_s: 1.0,
            move_timeout_s: 30.0,
            motion_check_s: 0.05,
            reconnect_s: 1.0,
            move_done: MoveDoneRule::BoardOrEncoders,
            arrival_tolerance_deg: 0.5,
            still_tolerance_deg: 0.1,
        }
    }
}

pub(crate) fn secs(s: f64) -> Duration {
    Duration::from_secs_f64(if s.is_finite() && s > 0.0 { s } else { 0.001 })
}

impl YarpConfig {
    /// A port name with `{robot}` filled in.
    pub fn port(&self, template: &str) -> String {
        template.replace("{robot}", &self.robot)
    }

    /// Checks what would make the link unsafe or unusable, before connecting.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.signs.iter().any(|&s| s != 1.0 && s != -1.0) {
            return Err(ConfigError::Signs(self.signs));
        }
        for (key, value) in [
            ("connect_timeout_s", self.connect_timeout_s),
            ("reply_timeout_s", self.reply_timeout_s),
            ("stream_timeout_s", self.stream_timeout_s),
            ("move_timeout_s", self.move_timeout_s),
            ("motion_check_s", self.motion_check_s),
            ("reconnect_s", self.reconnect_s),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ConfigError::Timeout { key, value });
            }
        }
        for (key, value) in [("robot", &self.robot), ("local", &self.local)] {
            if !value.starts_with('/') {
                return Err(ConfigError::Prefix {
                    key,
                    value: value.clone(),
                });
            }
        }
        let (arrival, still) = (self.arrival_tolerance_deg, self.still_tolerance_deg);
        if !(arrival.is_finite() && arrival > 0.0 && arrival <= 5.0) {
            return Err(ConfigError::ArrivalTolerance(arrival));
        }
        if !(still.is_finite() && still > 0.0 && still <= arrival) {
            return Err(ConfigError::StillTolerance { still, arrival });
        }
        Ok(())
    }

    /// The rule that ends a move, for a head that settles in `settle_s` seconds.
    pub fn completion(&self, settle_s: f64) -> Completion {
        Completion {
            rule: self.move_done,
            arrival: self.arrival_tolerance_deg.to_radians(),
            still: self.still_tolerance_deg.to_radians(),
            settle_s,
            check_every_s: self.motion_check_s,
            timeout_s: self.move_timeout_s,
            board_grace_s: super::motion::BOARD_GRACE_S,
        }
    }

    pub(crate) fn connect_timeout(&self) -> Duration {
        secs(self.connect_timeout_s)
    }

    pub(crate) fn reply_timeout(&self) -> Duration {
        secs(self.reply_timeout_s)
    }

    pub(crate) fn stream_timeout(&self) -> Duration {
        secs(self.stream_timeout_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_refuses_unknown_keys() {
        let c = YarpConfig::default();
        let text = serde_json::to_string(&c).unwrap();
        assert!(!text.contains("generation"), "None is left out: {text}");
        assert_eq!(serde_json::from_str::<YarpConfig>(&text).unwrap(), c);
        let v4 = r#"{"generation": "v4", "robot": "/icubSim", "imu_format": {"format": "legacy"}}"#;
        let g: YarpConfig = serde_json::from_str(v4).unwrap();
        assert_eq!(g.generation, Some(Generation::V4));
        assert_eq!(g.imu_format, ImuFormat::Legacy);
        assert_eq!(g.port(&g.rpc_v4), "/icubSim/head/nws/rpc:i");
        assert!(serde_json::from_str::<YarpConfig>(r#"{"nonsense": 1}"#).is_err());
    }

    #[test]
    fn move_completion_is_configured_in_the_link_table() {
        // As `headcal serve` reads the robot configuration's `[link]` table.
        let table: toml::Table = toml::from_str(
            "[link]\nmove_done = \"board\"\narrival_tolerance_deg = 0.3\n\
             still_tolerance_deg = 0.05\n",
        )
        .unwrap();
        let c: YarpConfig = toml::Value::Table(table["link"].as_table().unwrap().clone())
            .try_into()
            .unwrap();
        assert_eq!(c.move_done, MoveDoneRule::Board);
        let rule = c.completion(0.3);
        assert!((rule.arrival - 0.3f64.to_radians()).abs() < 1e-12);
        assert!((rule.still - 0.05f64.to_radians()).abs() < 1e-12);
        assert_eq!(rule.settle_s, 0.3);
        // The default makes fakeMotionControl's moves end (its done flag is always false).
        assert_eq!(
            YarpConfig::default().move_done,
            MoveDoneRule::BoardOrEncoders
        );
        assert!(toml::from_str::<YarpConfig>("move_done = \"sometimes\"").is_err());
        for (arrival, still, arrival_wrong) in [
            (0.0, 0.0, true),
            (6.0, 0.1, true),
            (0.5, 0.6, false),
            (f64::NAN, 0.1, true),
        ] {
            let bad = YarpConfig {
                arrival_tolerance_deg: arrival,
                still_tolerance_deg: still,
                ..YarpConfig::default()
            };
            let err = bad.validate().unwrap_err();
            if arrival_wrong {
                assert!(
                    matches!(err, ConfigError::ArrivalTolerance(a) if a.to_bits() == arrival.to_bits()),
                    "{err}"
                );
            } else {
                assert_eq!(err, ConfigError::StillTolerance { still, arrival });
            }
        }
    }

    #[test]
    fn a_link_with_an_unsafe_configuration_is_refused_before_it_connects() {
        // Nothing listens on port 1: the configuration is refused before any connection.
        let bad = YarpConfig {
            name_server: "127.0.0.1:1".into(),
            signs: [1.0, 0.0, 1.0],
            ..YarpConfig::default()
        };
        match crate::YarpLink::connect(bad, HeadSpec::icub()) {
            Err(crate::LinkError::Invalid(ConfigError::Signs(s))) => {
                assert_eq!(s, [1.0, 0.0, 1.0]);
            }
            Err(e) => panic!("{e:?}"),
            Ok(_) => panic!("connected with an unsafe configuration"),
        }
        let spec = HeadSpec {
            axes: [1, 1, 2],
            ..HeadSpec::icub()
        };
        match crate::YarpLink::connect(YarpConfig::default(), spec) {
            Err(crate::LinkError::Invalid(ConfigError::SharedAxis(a))) => assert_eq!(a, [1, 1, 2]),
            Err(e) => panic!("{e:?}"),
            Ok(_) => panic!("connected with two joints on one axis"),
        }
    }

    #[test]
    fn validation() {
        assert!(YarpConfig::default().validate().is_ok());
        assert!(HeadSpec::icub().validate().is_ok());
        let bad = YarpConfig {
            signs: [1.0, 0.5, 1.0],
            ..YarpConfig::default()
        };
        assert_eq!(bad.validate(), Err(ConfigError::Signs([1.0, 0.5, 1.0])));
        let bad = YarpConfig {
            reply_timeout_s: 0.0,
            ..YarpConfig::default()
        };
        assert_eq!(
            bad.validate(),
            Err(ConfigError::Timeout {
                key: "reply_timeout_s",
                value: 0.0
            })
        );
        let bad = YarpConfig {
            robot: "icub".into(),
            ..YarpConfig::default()
        };
        let err = bad.validate().unwrap_err();
        assert_eq!(
            err,
            ConfigError::Prefix {
                key: "robot",
                value: "icub".into()
            }
        );
        assert!(err.to_string().contains("[link] robot"), "{err}");
        let bad = HeadSpec {
            axes: [0, 0, 2],
            ..HeadSpec::icub()
        };
        assert_eq!(bad.validate(), Err(ConfigError::SharedAxis([0, 0, 2])));
        let bad = HeadSpec {
            settle_s: 11.0,
            ..HeadSpec::icub()
        };
        assert_eq!(bad.validate(), Err(ConfigError::SettleTime(11.0)));
        let bad = HeadSpec {
            speed_limit: Joints::new(0.3, 0.0, 0.3),
            ..HeadSpec::icub()
        };
        assert_eq!(bad.validate(), Err(ConfigError::SpeedLimit));
    }
}
