//! `headcal serve --robot yarp --icub-config DIR` against the YARP test peer: the bridge
//! takes its ports (`/icub/head`, `/icub/head/inertials/measures:o`), IMU preset and rate and
//! chain from the fixture robot's own files (tests/fixtures/robots-configuration/iCubTestEth01
//! and its hand-written URDF in tests/fixtures/icub-models), and `headcal calibrate
//! --connect` calibrates the head the peer simulates from that URDF.

use headcal_core::urdf::ChainSpec;
use headcal_testkit::serve::assert_offsets_within;
use headcal_yarp::bottle::Generation;
use headcal_yarp::peer::{Peer, PeerConfig, urdf_head};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::channel;
use std::time::Duration;

const HEADCAL: &str = env!("CARGO_BIN_EXE_headcal");

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

/// Kills the bridge when the test ends, however it ends.
struct Kill(Child);

impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn serve_over_yarp_takes_the_robots_own_ports_imu_and_chain() {
    let models = fixtures().join("icub-models");
    let urdf = models.join("robots/iCubTestEth01/model.urdf");
    let head = urdf_head(&urdf, &ChainSpec::default()).expect("the fixture URDF reads");
    let peer = Peer::start(PeerConfig {
        generation: Generation::V4,
        head: head.model,
        offsets: headcal_core::Joints::parse_degrees("3.4,-2.6,4.1").unwrap(),
        // The bno055 preset's noise, at the robot's acquisitionRate (20 ms).
        accel_std: 0.0146,
        imu_period: Duration::from_millis(20),
        seed: 3,
        ..PeerConfig::default()
    })
    .expect("the peer starts on 127.0.0.1");
    let truth = peer.true_offsets().to_array();
    let dir = std::env::temp_dir().join(format!("headcal-icub-yarp-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("robot.toml");
    // Only what the robot's files cannot say: where the name server is, and a faster
    // speed so the test is short.
    std::fs::write(
        &config,
        format!(
            "speed_limit = {{ tilt = 1.0, swing = 1.0, pan = 1.0 }}\n[link]\nname_server = \"{}\"\n",
            peer.name_server()
        ),
    )
    .unwrap();
    let robot = fixtures().join("robots-configuration/iCubTestEth01");
    let mut child = Command::new(HEADCAL)
        .args([
            "serve",
            "--robot",
            "yarp",
            "--listen",
            "127.0.0.1:0",
            "--no-record",
        ])
        .arg("--config")
        .arg(&config)
        .arg("--icub-config")
        .arg(&robot)
        .env("HEADCAL_ICUB_MODELS", &models)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start headcal serve");
    let stdout = child.stdout.take().unwrap();
    let _kill = Kill(child);
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let mut seen = Vec::new();
    let (mut addr, mut token) = (None, None);
    while addr.is_none() || token.is_none() {
        let line = rx
            .recv_timeout(Duration::from_secs(30))
            .unwrap_or_else(|_| panic!("the bridge did not start: {seen:#?}"));
        if let Some(a) = line.strip_prefix("headcal: listening on ") {
            addr = Some(a.trim().to_string());
        }
        if let Some(t) = line.strip_prefix("headcal: control token ") {
            token = Some(t.trim().to_string());
        }
        seen.push(line);
    }
    let all = seen.join("\n");
    assert!(
        all.contains("robot /icub, looking for the head's ports"),
        "{all}"
    );
    assert!(all.contains("IMU /icub/head/inertials/measures:o"), "{all}");
    assert!(all.contains("IMU embObjIMU -> bno055 at 50 Hz"), "{all}");
    let out = Command::new(HEADCAL)
        .args(["calibrate", "--connect"])
        .arg(format!("ws://{}/ws", addr.unwrap()))
        .args([
            "--token",
            &token.unwrap(),
            "--method",
            "designed",
            "--samples",
            "20",
            "--json",
        ])
        .output()
        .expect("run headcal calibrate");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "calibrate failed: {err}");
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON report");
    let r = &v["report"];
    assert_eq!(r["chain_check"]["passed"], true, "{r}");
    assert_offsets_within(r, truth, 4.0, 0.087f64.to_radians());
}
