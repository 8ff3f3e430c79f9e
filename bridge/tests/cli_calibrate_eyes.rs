//! `headcal calibrate --eyes` as a technician runs it, against a YARP robot whose cameras
//! render the board (the in-process peer, as `yarp-peer --cameras`): the eyes' offsets
//! within their sigma of the peer's truth, the words of what it cannot know, and a refusal
//! to move eyes whose limits nobody gave.

use headcal_yarp::peer::{Cameras, Peer, PeerConfig};
use serde_json::Value;
use std::process::Command;

fn peer() -> Peer {
    Peer::start(PeerConfig {
        cameras: Some(Cameras::default()),
        ..PeerConfig::default()
    })
    .expect("the peer starts")
}

fn neck_deg(peer: &Peer) -> String {
    let o = peer.true_offsets();
    format!(
        "{},{},{}",
        o.tilt.to_degrees(),
        o.swing.to_degrees(),
        o.pan.to_degrees()
    )
}

#[test]
fn calibrate_eyes_finds_the_peers_eye_offsets_within_their_sigma() {
    let peer = peer();
    let truth = peer.scene_truth().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_headcal"))
        .args([
            "calibrate",
            "--eyes",
            "--json",
            "--yarp",
            &peer.name_server().to_string(),
            "--neck-offsets-deg",
            &neck_deg(&peer),
            "--neck-sigma-deg",
            "0.05",
            "--eye-limits-deg",
            "-30,30;-30,30;-30,30",
            "--eye-speed-deg-s",
            "30",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let v: Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    eprintln!("{v}");
    assert_eq!(v["views"], 16);
    assert_eq!(v["lost"].as_array().unwrap().len(), 0);
    for k in 0..3 {
        let got = v["offsets_deg"][k].as_f64().unwrap();
        let sigma = v["sigma_deg"][k].as_f64().unwrap();
        let want = truth.offsets[k].to_degrees();
        assert!(sigma > 0.0 && sigma < 0.1, "{v}");
        assert!(
            (got - want).abs() < 4.0 * sigma,
            "offset {k}: {got} vs {want}, sigma {sigma}"
        );
    }
    // Home again at the end: neck and eyes at zero, still.
    assert_eq!(peer.encoders(), [0.0; 6]);
    let words = v["cannot_know"].to_string();
    assert!(words.contains("relative to the head frame the neck's calibration defines"));
    assert!(
        v["export"]
            .as_str()
            .unwrap()
            .starts_with("headcal export icub")
    );
}

#[test]
fn calibrate_eyes_refuses_eyes_whose_limits_nobody_gave() {
    let peer = peer();
    let out = Command::new(env!("CARGO_BIN_EXE_headcal"))
        .args([
            "calibrate",
            "--eyes",
            "--yarp",
            &peer.name_server().to_string(),
            "--neck-offsets-deg",
            &neck_deg(&peer),
            "--neck-sigma-deg",
            "0.05",
            "--eye-speed-deg-s",
            "30",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("limits are unknown"), "{stderr}");
    assert_eq!(peer.encoders(), [0.0; 6], "nothing moved");
}

/// With the robot's own files (the iCubTestEth01 fixture of robots-configuration's layout):
/// the eye limits come from its boards' jntPosMin/jntPosMax, and --export patches its head
/// calibrator's calibrationDelta through `export icub --eye-offsets`' path.
#[test]
fn calibrate_eyes_takes_the_limits_from_the_robots_files_and_exports_through_them() {
    let peer = peer();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/robots-configuration/iCubTestEth01");
    let out = Command::new(env!("CARGO_BIN_EXE_headcal"))
        .args([
            "calibrate",
            "--eyes",
            "--yarp",
            &peer.name_server().to_string(),
            "--neck-offsets-deg",
            &neck_deg(&peer),
            "--neck-sigma-deg",
            "0.05",
            "--icub-config",
            dir.to_str().unwrap(),
            "--eye-speed-deg-s",
            "30",
            "--export",
        ])
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    for name in ["tilt", "version", "vergence"] {
        let from = format!("{name} limits from hardware/motorControl/head-eb21-j2_5-mc.xml:8");
        assert!(stderr.contains(&from), "{stderr}");
    }
    assert!(stdout.contains("what this run cannot know"), "{stdout}");
    assert!(stderr.contains("calibrationDelta"), "{stderr}");
    assert!(
        stdout.contains("calibrationDelta"),
        "the patched file: {stdout}"
    );
}
