//! Hand-written minimal URDFs: one that imitates the official iCub models' neck layout
//! (root_link, torso_pitch's rotated origin, chest, neck_pitch/roll/yaw with axes -x, z, y,
//! and a rotated fixed joint to head_imu_0; written here, not copied from icub-models), and
//! one per way a file or a chain can be wrong. The official models themselves are tested in
//! core/tests/icub_models.rs.

use super::*;
use crate::kinematics::ChainShapeError;
use crate::{HeadModel, Joints};
use nalgebra::Vector3;
#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

fn joint(name: &str, kind: &str, parent: &str, child: &str, rpy: &str, axis: &str) -> String {
    format!(
        r#"  <joint name="{name}" type="{kind}">
    <origin xyz="0 0 0.1" rpy="{rpy}"/>
    <parent link="{parent}"/>
    <child link="{child}"/>
    <axis xyz="{axis}"/>
    <limit lower="-0.6981317" upper="0.3839724" effort="50" velocity="100"/>
  </joint>
"#
    )
}

fn links(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("  <link name=\"{n}\"/>\n"))
        .collect()
}

/// An iCub-like head: the torso turned so that chest +y is up, the neck -x, z, y.
fn icub_like(neck_roll_axis: &str, roll_kind: &str) -> String {
    let mut s =
        String::from("<?xml version=\"1.0\"?>\n<!-- hand-written -->\n<robot name=\"likeicub\">\n");
    s += &links(&[
        "root_link",
        "torso_1",
        "torso_2",
        "chest",
        "neck_1",
        "neck_2",
        "head",
        "head_imu_0",
    ]);
    s += &joint(
        "torso_pitch",
        "revolute",
        "root_link",
        "torso_1",
        "1.5707963267948966 0 -1.5707963267948966",
        "0 0 -1",
    );
    s += &joint(
        "torso_roll",
        "revolute",
        "torso_1",
        "torso_2",
        "0 0 0",
        "0 0 -1",
    );
    s += &joint(
        "torso_yaw",
        "revolute",
        "torso_2",
        "chest",
        "0 0 0",
        "0 1 0",
    );
    s += &joint(
        "neck_pitch",
        "revolute",
        "chest",
        "neck_1",
        "0 0 0",
        "-1 0 0",
    );
    s += &joint(
        "neck_roll",
        roll_kind,
        "neck_1",
        "neck_2",
        "0 0 0",
        neck_roll_axis,
    );
    s += &joint("neck_yaw", "revolute", "neck_2", "head", "0 0 0", "0 1 0");
    s += &joint(
        "head_imu_0_fixed_joint",
        "fixed",
        "head",
        "head_imu_0",
        "-1.5707963267948966 1.5707963267948966 0",
        "1 0 0",
    );
    s += "  <gazebo reference=\"head\"><sensor name=\"x\"/></gazebo>\n</robot>\n";
    s
}

fn chain(text: &str) -> Result<UrdfHead, UrdfError> {
    Urdf::parse(text)?.head_chain(&ChainSpec::default())
}

#[test]
fn an_icub_like_chain_folds_into_axes_mount_and_base() {
    let head = chain(&icub_like("0 0 1", "revolute")).unwrap();
    assert_eq!(head.root_link, "root_link");
    assert_eq!(head.imu_link, "head_imu_0");
    assert_eq!(head.robot, "likeicub");
    let names: Vec<_> = head.base_joints.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["torso_pitch", "torso_roll", "torso_yaw"]);
    // Written out by hand: R_root_imu(q) = Base · Rx(-q1)·Rz(q2)·Ry(q3) · IMU's rpy.
    let base = rpy_matrix([
        std::f64::consts::FRAC_PI_2,
        0.0,
        -std::f64::consts::FRAC_PI_2,
    ]);
    let imu = rpy_matrix([
        -std::f64::consts::FRAC_PI_2,
        std::f64::consts::FRAC_PI_2,
        0.0,
    ]);
    for q in [Joints::new(0.3, -0.2, 0.5), Joints::new(-0.6, 0.3, -0.9)] {
        let r = base * rot(Axis::X, -q.tilt) * rot(Axis::Z, q.swing) * rot(Axis::Y, q.pan) * imu;
        let up = r.transpose() * Vector3::z();
        assert!((head.model.up_in_sensor(q) - up).norm() < 1e-14);
    }
    // Chest +y is up; the chain has the paper's form.
    assert!((head.model.up_in_base() - Vector3::y()).norm() < 1e-15);
    assert_eq!(head.model.paper_form(), Ok(()));
    // Torso angles move the base.
    let spec = ChainSpec {
        base_angles: vec![("torso_pitch".into(), 0.2)],
        ..ChainSpec::default()
    };
    let tilted = Urdf::parse(&icub_like("0 0 1", "revolute"))
        .unwrap()
        .head_chain(&spec)
        .unwrap();
    assert!((tilted.model.up_in_base().angle(&Vector3::y()) - 0.2).abs() < 1e-12);
    assert!(matches!(
        tilted.model.paper_form(),
        Err(ChainShapeError::PanNotVertical { .. })
    ));
}

