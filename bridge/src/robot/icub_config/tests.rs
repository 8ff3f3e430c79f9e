use super::*;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/robots-configuration")
        .join(name)
}

#[test]
fn an_ethernet_robot_declares_its_imu_ports_joints_and_calibrator() {
    let f = IcubFacts::read(&fixture("iCubTestEth01")).unwrap();
    assert_eq!(f.robot.value, "iCubTestEth01");
    assert_eq!(f.robot.at.file, PathBuf::from("icub_all.xml"));
    assert_eq!(f.robot.at.line, 3);
    assert_eq!(f.portprefix.as_ref().unwrap().value, "/icub");
    assert_eq!(f.head_version.as_ref().unwrap().0, "v2.7");
    assert_eq!(f.imu.device.value, "embObjIMU");
    assert_eq!(f.imu.preset, ImuPreset::Bno055);
    assert_eq!(f.imu.sensor.as_ref().unwrap().value, "head_imu_0");
    let rate = f.imu.period_ms.as_ref().unwrap();
    assert_eq!(rate.value, 20.0);
    assert_eq!(
        rate.at.file,
        PathBuf::from("hardware/inertials/head-inertial.xml")
    );
    assert_eq!(f.imu_stream(), "/icub/head/inertials/measures:o");
    assert_eq!(f.yarp_robot(), "/icub");
    assert_eq!(f.motor.kind, MotorKind::Eth);
    let names: Vec<_> = f
        .motor
        .joints
        .iter()
        .map(|j| j.name.clone().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "neck_pitch",
            "neck_roll",
            "neck_yaw",
            "eyes_tilt",
            "eyes_version",
            "eyes_vergence"
        ]
    );
    // The names come from the mechanicals files the boards include.
    assert_eq!(
        f.motor.joints[2].at.file,
        PathBuf::from("hardware/mechanicals/head-eb21-j2_5-mec.xml")
    );
    let neck = ["neck_pitch", "neck_roll", "neck_yaw"].map(String::from);
    assert_eq!(f.neck_indices(&neck).unwrap(), Some([0, 1, 2]));
    assert_eq!(f.calibrator.kind.value, "parametricCalibratorEth");
    assert_eq!(
        f.calibrator.delta.as_ref().unwrap().value,
        [1.5, 0.0, -2.0, -6.0, -6.0, -10.0]
    );
    assert!(f.motor.zeros.is_empty());
}

#[test]
fn a_can_robot_keeps_its_zeros_in_the_mechanicals_its_board_includes() {
    let f = IcubFacts::read(&fixture("iCubTestCan01")).unwrap();
    assert_eq!(f.motor.kind, MotorKind::Can);
    assert_eq!(f.imu.preset, ImuPreset::XsensMtx);
    assert!(f.imu.period_ms.is_none());
    assert_eq!(f.calibrator.kind.value, "parametricCalibrator");
    let [z] = f.motor.zeros.as_slice() else {
        panic!("{:?}", f.motor.zeros)
    };
    assert_eq!(z.device, "head_mc");
    assert_eq!(z.values, [180.5, -179.2, 177.7, 180.0, -45.0, 0.0]);
    assert_eq!(
        z.param.at.file,
        PathBuf::from("hardware/mechanicals/head-cfw2_can0-mec.xml")
    );
    assert_eq!(z.param.at.line, 9);
    let text = f.describe(&["neck_pitch", "neck_roll", "neck_yaw"].map(String::from));
    assert!(
        text.iter()
            .any(|l| l.contains("(not applied by a CAN head)")),
        "{text:#?}"
    );
}
