//! `icubEyes.ini`: the fixture written here in the real layout, every error naming the file
//! and key, the projection's Jacobian and inverse, and (when a checkout is given) every
//! robot's own file in robots-configuration.

use headcal_core::eyes::{BoardSpec, IniError, Intrinsics, parse_eyes_ini};
use nalgebra::Vector3;

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

const FIXTURE: &str = include_str!("fixtures/eyes/icubEyes.ini");

#[test]
fn the_fixture_parses_to_its_numbers() {
    let c = parse_eyes_ini("icubEyes.ini", FIXTURE).unwrap();
    assert_eq!(c.left.width, 320);
    assert_eq!(c.left.height, 240);
    assert_eq!(c.left.fx, 219.0);
    assert_eq!(c.left.cy, 110.0);
    assert_eq!(c.left.k1, -0.43);
    assert_eq!(c.left.p2, -0.0005);
    assert_eq!(c.right.fx, 221.5);
    assert_eq!(c.right.k2, 0.155);
    assert_eq!(c.board, Some(BoardSpec::icub()));
}

fn error(text: &str) -> IniError {
    parse_eyes_ini("robots/iCubX/icubEyes.ini", text).unwrap_err()
}

#[test]
fn a_missing_group_is_named() {
    let text = FIXTURE.replace("[CAMERA_CALIBRATION_LEFT]", "[SOMETHING_ELSE]");
    let e = error(&text);
    assert!(
        matches!(&e, IniError::MissingGroup { group, .. } if group == "CAMERA_CALIBRATION_LEFT")
    );
    let s = e.to_string();
    assert!(
        s.contains("robots/iCubX/icubEyes.ini") && s.contains("CAMERA_CALIBRATION_LEFT"),
        "{s}"
    );
}

#[test]
fn a_missing_key_is_named_with_its_group() {
    let text = FIXTURE.replace("fx 221.5\n", "");
    let s = error(&text).to_string();
    assert!(
        s.contains("[CAMERA_CALIBRATION_RIGHT] has no key fx"),
        "{s}"
    );
    assert!(s.starts_with("robots/iCubX/icubEyes.ini"), "{s}");
}

#[test]
fn a_bad_number_says_what_was_found() {
    let s = error(&FIXTURE.replace("k1 -0.43", "k1 minus")).to_string();
    assert!(
        s.contains("[CAMERA_CALIBRATION_LEFT] k1 = \"minus\""),
        "{s}"
    );
    let s = error(&FIXTURE.replace("fx 219.0", "fx -219.0")).to_string();
    assert!(s.contains("fx") && s.contains("positive"), "{s}");
    let s = error(&FIXTURE.replace("w  320", "w  0")).to_string();
    assert!(s.contains("] w = \"0\""), "{s}");
}

#[test]
fn a_file_without_a_board_group_still_gives_the_cameras() {
    let cut = FIXTURE
        .find("[CAMERA_CALIBRATION_CONFIGURATION_LEFT]")
        .unwrap();
    let c = parse_eyes_ini("f", &FIXTURE[..cut]).unwrap();
    assert_eq!(c.board, None);
    assert_eq!(c.left.fx, 219.0);
    let s = error(&FIXTURE.replace("numPatternInnerCornersY     6\npatternSquareSideLength     25\noutputFilename              /tmp/results.ini\noutputGroupname             CAMERA_CALIBRATION_LEFT", "numPatternInnerCornersY     6\noutputFilename              /tmp/results.ini\noutputGroupname             CAMERA_CALIBRATION_LEFT")).to_string();
    assert!(
        s.contains("[CAMERA_CALIBRATION_CONFIGURATION_LEFT] has no key patternSquareSideLength"),
        "{s}"
    );
}

