//! `--icub-config`: the robot's own robots-configuration folder as the configuration, on
//! hand-written fixture robots in the real layouts (tests/fixtures/robots-configuration:
//! an Ethernet iCub modelled on iCubGenova11, a CAN one modelled on iCubGenova06) and
//! hand-written URDFs in the icub-models layout (tests/fixtures/icub-models).
//!
//! - `headcal model --icub-config` prints each fact with its file and line, and the chain;
//! - `headcal export icub --icub-config` patches calibrationDelta on the Ethernet head and
//!   the board's Zeros on the CAN one (a diff, every other byte kept), and `--calib` on the
//!   CAN head's calibrator is refused;
//! - `headcal serve --robot sim --icub-config` simulates that robot's head, and
//!   `headcal calibrate --connect` calibrates it;
//! - a missing or contradictory file is an error naming it.

use headcal_testkit::serve::{Bridge, assert_offsets_within, temp_dir};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_headcal");

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

fn robot(name: &str) -> PathBuf {
    fixtures().join("robots-configuration").join(name)
}

fn headcal(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .env("HEADCAL_ICUB_MODELS", fixtures().join("icub-models"))
        .output()
        .expect("run headcal")
}

/// `headcal export icub FLAG SOURCE --report REPORT` and the further arguments; FLAG is
/// `--calib` (a calibrator file) or `--icub-config` (the robot's folder).
fn export(flag: &str, source: &Path, report: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "export",
        "icub",
        flag,
        source.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    headcal(&args)
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn has(out: &str, line: &str) {
    assert!(
        out.lines().any(|l| l == line),
        "no line {line:?} in:\n{out}"
    );
}

#[test]
fn model_prints_an_ethernet_robots_facts_with_their_sources() {
    let dir = robot("iCubTestEth01");
    let o = headcal(&["model", "--icub-config", dir.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    has(&out, "portprefix /icub (icub_all.xml:3)");
    has(&out, "head_version v2.7 (iKinGazeCtrl.ini:2)");
    has(
        &out,
        "IMU device embObjIMU (hardware/inertials/head-inertial.xml:4) -> preset bno055",
    );
    has(
        &out,
        "IMU sensor head_imu_0 (hardware/inertials/head-inertial.xml:11)",
    );
    has(
        &out,
        "IMU acquisitionRate 20 ms -> 50.0 Hz (hardware/inertials/head-inertial.xml:16)",
    );
    has(
        &out,
        "IMU port /icub/head/inertials (wrappers/inertials/head-inertials_wrapper.xml:5) -> stream /icub/head/inertials/measures:o",
    );
    has(
        &out,
        "head port /icub/head (wrappers/motorControl/head-mc_wrapper.xml:5) -> YARP robot prefix /icub",
    );
    has(
        &out,
        "motor control: Ethernet (embObjMotionControl): the zero is calibrationDelta",
    );
    has(
        &out,
        "head joint 2: neck_yaw (board head-eb21-j2_5-mc joint 0; hardware/mechanicals/head-eb21-j2_5-mec.xml:7), limits [-20, 20] deg (hardware/motorControl/head-eb21-j2_5-mc.xml:8)",
    );
    has(
        &out,
        "neck joints neck_pitch, neck_roll, neck_yaw at head indices [0, 1, 2]",
    );
    has(
        &out,
        "calibrator parametricCalibratorEth (calibrators/head-calib.xml:4)",
    );
    has(
        &out,
        "calibrationDelta 1.5 0 -2 -6 -6 -10 (calibrators/head-calib.xml:18)",
    );
    // The eyes (issue 21): tilt at the joint, the eye motors one by one, coupled as the
    // board's mechanicals say.
    has(
        &out,
        "eyes tilt, version, vergence at head indices [3, 4, 5]: calibrationType 12 5 5 (the delta acts at the joint; the delta acts at the motor; the delta acts at the motor)",
    );
    has(
        &out,
        "eyes version = 0.5 m4 + 0.5 m5, vergence = -1 m4 + 1 m5 (matrixM2J, hardware/mechanicals/head-eb21-j2_5-mec.xml:11)",
    );
    assert!(
        out.lines().any(|l| l.starts_with("URDF ")
            && l.contains("robots/iCubTestEth01/model.urdf")
            && l.contains("named after the robot, iCubTestEth01")),
        "{out}"
    );
    // The limits the bridge uses: the URDF's shrunk, cut to the boards' less the margin.
    has(
        &out,
        "limits headcal uses (encoder displacement: the URDF's shrunk, within the boards' jntPosMin/jntPosMax less 2 deg): min tilt -18.00, swing -13.00, pan -18.00, max tilt 15.00, swing 13.00, pan 18.00 deg",
    );
    // Then the chain of that URDF: the paper's form (tilt about +y).
    has(
        &out,
        "tilt  neck_pitch   axis in chest at zero       +y  URDF range [-40.0, 22.0] deg",
    );
}

#[test]
fn model_prints_a_can_robots_zeros_and_says_its_delta_is_not_applied() {
    let dir = robot("iCubTestCan01");
    let o = headcal(&["model", "--icub-config", dir.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    has(
        &out,
        "IMU device xsensmtx (hardware/inertials/head-inertial.xml:4) -> preset xsens-mtx",
    );
    has(
        &out,
        "IMU rate: the preset's 100 Hz (the device's file gives none)",
    );
    has(
        &out,
        "head board canmotioncontrol (hardware/motorControl/head-cfw2_can0-mc.xml:5)",
    );
    has(
        &out,
        "motor control: CAN (canmotioncontrol): the zero is the board's Zeros",
    );
    has(
        &out,
        "calibrationDelta 0 0 0 0 0 0 (calibrators/head-calib.xml:15) (not applied by a CAN head)",
    );
    has(
        &out,
        "Zeros of board head_mc: 180.5 -179.2 177.7 180 -45 0 (hardware/mechanicals/head-cfw2_can0-mec.xml:9)",
    );
    // Its URDF reverses the tilt.
    has(
        &out,
        "tilt  neck_pitch   axis in chest at zero       -y  URDF range [-40.0, 22.0] deg",
    );
}

/// A converged report with these offsets (degrees), as `headcal calibrate --json` prints.
fn report(dir: &Path, offsets_deg: [f64; 3]) -> PathBuf {
    let o = offsets_deg.map(f64::to_radians);
    let r = serde_json::json!({"report": {
        "method": "designed",
        "verdict": {"status": "converged", "reason": "fits the model"},
        "offsets": {"tilt": o[0], "swing": o[1], "pan": o[2]},
        "iterations": 1, "moves": 1, "samples": 1, "rejected_samples": 0,
        "robot_seconds": 1.0, "residual_history": [], "poses": []
    }});
    let path = dir.join("report.json");
    std::fs::write(&path, r.to_string()).unwrap();
    path
}

/// The lines that differ between two texts (same line count).
fn changed_lines(a: &str, b: &str) -> Vec<usize> {
    let (a, b): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
    assert_eq!(a.len(), b.len());
    (0..a.len())
        .filter(|&i| a[i] != b[i])
        .map(|i| i + 1)
        .collect()
}

#[test]
fn export_patches_the_zeros_of_a_can_head_and_the_delta_of_an_ethernet_one() {
    let tmp = temp_dir("icub-export");
    let report = report(&tmp, [2.0, -1.0, 0.5]);
    // CAN: the board's Zeros, in the mechanicals file the board includes.
    let dir = robot("iCubTestCan01");
    let mec = dir.join("hardware/mechanicals/head-cfw2_can0-mec.xml");
    let out_file = tmp.join("mec.xml");
    let o = export(
        "--icub-config",
        &dir,
        &report,
        &["-o", out_file.to_str().unwrap()],
    );
    let (diff, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("a CAN head (canmotioncontrol"), "{err}");
    let before = std::fs::read_to_string(&mec).unwrap();
    let after = std::fs::read_to_string(&out_file).unwrap();
    assert_eq!(changed_lines(&before, &after), [9]);
    // new = old - theta0 (degrees), like calibrationDelta.
    assert!(
        after.contains(
            "<param name=\"Zeros\">            178.50        -178.20        177.20        180.00 "
        ),
        "{after}"
    );
    assert!(diff.contains("+        <param name=\"Zeros\">"), "{diff}");
    // The same robot's calibrator through --calib: refused, saying why.
    let o = export(
        "--calib",
        &dir.join("calibrators/head-calib.xml"),
        &report,
        &[],
    );
    let (_, err) = text(&o);
    assert!(!o.status.success());
    assert!(err.contains("this robot's head is CAN"), "{err}");
    assert!(err.contains("--icub-config"), "{err}");

    // Ethernet: the calibrator's calibrationDelta.
    let dir = robot("iCubTestEth01");
    let calib = dir.join("calibrators/head-calib.xml");
    let out_file = tmp.join("calib.xml");
    let o = export(
        "--icub-config",
        &dir,
        &report,
        &["-o", out_file.to_str().unwrap()],
    );
    let (_, err) = text(&o);
    assert!(o.status.success(), "{err}");
    let before = std::fs::read_to_string(&calib).unwrap();
    let after = std::fs::read_to_string(&out_file).unwrap();
    assert_eq!(changed_lines(&before, &after), [18]);
    assert!(
        after.contains("\"calibrationDelta\">     -0.5         1          -2.5 "),
        "{after}"
    );
    // The same file through --calib, inside its Ethernet robot's folder: the same patch.
    let o = export("--calib", &calib, &report, &[]);
    let (stdout, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert_eq!(stdout, after);
}

/// Copies a fixture robot into a temp folder, to break it.
fn copy(name: &str, tag: &str) -> PathBuf {
    fn rec(from: &Path, to: &Path) {
        std::fs::create_dir_all(to).unwrap();
        for e in std::fs::read_dir(from).unwrap() {
            let e = e.unwrap();
            let t = to.join(e.file_name());
            if e.file_type().unwrap().is_dir() {
                rec(&e.path(), &t);
            } else {
                std::fs::copy(e.path(), t).unwrap();
            }
        }
    }
    let to = temp_dir(tag).join(name);
    rec(&robot(name), &to);
    to
}

#[test]
fn missing_and_contradictory_files_are_named() {
    let dir = copy("iCubTestEth01", "icub-broken");
    let model = |d: &Path| {
        let o = headcal(&["model", "--icub-config", d.to_str().unwrap()]);
        assert!(!o.status.success());
        text(&o).1
    };
    std::fs::remove_file(dir.join("hardware/inertials/head-inertial.xml")).unwrap();
    let err = model(&dir);
    assert!(
        err.contains("hardware/inertials/head-inertial.xml: the head's IMU"),
        "{err}"
    );
    let dir = copy("iCubTestEth01", "icub-broken2");
    let calib = dir.join("calibrators/head-calib.xml");
    let t = std::fs::read_to_string(&calib).unwrap();
    std::fs::write(
        &calib,
        t.replace(
            "<param name=\"target\">head-mc_remapper",
            "<param name=\"target\">torso-mc_remapper",
        ),
    )
    .unwrap();
    let err = model(&dir);
    assert!(
        err.contains("calibrators/head-calib.xml, line 22 contradicts wrappers/motorControl/head-mc_wrapper.xml"),
        "{err}"
    );
    let dir = copy("iCubTestCan01", "icub-broken3");
    let mec = dir.join("hardware/mechanicals/head-cfw2_can0-mec.xml");
    let t = std::fs::read_to_string(&mec).unwrap();
    std::fs::write(&mec, t.replace("name=\"Zeros\"", "name=\"Offsets\"")).unwrap();
    let err = model(&dir);
    assert!(
        err.contains("hardware/motorControl/head-cfw2_can0-mc.xml, line 5: the CAN board \"head_mc\" has no <param name=\"Zeros\">"),
        "{err}"
    );
    // No URDF of that robot anywhere: say what to provide.
    let o = Command::new(BIN)
        .args([
            "model",
            "--icub-config",
            robot("iCubTestCan01").to_str().unwrap(),
        ])
        .env("HEADCAL_ICUB_MODELS", temp_dir("no-models"))
        .env("HOME", temp_dir("no-home"))
        .env_remove("XDG_CACHE_HOME")
        .env_remove("YARP_DATA_DIRS")
        .output()
        .unwrap();
    let err = text(&o).1;
    assert!(err.contains("no URDF for robot iCubTestCan01"), "{err}");
    assert!(err.contains("[model] urdf"), "{err}");
}

/// `serve --robot sim --icub-config`: the simulated head is that robot's (its URDF's chain,
/// its IMU preset and rate), and the bridge's client calibrates it.
#[test]
fn serve_simulates_and_calibrates_the_robot_its_files_describe() {
    // The bridge's child inherits this; every test of this file sets the same value.
    // SAFETY: set before any thread of this test reads the environment; no other test in
    // this file changes it.
    unsafe { std::env::set_var("HEADCAL_ICUB_MODELS", fixtures().join("icub-models")) };
    let config = temp_dir("icub-serve").join("robot.toml");
    std::fs::write(
        &config,
        format!(
            "icub_config = {:?}\n[sim]\nseed = 5\n",
            robot("iCubTestEth01").display().to_string()
        ),
    )
    .unwrap();
    let bridge = Bridge::start(
        BIN,
        &["--config", config.to_str().unwrap(), "--time-scale", "20"],
    );
    let lines = bridge.lines.lock().unwrap().join("\n");
    assert!(
        lines.contains("headcal: robot: iCubTestEth01 head (Sim)"),
        "{lines}"
    );
    assert!(
        lines.contains("headcal: icub-config: robot iCubTestEth01 from"),
        "{lines}"
    );
    assert!(
        lines.contains("IMU embObjIMU -> bno055 at 50 Hz"),
        "{lines}"
    );
    let mut ws = bridge.connect();
    let hello = ws.hello("observe", None);
    assert_eq!(hello["imu_preset"], "bno055", "{hello}");
    assert_eq!(hello["robot"]["imu_rate_hz"], 50.0, "{hello}");
    drop(ws);
    let truth = bridge.truth_offsets();
    let out = bridge.calibrate(&["--method", "designed", "--samples", "50", "--json"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let r = &v["report"];
    assert_eq!(r["verdict"]["status"], "converged", "{r}");
    assert_offsets_within(r, truth, 4.0, 0.087f64.to_radians());
}

/// The eyes' coupling (issue 21): what the export needs is read from the robot's files,
/// never assumed; where it is missing or malformed, the line says which file.
#[test]
fn the_eyes_coupling_is_read_never_assumed() {
    let eyes_line = |d: &Path| {
        let o = headcal(&["model", "--icub-config", d.to_str().unwrap()]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{err}");
        out.lines()
            .filter(|l| l.starts_with("eyes"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    let mec = "hardware/mechanicals/head-eb21-j2_5-mec.xml";
    // Another robot's coupling: vergence = (m5 - m4) / 2 (iCubMoscow01's).
    let dir = copy("iCubTestEth01", "eyes-half");
    let t = std::fs::read_to_string(dir.join(mec)).unwrap();
    std::fs::write(
        dir.join(mec),
        t.replace("-1.000   +1.000", "-0.500   0.500"),
    )
    .unwrap();
    let l = eyes_line(&dir);
    assert!(l.contains("vergence = -0.5 m4 + 0.5 m5"), "{l}");
    // No coupling given, and the eye motors calibrated one by one: said, naming the board.
    let dir = copy("iCubTestEth01", "eyes-none");
    let t = std::fs::read_to_string(dir.join(mec)).unwrap();
    std::fs::write(dir.join(mec), t.replace("matrixM2J", "matrixJ2M")).unwrap();
    let l = eyes_line(&dir);
    assert!(
        l.contains(mec) && l.contains("no COUPLINGS matrixM2J") && l.contains("head-eb21-j2_5-mc"),
        "{l}"
    );
    // A matrix that is not square: the file and line.
    let dir = copy("iCubTestEth01", "eyes-bad");
    let t = std::fs::read_to_string(dir.join(mec)).unwrap();
    std::fs::write(dir.join(mec), t.replace("-1.000   +1.000", "-1.000")).unwrap();
    let o = headcal(&["model", "--icub-config", dir.to_str().unwrap()]);
    let (_, err) = text(&o);
    assert!(!o.status.success());
    assert!(
        err.contains(&format!("{mec}, line 11")) && err.contains("square"),
        "{err}"
    );
}

/// `export icub --eye-offsets` (issue 21): the eyes' offsets into joints 3-5's
/// calibrationDelta through the coupling the robot declares; only that line changes; a
/// CAN head is refused.
#[test]
fn the_eyes_offsets_are_exported_through_the_robots_own_coupling() {
    let tmp = temp_dir("eyes-export");
    let dir = robot("iCubTestEth01");
    let out_file = tmp.join("calib.xml");
    let o = headcal(&[
        "export",
        "icub",
        "--icub-config",
        dir.to_str().unwrap(),
        "--eye-offsets",
        "1,2,1",
        "-o",
        out_file.to_str().unwrap(),
    ]);
    let (_, err) = text(&o);
    assert!(o.status.success(), "{err}");
    let before = std::fs::read_to_string(dir.join("calibrators/head-calib.xml")).unwrap();
    let after = std::fs::read_to_string(&out_file).unwrap();
    assert_eq!(changed_lines(&before, &after), [18]);
    // Tilt at the joint: -6 - 1. The motors: version 2 and vergence 1 with version =
    // (m4 + m5)/2, vergence = m5 - m4 are m4 1.5, m5 2.5 short: -6 - 1.5, -10 - 2.5.
    let deltas: Vec<f64> = after
        .lines()
        .nth(17)
        .unwrap()
        .split('>')
        .nth(1)
        .unwrap()
        .split('<')
        .next()
        .unwrap()
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    assert_eq!(deltas, [1.5, 0.0, -2.0, -7.0, -7.5, -12.5]);
    assert!(err.contains("eye motor 4"), "{err}");
    // A CAN head: refused, saying where its zero is.
    let o = headcal(&[
        "export",
        "icub",
        "--icub-config",
        robot("iCubTestCan01").to_str().unwrap(),
        "--eye-offsets",
        "1,2,1",
    ]);
    let (_, err) = text(&o);
    assert!(!o.status.success());
    assert!(err.contains("a CAN head") && err.contains("Zeros"), "{err}");
    // Without the robot's files the coupling is unknown: refused, saying what to give.
    let o = headcal(&[
        "export",
        "icub",
        "--calib",
        "x.xml",
        "--eye-offsets",
        "1,2,1",
    ]);
    let (_, err) = text(&o);
    assert!(!o.status.success());
    assert!(err.contains("--eye-offsets needs --icub-config"), "{err}");
}
