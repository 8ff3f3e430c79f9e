//! The patcher on the layouts of real iCub calibrator files (hand-written imitations in
//! `testdata/`, each saying which robot's file it imitates), and its refusals.

use super::*;
use crate::{Method, Verdict};

const GENOVA02: &str = include_str!("testdata/genova02.xml");
const GENOVA04: &str = include_str!("testdata/genova04.xml");
const ERZELLI02: &str = include_str!("testdata/erzelli02.xml");
const GENOVA09: &str = include_str!("testdata/genova09.xml");
const GENOVA01_CAN: &str = include_str!("testdata/genova01-can.xml");

/// Each Eth layout with the six `calibrationDelta` tokens it holds.
const LAYOUTS: [(&str, &str, [&str; 6]); 4] = [
    (
        "iCubGenova02",
        GENOVA02,
        ["5.2", "-1.3", "7.4", "-10.1", "3.0", "2.5"],
    ),
    (
        "iCubGenova04",
        GENOVA04,
        ["0.0", "0.0", "2.1", "-6.0", "-4.0", "-8.0"],
    ),
    ("iCubErzelli02", ERZELLI02, ["0", "0", "2", "-3", "0", "0"]),
    (
        "iCubGenova09",
        GENOVA09,
        ["0.0", "0.0", "0.0", "0.0", "0.0", "0.0"],
    ),
];

fn neck() -> NeckJoints {
    NeckJoints::default()
}

fn report(verdict: Verdict, offsets_deg: Option<[f64; 3]>) -> CalibrationReport {
    CalibrationReport {
        method: Method::Designed,
        verdict,
        offsets: offsets_deg.map(|o| Joints::from_array(o.map(f64::to_radians))),
        sigma: None,
        bound: None,
        zero_pose: None,
        psi: None,
        iterations: 8,
        moves: 7,
        samples: 80,
        rejected_samples: 0,
        robot_seconds: 30.0,
        residual_history: vec![],
        poses: vec![],
        chain_check: None,
        model: None,
        undetermined: vec![],
        partial: false,
        uncertainty_withheld: None,
        target_sigma: None,
    }
}

fn converged() -> Verdict {
    Verdict::Converged {
        reason: "upright at the noise floor".into(),
    }
}

/// The `calibrationDelta` line of a text.
fn delta_line(text: &str) -> &str {
    text.lines()
        .find(|l| l.contains("\"calibrationDelta\""))
        .expect("a calibrationDelta line")
}

/// A line as its whitespace runs and the count of its other runs: what must not change.
fn skeleton(line: &str) -> (Vec<String>, usize) {
    let mut spaces = Vec::new();
    let mut words = 0;
    let mut cur = String::new();
    let mut in_space = false;
    for c in line.chars() {
        let s = c.is_ascii_whitespace();
        if s != in_space && !cur.is_empty() {
            if in_space {
                spaces.push(std::mem::take(&mut cur));
            } else {
                words += 1;
                cur.clear();
            }
        }
        in_space = s;
        cur.push(c);
    }
    if in_space {
        spaces.push(cur);
    } else if !cur.is_empty() {
        words += 1;
    }
    (spaces, words)
}