#[test]
fn contradictions_are_refused() {
    let s = error(&FIXTURE.replace("cx 165.25", "cx 400")).to_string();
    assert!(s.contains("outside the 320x240 image"), "{s}");
    let text = FIXTURE.replacen(
        "numPatternInnerCornersX     8\nnumPatternInnerCornersY     6\npatternSquareSideLength     25\noutputFilename              /tmp/results.ini\noutputGroupname             CAMERA_CALIBRATION_RIGHT",
        "numPatternInnerCornersX     9\nnumPatternInnerCornersY     6\npatternSquareSideLength     25\noutputFilename              /tmp/results.ini\noutputGroupname             CAMERA_CALIBRATION_RIGHT",
        1,
    );
    let s = error(&text).to_string();
    assert!(
        s.contains("the left board (8x6, 25 mm) and the right board (9x6, 25 mm) differ"),
        "{s}"
    );
    let s = error(&FIXTURE.replace("h 240\nfx 221.5", "h 240\nh 480\nfx 221.5")).to_string();
    assert!(s.contains("h is given twice"), "{s}");
    let s = error(&FIXTURE.replacen("pinhole", "fisheye", 1)).to_string();
    assert!(s.contains("only pinhole"), "{s}");
}

#[test]
fn the_projection_jacobian_matches_finite_differences() {
    let cam = Intrinsics::icub_genova11_left();
    for p in [
        Vector3::new(0.1, -0.05, 0.5),
        Vector3::new(-0.25, 0.2, 0.6),
        Vector3::new(0.0, 0.0, 0.4),
    ] {
        let (_, j) = cam.project_with_jacobian(&p).unwrap();
        let h = 1e-7;
        for k in 0..3 {
            let mut a = p;
            let mut b = p;
            a[k] += h;
            b[k] -= h;
            let fd = (cam.project(&a).unwrap() - cam.project(&b).unwrap()) / (2.0 * h);
            assert!(
                (fd - j.column(k)).norm() < 1e-4,
                "{k}: {fd} {}",
                j.column(k)
            );
        }
    }
}

#[test]
fn unprojection_inverts_projection_over_the_whole_image() {
    let cam = Intrinsics::icub_genova11_right();
    for v in (0..240).step_by(7) {
        for u in (0..320).step_by(7) {
            let n = cam.unproject(u as f64, v as f64).expect("converges");
            let back = cam.project(&Vector3::new(n.x, n.y, 1.0)).unwrap();
            assert!((back.x - u as f64).abs() < 1e-6 && (back.y - v as f64).abs() < 1e-6);
        }
    }
    assert!(cam.project(&Vector3::new(0.0, 0.0, -1.0)).is_none());
}

/// Every robot's `icubEyes.ini` in a robots-configuration checkout (`HEADCAL_ROBOTS_CONFIGURATION`)
/// parses, or is refused for a reason named (the file and key).
#[test]
fn every_robots_own_file_parses_or_is_refused_by_name() {
    // robots-configuration is in no package registry, so neither the set-up nor CI has it:
    // this runs by hand against a checkout (20 of 20 robots parsed at f3caa03b).
    let Some(dir) = std::env::var_os("HEADCAL_ROBOTS_CONFIGURATION") else {
        eprintln!("skipped: set HEADCAL_ROBOTS_CONFIGURATION to a robots-configuration checkout");
        return;
    };
    let dir = std::path::PathBuf::from(dir);
    let mut parsed = 0;
    let mut refused = Vec::new();
    for robot in std::fs::read_dir(&dir).unwrap().flatten() {
        let path = robot.path().join("icubEyes.ini");
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let name = path.display().to_string();
        match parse_eyes_ini(&name, &text) {
            Ok(c) => {
                parsed += 1;
                assert!(c.left.fx > 100.0 && c.right.fx > 100.0, "{name}");
                assert!(c.left.k1 < 0.0, "{name}: barrel distortion expected");
            }
            Err(e) => {
                let s = e.to_string();
                assert!(s.starts_with(&name), "{s}");
                refused.push(s);
            }
        }
    }
    eprintln!("parsed {parsed}; refused {}: {refused:#?}", refused.len());
    assert!(refused.is_empty(), "{refused:#?}");
    assert!(parsed >= 10, "only {parsed} files parsed");
    let genova11 = dir.join("iCubGenova11/icubEyes.ini");
    let c = parse_eyes_ini("g11", &std::fs::read_to_string(genova11).unwrap()).unwrap();
    assert_eq!(c.left, Intrinsics::icub_genova11_left());
    assert_eq!(c.right, Intrinsics::icub_genova11_right());
    assert_eq!(c.board, Some(BoardSpec::icub()));
}