#[test]
fn limits_shrink_by_margin_and_offset_and_speed_takes_the_convention() {
    let head = chain(&icub_like("0 0 1", "revolute")).unwrap();
    let l = head
        .calibration_limits(2f64.to_radians(), 5f64.to_radians())
        .unwrap();
    assert!((l.min.tilt.to_degrees() - (-40.0 + 7.0)).abs() < 1e-5);
    assert!((l.max.tilt.to_degrees() - (22.0 - 7.0)).abs() < 1e-5);
    let speed = head.speed_limit(10f64.to_radians());
    assert_eq!(speed, Joints::splat(10f64.to_radians()));
    assert!(matches!(
        head.calibration_limits(0.2, 0.4),
        Err(UrdfLimitError::TooNarrow { joint, .. }) if joint == "neck_pitch"
    ));
    let cont = chain(&icub_like("0 0 1", "continuous")).unwrap();
    assert_eq!(
        cont.calibration_limits(0.0, 0.0),
        Err(UrdfLimitError::NoLimit("neck_roll".into()))
    );
}

#[test]
fn a_non_orthogonal_chain_reads_but_is_not_of_the_paper_form() {
    let head = chain(&icub_like("0 0.3 1", "revolute")).unwrap();
    match head.model.paper_form() {
        Err(ChainShapeError::NotOrthogonal {
            first,
            second,
            degrees,
        }) => {
            assert_eq!((first, second), ("swing", "pan"));
            assert!((degrees - (90.0 - 0.3f64.atan().to_degrees())).abs() < 1e-9);
        }
        other => panic!("{other:?}"),
    }
    assert!(head.model.is_valid());
}