#[test]
fn patches_only_the_three_neck_values_of_every_real_layout() {
    let correction = [1.25, -0.5, 3.0];
    for (robot, text, tokens) in LAYOUTS {
        let p = patch_calibration_delta(text, correction, &neck()).unwrap();
        // Only the delta line changed, and on it only the first three values.
        let (a, b): (Vec<&str>, Vec<&str>) = (text.lines().collect(), p.text.lines().collect());
        assert_eq!(a.len(), b.len(), "{robot}");
        let changed: Vec<usize> = (0..a.len()).filter(|&i| a[i] != b[i]).collect();
        assert_eq!(changed.len(), 1, "{robot}: {changed:?}");
        assert_eq!(a[changed[0]], delta_line(text), "{robot}");
        assert_eq!(p.line, changed[0] + 1, "{robot}");
        assert_eq!(
            skeleton(a[changed[0]]),
            skeleton(b[changed[0]]),
            "{robot}: tabs and spaces kept"
        );
        let new_line = delta_line(&p.text);
        let values: Vec<&str> = new_line
            .split('>')
            .nth(1)
            .unwrap()
            .split('<')
            .next()
            .unwrap()
            .split_ascii_whitespace()
            .collect();
        assert_eq!(
            &values[3..],
            &tokens[3..],
            "{robot}: the eyes keep their bytes"
        );
        for k in 0..3 {
            let old: f64 = tokens[k].parse().unwrap();
            let new: f64 = values[k].parse().unwrap();
            assert!(
                (new - (old + correction[k])).abs() < 1e-12,
                "{robot} joint {k}: {new}"
            );
            assert_eq!(p.old_tokens[k], tokens[k], "{robot}");
            assert_eq!(p.new_tokens[k], values[k], "{robot}");
        }
        assert_eq!(p.correction_deg, correction);
        assert!(p.warnings.is_empty(), "{robot}: {:?}", p.warnings);
    }
}

#[test]
fn the_new_values_keep_each_files_number_style() {
    let p = patch_calibration_delta(GENOVA02, [1.0, 0.25, -0.4], &neck()).unwrap();
    assert_eq!(p.new_tokens, ["6.2", "-1.05", "7.0"]);
    let p = patch_calibration_delta(ERZELLI02, [1.0, 0.25, -2.0], &neck()).unwrap();
    assert_eq!(p.new_tokens, ["1", "0.25", "0"]);
    let p = patch_calibration_delta(GENOVA09, [-0.0004, 12.3456, 0.0], &neck()).unwrap();
    assert_eq!(
        p.new_tokens,
        ["0.0", "12.346", "0.0"],
        "written to 0.001 degrees"
    );
}

#[test]
fn patching_back_gives_the_original_bytes() {
    // Corrections as report_correction makes them (quantised), over a grid of sizes.
    let steps = [-23.456, -7.0, -0.001, 0.0, 0.0005, 0.4, 1.25, 9.999, 31.7];
    for (robot, text, _) in LAYOUTS {
        for (i, &a) in steps.iter().enumerate() {
            let c = [
                a,
                steps[(i + 3) % steps.len()],
                steps[(i + 5) % steps.len()],
            ]
            .map(quantise);
            let there = patch_calibration_delta(text, c, &neck()).unwrap();
            let back = patch_calibration_delta(&there.text, c.map(|x| -x), &neck()).unwrap();
            assert_eq!(back.text, text, "{robot}, correction {c:?}");
        }
    }
}

#[test]
fn the_diff_shows_the_one_changed_line_in_context() {
    let p = patch_calibration_delta(GENOVA02, [1.0, 0.0, 0.0], &neck()).unwrap();
    let d = p.diff(GENOVA02, "head-calib.xml");
    assert!(
        d.starts_with("--- head-calib.xml\n+++ head-calib.xml (headcal)\n@@ -"),
        "{d}"
    );
    let minus: Vec<&str> = d
        .lines()
        .filter(|l| l.starts_with('-') && !l.starts_with("---"))
        .collect();
    let plus: Vec<&str> = d
        .lines()
        .filter(|l| l.starts_with('+') && !l.starts_with("+++"))
        .collect();
    assert_eq!(minus, [format!("-{}", delta_line(GENOVA02))]);
    assert_eq!(plus, [format!("+{}", delta_line(&p.text))]);
    assert_eq!(
        d.lines().filter(|l| l.starts_with(' ')).count(),
        6,
        "three lines each side"
    );
}

