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

#[test]
fn xml_that_tinyxml_reads_is_read_on_the_same_lines() {
    let dir = std::env::temp_dir().join(format!("headcal-icub-xml-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // An undeclared xi: prefix, and an XML declaration after a blank line.
    let text = "\n<?xml version=\"1.0\" ?>\n<device name=\"d\" type=\"t\">\n<xi:include href=\"p.xml\"/>\n<param name=\"a\"> 1 </param>\n</device>\n";
    std::fs::write(dir.join("d.xml"), text).unwrap();
    std::fs::write(
        dir.join("p.xml"),
        "<params>\n<group name=\"G\">\n<param name=\"b\"> 2 3 </param>\n</group>\n</params>\n",
    )
    .unwrap();
    let r = Reader { root: dir.clone() };
    let d = r.device(&dir.join("d.xml"), "test").unwrap();
    assert_eq!(d.params.len(), 2);
    assert_eq!(d.params[0].group, "G");
    assert_eq!(d.params[0].text, "2 3");
    assert_eq!(d.params[0].at.file, PathBuf::from("p.xml"));
    assert_eq!(d.params[0].at.line, 3);
    assert_eq!(d.params[1].at.line, 5);
    // Broken XML is an error naming the file and line.
    std::fs::write(dir.join("bad.xml"), "<device>\n<param>\n</device>\n").unwrap();
    let e = r.device(&dir.join("bad.xml"), "test").unwrap_err();
    assert!(
        matches!(&e, IcubConfigError::Xml { file, .. } if file == Path::new("bad.xml")),
        "{e}"
    );
}

#[test]
fn the_urdf_is_the_robots_folder_else_its_generations() {
    let dir = std::env::temp_dir().join(format!("headcal-icub-models-{}", std::process::id()));
    for r in ["iCubGenova11", "iCubGazeboV2_5"] {
        std::fs::create_dir_all(dir.join(r)).unwrap();
        std::fs::write(dir.join(r).join("model.urdf"), "<robot/>").unwrap();
    }
    let dirs = [dir.clone()];
    let own = models::find("iCubGenova11", None, &dirs).unwrap();
    assert_eq!(own.path, dir.join("iCubGenova11/model.urdf"));
    let at = Origin {
        file: "iKinGazeCtrl.ini".into(),
        line: 2,
    };
    let g = models::find("iCubX", Some(&("v2.5".into(), at.clone())), &dirs).unwrap();
    assert_eq!(g.path, dir.join("iCubGazeboV2_5/model.urdf"));
    assert!(
        g.why.contains("head_version v2.5 (iKinGazeCtrl.ini:2)"),
        "{}",
        g.why
    );
    let e = models::find("iCubX", Some(&("v3.0".into(), at)), &dirs).unwrap_err();
    assert!(e.to_string().contains("head_version v3.0"), "{e}");
    let e = models::find("iCubX", None, &dirs).unwrap_err();
    assert!(e.to_string().contains("[model] urdf"), "{e}");
}

#[test]
fn keys_written_in_robot_toml_win_over_the_robots_files() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/icub-models");
    let urdf = models.join("robots/iCubTestEth01/model.urdf");
    let text = format!(
        "name = \"mine\"\nicub_config = {:?}\n[model]\nurdf = {:?}\n[imu]\npreset = \"paper\"\n[joints]\nindices = [2, 1, 0]\n[link]\nrobot = \"/icubSim\"\n",
        fixture("iCubTestEth01").display().to_string(),
        urdf.display().to_string()
    );
    let c = crate::robot::RobotConfig::parse_in(&text, "t", Path::new("/")).unwrap();
    assert_eq!(c.name, "mine");
    assert_eq!(c.imu.preset, Some(ImuPreset::Paper));
    assert_eq!(c.joints.indices, [2, 1, 0]);
    assert_eq!(c.link["robot"].as_str(), Some("/icubSim"));
    // What the file left out comes from the robot's.
    assert_eq!(
        c.link["imu_port"].as_str(),
        Some("/icub/head/inertials/measures:o")
    );
    let from = c.resolved.icub.as_ref().unwrap();
    assert_eq!(from.filled, ["link.imu_port"]);
    assert!(from.urdf_why.is_none());
    // Without those keys, the robot's: its name, its IMU and rate, its ports.
    let text = format!(
        "icub_config = {:?}\n[model]\nurdf = {:?}\n",
        fixture("iCubTestEth01").display().to_string(),
        urdf.display().to_string()
    );
    let c = crate::robot::RobotConfig::parse_in(&text, "t", Path::new("/")).unwrap();
    assert_eq!(c.name, "iCubTestEth01 head");
    assert_eq!(c.imu.preset, Some(ImuPreset::Bno055));
    assert_eq!(c.imu.rate_hz, 50.0);
    assert_eq!(c.link["robot"].as_str(), Some("/icub"));
    // The limits stay inside the boards' (jntPosMin/Max -20..20 deg, less the 2 deg margin):
    // the URDF's tilt range -40..22 shrunk by 7 is -33..15, cut to -18..15.
    let deg = |v: f64| (v.to_degrees() * 100.0).round() / 100.0;
    assert_eq!(deg(c.limits.min.tilt), -18.0);
    assert_eq!(deg(c.limits.max.tilt), 15.0);
    assert_eq!(deg(c.limits.max.pan), 18.0);
    // Limits written past the boards' are refused, naming the board's file.
    let past = format!(
        "{text}[limits]\nmin = {{ tilt = -0.5, swing = -0.1, pan = -0.1 }}\nmax = {{ tilt = 0.1, swing = 0.1, pan = 0.1 }}\n"
    );
    let e = crate::robot::RobotConfig::parse_in(&past, "t", Path::new("/")).unwrap_err();
    assert!(
        e.to_string().contains(
            "go past the board's [-20, 20] deg (hardware/motorControl/head-eb20-j0_1-mc.xml:"
        ),
        "{e}"
    );
    // A missing folder names itself.
    let e =
        crate::robot::RobotConfig::parse_in("icub_config = \"nowhere\"\n", "t", Path::new("/tmp"))
            .unwrap_err();
    assert!(e.to_string().contains("/tmp/nowhere: not a folder"), "{e}");
}