#[test]
fn each_broken_file_or_chain_gets_its_own_error() {
    let good = icub_like("0 0 1", "revolute");
    type Expect = fn(&UrdfError) -> bool;
    let cases: Vec<(String, Expect)> = vec![
        (good.replace("</robot>", ""), |e| {
            matches!(e, UrdfError::Xml(_))
        }),
        (
            "<model/>".into(),
            |e| matches!(e, UrdfError::NotARobot(n) if n == "model"),
        ),
        (
            good.replace("<link name=\"neck_2\"/>", ""),
            |e| matches!(e, UrdfError::UndefinedLink { link, .. } if link == "neck_2"),
        ),
        (
            good.replace("<link name=\"chest\"/>", "<link name=\"torso\"/>")
                .replace("\"chest\"", "\"torso\""),
            |e| matches!(e, UrdfError::MissingLink { link, .. } if link == "chest"),
        ),
        (
            good.replace("head_imu_0", "left_imu"),
            |e| matches!(e, UrdfError::MissingLink { link, .. } if link == "head_imu_0"),
        ),
        (
            icub_like("0 0 1", "prismatic"),
            |e| matches!(e, UrdfError::WrongJointType { joint, kind: JointKind::Prismatic } if joint == "neck_roll"),
        ),
        (
            good.replace("type=\"fixed\"", "type=\"hinge\""),
            |e| matches!(e, UrdfError::UnknownJointType { kind, .. } if kind == "hinge"),
        ),
        // neck_1's parent becomes head: chest -> ... cycle neck_1 -> neck_2 -> head -> neck_1.
        (
            good.replace(
                "<parent link=\"chest\"/>\n    <child link=\"neck_1\"/>",
                "<parent link=\"head\"/>\n    <child link=\"neck_1\"/>",
            ),
            |e| matches!(e, UrdfError::Cycle(path) if path.contains(&"neck_1".to_string())),
        ),
        (
            good.replace("<child link=\"torso_2\"/>", "<child link=\"neck_1\"/>"),
            |e| matches!(e, UrdfError::TwoParents { link, .. } if link == "neck_1"),
        ),
        (good.replace("rpy=\"0 0 0\"", "rpy=\"0 zero 0\""), |e| {
            matches!(
                e,
                UrdfError::BadNumber {
                    attribute: "rpy",
                    ..
                }
            )
        }),
        (
            good.replace("axis xyz=\"-1 0 0\"", "axis xyz=\"0 0 0\""),
            |e| matches!(e, UrdfError::BadAxis(j) if j == "neck_pitch"),
        ),
        (
            good.replace("\"neck_yaw\"", "\"neck_pan\""),
            |e| matches!(e, UrdfError::MissingJoint(j) if j == "neck_yaw"),
        ),
        (
            good.replace(
                "<joint name=\"neck_roll\" type=\"revolute\"",
                "<joint name=\"neck_roll\" type=\"fixed\"",
            ),
            |e| {
                matches!(
                    e,
                    UrdfError::WrongJointType {
                        kind: JointKind::Fixed,
                        ..
                    }
                )
            },
        ),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let got = chain(text);
        match &got {
            Err(e) if want(e) => assert!(!e.to_string().is_empty()),
            other => panic!("case {i}: unexpected {other:?}"),
        }
    }
}

#[test]
fn a_chain_not_as_configured_is_named() {
    let urdf = Urdf::parse(&icub_like("0 0 1", "revolute")).unwrap();
    let with = |f: fn(&mut ChainSpec)| {
        let mut s = ChainSpec::default();
        f(&mut s);
        urdf.head_chain(&s)
    };
    assert!(matches!(
        with(|s| s.joints = ["neck_roll".into(), "neck_pitch".into(), "neck_yaw".into()]),
        Err(UrdfError::Order { .. })
    ));
    assert!(matches!(
        with(|s| s.joints = ["torso_pitch".into(), "neck_pitch".into(), "neck_yaw".into()]),
        Err(UrdfError::NotOnChain { joint, .. }) if joint == "torso_pitch"
    ));
    assert!(matches!(
        with(|s| s.joints = ["neck_pitch".into(), "neck_pitch".into(), "neck_yaw".into()]),
        Err(UrdfError::RepeatedJoint(_))
    ));
    assert!(matches!(
        with(|s| s.base_link = "torso_2".into()),
        Err(UrdfError::ExtraJoint { joint, .. }) if joint == "torso_yaw"
    ));
    assert!(matches!(
        with(|s| s.imu_link = Some("torso_1".into())),
        Err(UrdfError::NotBelow { .. })
    ));
    assert!(matches!(
        with(|s| s.base_link = "head".into()),
        Err(UrdfError::NotOnChain { .. })
    ));
    assert!(matches!(
        with(|s| s.base_angles = vec![("neck_yaw".into(), 0.1)]),
        Err(UrdfError::NotABaseJoint { .. })
    ));
    assert!(matches!(
        with(|s| s.imu_link = Some("imu".into())),
        Err(UrdfError::MissingLink {
            role: "the IMU link",
            ..
        })
    ));
    // Falls back to imu_frame when head_imu_0 is absent.
    let renamed =
        Urdf::parse(&icub_like("0 0 1", "revolute").replace("head_imu_0", "imu_frame")).unwrap();
    assert_eq!(
        renamed.head_chain(&ChainSpec::default()).unwrap().imu_link,
        "imu_frame"
    );
    // The built model is a valid HeadModel and differs from the paper's.
    let m = urdf.head_chain(&ChainSpec::default()).unwrap().model;
    assert!(m.is_valid() && m != HeadModel::icub());
}