/// The firmware's rule (robotology/icub-firmware `AbsEncoder.c`: position = raw - zero, with
/// zero = calibrationZero + calibrationDelta from parametricCalibratorEth.cpp), on a robot
/// whose joint 0 turns against headcal's chain: after the patch it reads true angles.
#[test]
fn after_the_patch_the_firmware_rule_reads_true_angles() {
    let signs = [-1.0, 1.0, 1.0];
    let zero = [180.0, -180.0, 0.0]; // calibrationZero
    let delta = [0.0, 0.0, 2.1]; // the file's calibrationDelta (GENOVA04's neck)
    let raw_at_true_zero = [181.5, -183.25, 7.0]; // what the sensor gives at the true zero (deg)
    // The robot's reading of joint i at true robot angle a.
    let reading = |i: usize, d: f64, a: f64| raw_at_true_zero[i] + a - zero[i] - d;
    // headcal, calibrating through the YARP link: e = sign * reading, q = e + theta0, so
    // theta0 = sign * (true robot angle - reading), the same at every pose.
    let theta0: [f64; 3] = std::array::from_fn(|i| signs[i] * (5.0 - reading(i, delta[i], 5.0)));
    let offsets = Joints::from_array(theta0.map(f64::to_radians));
    let r = report(converged(), Some(offsets.to_degrees().to_array()));
    let neck = NeckJoints {
        signs,
        ..NeckJoints::default()
    };
    let p = patch_from_report(GENOVA04, &r, &neck).unwrap();
    for i in 0..3 {
        for a in [-20.0, 0.0, 13.0] {
            let after = reading(i, p.new_deg[i], a);
            assert!((after - a).abs() < 1e-3, "joint {i} at {a}: reads {after}");
        }
    }
}

#[test]
fn the_correction_is_minus_sign_times_theta0_in_degrees() {
    let o = Joints::new(
        2.0f64.to_radians(),
        (-3.5f64).to_radians(),
        0.1234f64.to_radians(),
    );
    assert_eq!(delta_correction(o, [1.0; 3]), [-2.0, 3.5, -0.123]);
    assert_eq!(delta_correction(o, [-1.0, 1.0, -1.0]), [2.0, 3.5, 0.123]);
}

#[test]
fn refuses_a_report_that_did_not_converge() {
    for v in [
        Verdict::NotConverged {
            reason: "residual above the noise floor".into(),
        },
        Verdict::Failed {
            reason: "IMU silent".into(),
        },
        Verdict::Aborted,
        Verdict::Running {
            reason: "pose 3".into(),
        },
    ] {
        let e =
            patch_from_report(GENOVA02, &report(v, Some([1.0, 2.0, 3.0])), &neck()).unwrap_err();
        assert!(matches!(e, IcubCalibError::NotConverged { .. }), "{e}");
    }
    let e = patch_from_report(GENOVA02, &report(converged(), None), &neck()).unwrap_err();
    assert_eq!(e, IcubCalibError::NoOffsets);
    let e = patch_from_report(
        GENOVA02,
        &report(converged(), Some([f64::NAN, 0.0, 0.0])),
        &neck(),
    )
    .unwrap_err();
    assert_eq!(e, IcubCalibError::NoOffsets);
}

#[test]
fn refuses_a_can_robots_calibrator() {
    let e = patch_calibration_delta(GENOVA01_CAN, [1.0, 0.0, 0.0], &neck()).unwrap_err();
    assert_eq!(
        e,
        IcubCalibError::NoCalibrator {
            found: "\"parametricCalibrator\"".into()
        }
    );
}

