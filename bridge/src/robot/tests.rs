use super::*;

#[test]
fn defaults_round_trip_through_toml() {
    let c = RobotConfig::icub();
    let back = RobotConfig::parse(&c.to_toml(), "default").unwrap();
    assert_eq!(back.to_toml(), c.to_toml());
    assert_eq!(back.head(), c.head());
    // Written out, every value now comes from the file.
    assert_eq!(back.resolved.limits, Source::Config);
    assert!(back.check_for_real_robot().is_ok());
    assert!(
        RobotConfig::parse("", "t")
            .unwrap()
            .check_for_real_robot()
            .is_err()
    );
}

#[test]
fn partial_files_keep_defaults_and_bad_values_are_refused() {
    let c = RobotConfig::parse("name = \"x\"\n[imu]\nrate_hz = 50.0\n", "t").unwrap();
    assert_eq!(c.name, "x");
    assert_eq!(c.imu.rate_hz, 50.0);
    assert_eq!(c.speed_limit, RobotConfig::icub().speed_limit);
    assert!(
        RobotConfig::parse("[speed_limit]\ntilt = 0.0\nswing = 1.0\npan = 1.0\n", "t").is_err()
    );
    assert!(RobotConfig::parse("nonsense = 1\n", "t").is_err());
    let c = RobotConfig::parse("[link]\nremote = \"/icub/head\"\n", "t").unwrap();
    assert_eq!(c.link["remote"].as_str(), Some("/icub/head"));
    assert!(
        RobotConfig::parse("mount = [[1.0,0.0,0.0],[0.0,1.0,0.0],[0.0,0.0,2.0]]\n", "t").is_err()
    );
}

/// A minimal hand-written URDF: base, three revolute joints about x, y, z with the
/// iCub's ranges, an IMU link.
const URDF: &str = r#"<robot name="t">
  <link name="chest"/><link name="a"/><link name="b"/><link name="head"/><link name="head_imu_0"/>
  <joint name="neck_pitch" type="revolute"><parent link="chest"/><child link="a"/>
<axis xyz="0 1 0"/><limit lower="-0.698" upper="0.384" velocity="100"/></joint>
  <joint name="neck_roll" type="revolute"><parent link="a"/><child link="b"/>
<axis xyz="1 0 0"/><limit lower="-0.349" upper="0.349" velocity="100"/></joint>
  <joint name="neck_yaw" type="revolute"><parent link="b"/><child link="head"/>
<axis xyz="0 0 1"/><limit lower="-0.873" upper="0.873" velocity="0.1"/></joint>
  <joint name="imu" type="fixed"><parent link="head"/><child link="head_imu_0"/>
<origin rpy="0 0 3.141592653589793"/></joint>
</robot>"#;

#[test]
fn a_urdf_gives_chain_limits_and_speed_relative_to_the_file() {
    let dir = std::env::temp_dir().join(format!("headcal-robot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("m.urdf"), URDF).unwrap();
    let c = RobotConfig::parse_in("[model]\nurdf = \"m.urdf\"\n", "t", &dir).unwrap();
    assert_eq!(c.resolved.head, Source::Urdf);
    assert_eq!(c.resolved.limits, Source::Urdf);
    // The paper's chain and mount, read from the file.
    assert!(
        (c.head().sensor_rotation(Joints::new(0.1, 0.2, 0.3), 0.4)
            - HeadModel::icub().sensor_rotation(Joints::new(0.1, 0.2, 0.3), 0.4))
        .norm()
            < 1e-12
    );
    assert!((c.limits.max.tilt - (0.384 - 7f64.to_radians())).abs() < 1e-12);
    // 10 deg/s, or the URDF's velocity where lower.
    assert_eq!(c.speed_limit.tilt, 10f64.to_radians());
    assert_eq!(c.speed_limit.pan, 0.1);
    assert!(c.check_for_real_robot().is_ok());
    assert!(
        c.provenance().contains("limits (URDF)"),
        "{}",
        c.provenance()
    );
    // The printed form reads back.
    let back = RobotConfig::parse_in(&c.to_toml(), "t", &dir).unwrap();
    assert_eq!(back.head(), c.head());
    // Both a URDF and a chain written out: refused.
    let both = RobotConfig::parse_in(
        "mount = [[1.0,0.0,0.0],[0.0,1.0,0.0],[0.0,0.0,1.0]]\n[model]\nurdf = \"m.urdf\"\n",
        "t",
        &dir,
    );
    assert!(
        matches!(&both, Err(ConfigError::Model { error, .. }) if matches!(**error, ModelError::Conflict)),
        "{both:?}"
    );
    let missing = RobotConfig::parse_in("[model]\nurdf = \"nope.urdf\"\n", "t", &dir);
    assert!(
        matches!(&missing, Err(ConfigError::Model { error, .. }) if matches!(**error, ModelError::Read { .. })),
        "{missing:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_imu_preset_sets_kind_rate_and_noise() {
    let c = RobotConfig::parse("[imu]\npreset = \"bno055\"\n", "t").unwrap();
    let spec = ImuPreset::Bno055.spec();
    assert_eq!(c.imu.kind, ImuKind::Accelerometer);
    assert_eq!(c.imu.noise, spec.noise);
    assert_eq!(c.imu.rate_hz, spec.rate_hz);
    // Written out, every value is in the file: the provenance becomes `Config`, the values stay.
    let back = RobotConfig::parse(&c.to_toml(), "round trip").unwrap();
    assert_eq!(back.imu, c.imu);
    assert_eq!(back.to_toml(), c.to_toml());
    assert!(RobotConfig::parse("[imu]\npreset = \"mpu6050\"\n", "t").is_err());
}
