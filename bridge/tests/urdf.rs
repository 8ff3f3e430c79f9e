//! The bridge on an official iCub URDF (icub-models 3.2.0, fetched by scripts/setup.sh into
//! a cache; skipped with a message when absent, failing under HEADCAL_E2E_REQUIRED=1):
//! `headcal model` prints the up direction the URDF's own kinematics give, `headcal serve
//! --robot sim --config` simulates that head inside its limits and a calibration through the
//! protocol recovers its offsets; a real robot's link refuses to start without a model.

use headcal_core::rng::Rng;
use headcal_testkit::icub::{PlainFk, ROBOTS, models, models_dir};
use headcal_testkit::serve::{Bridge, joints, temp_dir};
use nalgebra::Vector3;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_headcal");

fn model_urdf(robot: &str) -> Option<PathBuf> {
    Some(models_dir()?.join(ROBOTS).join(robot).join("model.urdf"))
}

#[test]
fn headcal_model_prints_the_up_direction_of_the_urdfs_own_kinematics() {
    let Some(dir) = models_dir() else { return };
    let mut rng = Rng::new(5);
    let mut seen = 0;
    for (robot, text) in models(&dir) {
        let fk = PlainFk::new(&text);
        if !fk.has_joint("neck_pitch") {
            continue;
        }
        let path = dir.join(ROBOTS).join(&robot).join("model.urdf");
        let q = [0, 1, 2].map(|_| rng.uniform(-1.5, 1.5));
        let at = format!("--at={},{},{}", q[0], q[1], q[2]);
        let out = Command::new(BIN)
            .args(["model", "--urdf", path.to_str().unwrap(), &at, "--json"])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{robot}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        let up: Vec<f64> = v["up"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let imu = v["imu_link"].as_str().unwrap();
        let angles: BTreeMap<&str, f64> = ["neck_pitch", "neck_roll", "neck_yaw"]
            .into_iter()
            .zip(q)
            .collect();
        let want = fk.rotation(imu, &angles).transpose() * Vector3::z();
        let err = (Vector3::new(up[0], up[1], up[2]) - want).norm();
        assert!(err < 1e-9, "{robot}: {err:e}");
        assert!(v["paper_form"].is_null(), "{robot}: {}", v["paper_form"]);
        seen += 1;
    }
    assert_eq!(seen, 14);
    // The text form names the joints, their axes and the limits.
    let path = dir.join(ROBOTS).join("iCubGazeboV2_5/model.urdf");
    let out = Command::new(BIN)
        .args(["model", "--urdf", path.to_str().unwrap()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "neck_pitch",
        "axis in chest at zero       -x",
        "min tilt -33.00",
        "10.0 deg/s",
    ] {
        assert!(text.contains(needle), "{needle:?} in:\n{text}");
    }
    // A bad chain is a clear error.
    let out = Command::new(BIN)
        .args([
            "model",
            "--urdf",
            path.to_str().unwrap(),
            "--joints",
            "neck_roll,neck_pitch,neck_yaw",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("chain order"));
}

#[test]
fn a_real_robot_link_refuses_to_start_without_a_model_and_limits() {
    let out = Command::new(BIN)
        .args([
            "serve",
            "--robot",
            "yarp",
            "--listen",
            "127.0.0.1:0",
            "--no-record",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("[model] urdf") && err.contains("[limits.min]"),
        "{err}"
    );
    // The chain alone is not enough: the limits too.
    let dir = temp_dir("urdf-yarp");
    let cfg = dir.join("robot.toml");
    std::fs::write(&cfg, "mount = [[-1.0,0.0,0.0],[0.0,-1.0,0.0],[0.0,0.0,1.0]]\n[joints]\naxes = [\"y\", \"x\", \"z\"]\n").unwrap();
    let out = Command::new(BIN)
        .args([
            "serve",
            "--robot",
            "yarp",
            "--listen",
            "127.0.0.1:0",
            "--no-record",
            "--config",
            cfg.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && !err.contains("[model] urdf") && err.contains("[limits.min]"),
        "{err}"
    );
}

fn write_config(name: &str, body: &str) -> PathBuf {
    let dir = temp_dir(name);
    let path = dir.join("robot.toml");
    std::fs::write(&path, body).unwrap();
    path
}

#[test]
fn limits_past_the_urdfs_are_refused() {
    let Some(urdf) = model_urdf("iCubGazeboV2_7") else {
        return;
    };
    let cfg = write_config(
        "urdf-limits",
        &format!(
            "[model]\nurdf = {:?}\n[limits.min]\ntilt = -0.5\nswing = -0.2\npan = -0.5\n[limits.max]\ntilt = 0.4\nswing = 0.2\npan = 0.5\n",
            urdf.to_str().unwrap()
        ),
    );
    let out = Command::new(BIN)
        .args(["serve", "--print-config", "--config", cfg.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("neck_pitch"), "{err}");
}

#[test]
fn a_simulated_urdf_head_calibrates_through_the_bridge_inside_its_limits() {
    let Some(urdf) = model_urdf("iCubGazeboV2_5") else {
        return;
    };
    let cfg = write_config(
        "urdf-sim",
        &format!(
            "[model]\nurdf = {:?}\n[sim]\nseed = 11\n",
            urdf.to_str().unwrap()
        ),
    );
    let bridge = Bridge::start(
        BIN,
        &["--config", cfg.to_str().unwrap(), "--time-scale", "20"],
    );
    let lines = bridge.lines.lock().unwrap().join("\n");
    assert!(
        lines.contains("headcal: model: chain from") && lines.contains("limits (URDF)"),
        "{lines}"
    );
    let mut ws = bridge.connect();
    let hello = ws.hello("observe", None);
    let robot = &hello["robot"];
    assert_eq!(robot["head"]["axes"], json!(["-x", "z", "y"]), "{robot}");
    let max = joints(&robot["limits"]["max"]);
    assert!((max[0].to_degrees() - 15.0).abs() < 1e-5, "{robot}");
    assert!((joints(&robot["speed_limit"])[0].to_degrees() - 10.0).abs() < 1e-9);
    let out = bridge.calibrate(&["--method", "designed", "--samples", "10", "--json"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        matches!(out.status.code(), Some(0 | 3)),
        "calibrate failed: {stderr}"
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON report");
    let report = &v["report"];
    let (found, sigma, truth) = (
        joints(&report["offsets"]),
        joints(&report["sigma"]),
        bridge.truth_offsets(),
    );
    for i in 0..3 {
        assert!(
            truth[i].abs() <= 5f64.to_radians() + 1e-12,
            "the truth stays within max_offset"
        );
        let tol = 4.0 * sigma[i] + 0.0015;
        assert!(
            (found[i] - truth[i]).abs() <= tol,
            "joint {i}: {} vs {} (sigma {})",
            found[i],
            truth[i],
            sigma[i]
        );
    }
    let (lo, hi) = (
        joints(&robot["limits"]["min"]),
        joints(&robot["limits"]["max"]),
    );
    for pose in report["poses"].as_array().unwrap() {
        let e = joints(&pose["encoders"]);
        for (i, v) in e.iter().enumerate() {
            assert!(*v >= lo[i] - 1e-9 && *v <= hi[i] + 1e-9, "{pose}");
        }
    }
}

#[test]
fn the_old_defaults_on_a_urdf_head_fail_the_chain_check_and_name_the_joint() {
    for robot in ["iCubGazeboV2_5", "iCubGazeboV2_7"] {
        old_defaults_on(robot);
    }
}

fn old_defaults_on(robot: &str) {
    let Some(urdf) = model_urdf(robot) else {
        return;
    };
    // The simulator moves the official v2.5 head; headcal is told the paper's chain.
    let cfg = write_config(
        "urdf-old-defaults",
        &format!("[sim]\nseed = 4\nurdf = {:?}\n", urdf.to_str().unwrap()),
    );
    let bridge = Bridge::start(
        BIN,
        &["--config", cfg.to_str().unwrap(), "--time-scale", "20"],
    );
    let out = bridge.calibrate(&["--method", "designed", "--samples", "10", "--json"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON report");
    let report = &v["report"];
    assert_eq!(report["verdict"]["status"], "failed", "{report}");
    let reason = report["verdict"]["reason"].as_str().unwrap();
    assert!(reason.starts_with("chain check: "), "{reason}");
    eprintln!("{robot}: {reason}");
    let check = &report["chain_check"];
    assert_eq!(check["passed"], false);
    let wrong: Vec<&str> = check["joints"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["finding"] != "agrees")
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    // v2.5: the tilt runs the other way; v2.7: the IMU frame is turned too, upside down
    // against the paper's mount, which the start pose already shows.
    let named = if robot == "iCubGazeboV2_5" {
        wrong == ["neck_pitch"]
            && reason.contains("neck_pitch by +3.0° turned the IMU the other way")
    } else {
        wrong.is_empty() && reason.contains("mount") && reason.contains("nothing moved")
    };
    assert!(named, "{robot}: {check}");
    // Nothing but a few degrees of probing moved the head.
    for f in check["joints"].as_array().unwrap() {
        assert!(
            f["step"].as_f64().unwrap().abs() <= 3f64.to_radians() + 1e-9,
            "{f}"
        );
    }
    assert!(report["poses"].as_array().unwrap().is_empty());
}