#[test]
fn refuses_a_file_without_the_param() {
    let text = GENOVA02.replace(delta_line(GENOVA02), "");
    let device = 1 + GENOVA02
        .lines()
        .position(|l| l.contains("<device"))
        .unwrap();
    let e = patch_calibration_delta(&text, [1.0, 0.0, 0.0], &neck()).unwrap_err();
    assert_eq!(e, IcubCalibError::NoCalibrationDelta { line: device });
    // In a comment it does not count either.
    let text = GENOVA02.replace(
        delta_line(GENOVA02),
        &format!("<!--{}-->", delta_line(GENOVA02)),
    );
    let e = patch_calibration_delta(&text, [1.0, 0.0, 0.0], &neck()).unwrap_err();
    assert!(
        matches!(e, IcubCalibError::NoCalibrationDelta { .. }),
        "{e}"
    );
    // Nor outside the CALIBRATION group.
    let text = GENOVA02.replace("<group name=\"CALIBRATION\">", "<group name=\"CALIB\">");
    let e = patch_calibration_delta(&text, [1.0, 0.0, 0.0], &neck()).unwrap_err();
    assert!(
        matches!(e, IcubCalibError::NoCalibrationDelta { .. }),
        "{e}"
    );
}

#[test]
fn a_commented_out_copy_is_not_a_second_param() {
    let line = delta_line(GENOVA02);
    let text = GENOVA02.replace(line, &format!("<!-- old: {line} -->\n{line}"));
    let p = patch_calibration_delta(&text, [1.0, 0.0, 0.0], &neck()).unwrap();
    assert_eq!(p.old_tokens[0], "5.2");
}

#[test]
fn refuses_two_params() {
    let line = delta_line(GENOVA02);
    let text = GENOVA02.replace(line, &format!("{line}\n{line}"));
    let e = patch_calibration_delta(&text, [1.0, 0.0, 0.0], &neck()).unwrap_err();
    assert!(
        matches!(e, IcubCalibError::Ambiguous { ref lines } if lines.len() == 2),
        "{e}"
    );
}

#[test]
fn refuses_too_few_values_or_a_count_other_than_joints() {
    let line = delta_line(GENOVA02);
    let values = line.split('>').nth(1).unwrap().split('<').next().unwrap();
    let short = line.replace(values, " 5.2 -1.3 ");
    let e = patch_calibration_delta(&GENOVA02.replace(line, &short), [1.0, 0.0, 0.0], &neck())
        .unwrap_err();
    assert!(
        matches!(
            e,
            IcubCalibError::TooFewValues {
                found: 2,
                needed: 2,
                ..
            }
        ),
        "{e}"
    );
    let five = line.replace("2.5", "");
    let e = patch_calibration_delta(&GENOVA02.replace(line, &five), [1.0, 0.0, 0.0], &neck())
        .unwrap_err();
    assert!(
        matches!(
            e,
            IcubCalibError::CountMismatch {
                found: 5,
                joints: 6,
                ..
            }
        ),
        "{e}"
    );
    let far = NeckJoints {
        indices: [0, 1, 6],
        ..NeckJoints::default()
    };
    let e = patch_calibration_delta(GENOVA02, [1.0, 0.0, 0.0], &far).unwrap_err();
    assert!(
        matches!(
            e,
            IcubCalibError::TooFewValues {
                found: 6,
                needed: 6,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn refuses_a_value_that_is_not_a_number() {
    let line = delta_line(GENOVA02);
    for bad in ["abc", "nan", "inf", "1,5", "&#49;"] {
        let text = GENOVA02.replace(line, &line.replace("-10.1", bad));
        let e = patch_calibration_delta(&text, [1.0, 0.0, 0.0], &neck()).unwrap_err();
        assert_eq!(
            e,
            IcubCalibError::NotANumber {
                line: GENOVA02.lines().position(|l| l == line).unwrap() + 1,
                token: bad.into()
            }
        );
    }
    let text = GENOVA02.replace(line, &line.replace("-10.1", "<x/>"));
    let e = patch_calibration_delta(&text, [1.0, 0.0, 0.0], &neck()).unwrap_err();
    assert!(matches!(e, IcubCalibError::NotPlainText { .. }), "{e}");
}

#[test]
fn refuses_malformed_xml_with_its_line() {
    let text = GENOVA02.replacen("</group>", "", 1);
    let e = patch_calibration_delta(&text, [1.0, 0.0, 0.0], &neck()).unwrap_err();
    assert!(matches!(e, IcubCalibError::MalformedXml { .. }), "{e}");
    let cut = &GENOVA02[..GENOVA02.find("calibrationDelta").unwrap()];
    let e = patch_calibration_delta(cut, [1.0, 0.0, 0.0], &neck()).unwrap_err();
    assert!(matches!(e, IcubCalibError::MalformedXml { .. }), "{e}");
}

#[test]
fn refuses_another_parts_calibrator_unless_told() {
    let arm = GENOVA02
        .replace("name=\"head-calibrator\"", "name=\"left_arm-calibrator\"")
        .replace("Head_Calibrator", "Left_Arm_Calibrator");
    let e = patch_calibration_delta(&arm, [1.0, 0.0, 0.0], &neck()).unwrap_err();
    assert!(matches!(e, IcubCalibError::NotTheHead { .. }), "{e}");
    let any = NeckJoints {
        require_head: false,
        ..NeckJoints::default()
    };
    assert!(patch_calibration_delta(&arm, [1.0, 0.0, 0.0], &any).is_ok());
}

#[test]
fn refuses_a_bad_mapping() {
    for neck in [
        NeckJoints {
            signs: [1.0, 0.5, 1.0],
            ..NeckJoints::default()
        },
        NeckJoints {
            indices: [0, 1, 1],
            ..NeckJoints::default()
        },
    ] {
        let e = patch_calibration_delta(GENOVA02, [1.0, 0.0, 0.0], &neck).unwrap_err();
        assert!(matches!(e, IcubCalibError::BadMapping(_)), "{e}");
    }
}

#[test]
fn warns_of_unchecked_calibration_types_and_large_corrections() {
    let eyes = NeckJoints {
        indices: [0, 1, 4],
        ..NeckJoints::default()
    };
    let p = patch_calibration_delta(GENOVA02, [0.0, 12.0, 0.0], &eyes).unwrap();
    assert_eq!(
        p.warnings,
        [
            CalibWarning::LargeCorrection {
                joint: 1,
                degrees: 12.0
            },
            CalibWarning::UncheckedType {
                joint: 4,
                calibration_type: "5".into()
            },
        ]
    );
}

/// Issue 20, point 1: a joint the data cannot determine keeps its delta (or, for a run
/// measured from an applied zero, that zero's part of it); the others are corrected.
#[test]
fn an_undetermined_joint_keeps_its_delta_and_an_applied_zeros_part() {
    use crate::procedure::UndeterminedJoint;
    let mut r = report(converged(), Some([1.0, -2.0, 40.0]));
    r.undetermined =
        UndeterminedJoint::from_sigma(Joints::new(0.0, 0.0, 2.0), "from the start pose alone");
    assert_eq!(report_correction(&r, [1.0; 3]).unwrap(), [-1.0, 2.0, 0.0]);
    let zero = Joints::new(0.5, 0.0, 3.0).to_radians();
    let c = report_correction_over(&r, zero, [1.0; 3]).unwrap();
    assert!(
        (c[0] + 1.5).abs() < 1e-9 && (c[1] - 2.0).abs() < 1e-9,
        "{c:?}"
    );
    assert!(
        (c[2] + 3.0).abs() < 1e-9,
        "the applied zero's pan stays: {c:?}"
    );
    let p = patch_from_report(GENOVA02, &r, &neck()).unwrap();
    assert!(
        p.warnings
            .iter()
            .any(|w| matches!(w, CalibWarning::Undetermined { joint: 2, .. })),
        "{:?}",
        p.warnings
    );
    assert_eq!(p.new_deg[2], p.old_deg[2]);
    r.undetermined = UndeterminedJoint::from_sigma(Joints::splat(1.0), "x");
    assert!(matches!(
        report_correction(&r, [1.0; 3]),
        Err(IcubCalibError::Undetermined { .. })
    ));
}
