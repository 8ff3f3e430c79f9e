//! The `yarp-peer` program (the test peer of `headcal_yarp::peer` as a process, for trying
//! `headcal serve --robot yarp` without a robot): what it prints, that a [`YarpLink`]
//! reads its head, its fault commands on stdin, and with `--urdf` the head of an official
//! iCub model (held against a plain forward kinematics of the URDF, not headcal's own).

use headcal_core::Joints;
use headcal_testkit::icub::{PlainFk, ROBOTS, models_dir};
use headcal_yarp::{HeadSpec, LinkError, YarpConfig, YarpLink};
use nalgebra::Vector3;
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

const PEER: &str = env!("CARGO_BIN_EXE_yarp-peer");

/// The running program, killed when dropped.
struct Program {
    child: Child,
    stdin: ChildStdin,
    lines: Receiver<String>,
}

impl Program {
    fn start(args: &[&str]) -> Program {
        let mut child = Command::new(PEER)
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("start yarp-peer");
        let stdout = child.stdout.take().expect("stdout");
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let stdin = child.stdin.take().expect("stdin");
        Program {
            child,
            stdin,
            lines,
        }
    }

    /// The rest of the next line that starts with `prefix` (others are skipped).
    fn wait_for(&self, prefix: &str) -> String {
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let line = self
                .lines
                .recv_timeout(left)
                .unwrap_or_else(|_| panic!("yarp-peer printed no line starting {prefix:?}"));
            if let Some(rest) = line.strip_prefix(prefix) {
                return rest.trim().to_string();
            }
        }
    }

    /// Sends one command line and returns the peer's answer line.
    fn command(&mut self, line: &str) -> String {
        writeln!(self.stdin, "{line}").expect("write to yarp-peer");
        self.stdin.flush().expect("flush");
        self.wait_for("yarp-peer: ")
    }
}

impl Drop for Program {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
fn the_program_plays_a_robot_a_link_reads_and_takes_faults_from_stdin() {
    let mut peer = Program::start(&[
        "--name-server-port",
        "0",
        "--generation",
        "v4",
        "--offsets",
        "3,-2,4",
    ]);
    let ns = peer.wait_for("yarp-peer: name server ");
    let truth: Value = serde_json::from_str(&peer.wait_for("yarp-peer: truth ")).unwrap();
    let help = peer.wait_for("yarp-peer: commands on stdin: ");
    assert!(
        help.contains("vanish") && help.contains("restore"),
        "{help}"
    );
    let want = Joints::parse_degrees("3,-2,4").unwrap();
    for (k, w) in ["tilt", "swing", "pan"].iter().zip(want.to_array()) {
        let got = truth["offsets"][k].as_f64().unwrap();
        assert!((got - w).abs() < 1e-12, "{k}: {got} vs {w}");
    }
    let config = YarpConfig {
        name_server: ns,
        reply_timeout_s: 1.0,
        stream_timeout_s: 1.5,
        ..YarpConfig::default()
    };
    let mut link = YarpLink::connect(config, HeadSpec::icub()).expect("the link connects");
    assert_eq!(link.generation(), headcal_yarp::bottle::Generation::V4);
    let start = Instant::now();
    let clock = || start.elapsed().as_secs_f64();
    let mut samples = 0;
    while samples < 10 {
        link.poll(clock()).expect("the peer streams");
        samples += link.take_imu().len();
        assert!(start.elapsed() < Duration::from_secs(5), "no IMU samples");
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(link.has_encoder_reading());
    // A command it does not know is said so; one it knows is acknowledged and done.
    assert_eq!(peer.command("fly away"), "unknown command \"fly away\"");
    assert_eq!(peer.command("vanish imu"), "ok vanish imu");
    let err = loop {
        match link.poll(clock()) {
            Ok(()) => {
                assert!(start.elapsed() < Duration::from_secs(10), "no failure");
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(e) => break e,
        }
    };
    assert!(
        matches!(&err, LinkError::Disconnected(m) | LinkError::Timeout(m)
            if m.contains("/icub/head/inertials/measures:o")),
        "{err:?}"
    );
}

/// Connects a link to the peer at `ns` and returns it with its clock's start, once the
/// encoder stream has delivered a reading.
fn link_to(ns: String) -> (YarpLink, Instant) {
    let config = YarpConfig {
        name_server: ns,
        reply_timeout_s: 1.0,
        stream_timeout_s: 1.5,
        ..YarpConfig::default()
    };
    let mut link = YarpLink::connect(config, HeadSpec::icub()).expect("the link connects");
    let start = Instant::now();
    while !link.has_encoder_reading() {
        link.poll(start.elapsed().as_secs_f64())
            .expect("the peer streams");
        assert!(start.elapsed() < Duration::from_secs(5), "no encoders");
        std::thread::sleep(Duration::from_millis(10));
    }
    (link, start)
}

#[test]
fn with_urdf_the_imu_follows_the_official_models_own_kinematics() {
    let Some(dir) = models_dir() else { return };
    for robot in ["iCubGenova04", "iCubGenova11", "iCubGazeboV2_5"] {
        let path = dir.join(ROBOTS).join(robot).join("model.urdf");
        // No noise: the accelerometer reads exactly g·up at the true angles (the offsets,
        // the head at rest at zero displacement).
        let peer = Program::start(&[
            "--name-server-port",
            "0",
            "--urdf",
            path.to_str().unwrap(),
            "--offsets",
            "3,-2,4",
            "--accel-std",
            "0",
        ]);
        let model = peer.wait_for("yarp-peer: model: chain from ");
        assert!(
            model.contains("neck_pitch -> neck_roll -> neck_yaw"),
            "{model}"
        );
        let ns = peer.wait_for("yarp-peer: name server ");
        let (mut link, start) = link_to(ns);
        let mut samples = Vec::new();
        while samples.len() < 5 {
            link.poll(start.elapsed().as_secs_f64())
                .expect("the peer streams");
            samples.extend(link.take_imu());
            assert!(start.elapsed() < Duration::from_secs(5), "no IMU samples");
            std::thread::sleep(Duration::from_millis(10));
        }
        let fk = PlainFk::new(&std::fs::read_to_string(&path).unwrap());
        let imu = if fk.has("head_imu_0") {
            "head_imu_0"
        } else {
            "imu_frame"
        };
        let truth = Joints::parse_degrees("3,-2,4").unwrap().to_array();
        let angles: BTreeMap<&str, f64> = ["neck_pitch", "neck_roll", "neck_yaw"]
            .into_iter()
            .zip(truth)
            .collect();
        let up = fk.rotation(imu, &angles).transpose() * Vector3::z();
        for (_, o) in samples {
            let headcal_core::ImuReading::SpecificForce { force } = o.imu else {
                panic!("an accelerometer reading");
            };
            let f = Vector3::from(force);
            let err = (f.normalize() - up).norm();
            assert!(err < 1e-9, "{robot}: {f} vs g·{up} ({err:e})");
            assert!(
                (f.norm() - 9.81).abs() < 1e-9,
                "{robot}: |f| = {}",
                f.norm()
            );
        }
    }
}

#[test]
fn a_urdf_without_the_chain_is_refused_saying_why() {
    let dir = std::env::temp_dir().join(format!("yarp-peer-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("arm.urdf");
    std::fs::write(
        &path,
        r#"<robot name="arm"><link name="chest"/><link name="head"/>
<joint name="neck_pitch" type="revolute"><parent link="chest"/><child link="head"/>
<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#,
    )
    .unwrap();
    for (args, says) in [
        (vec!["--urdf", path.to_str().unwrap()], "imu_frame"),
        (
            vec!["--urdf", path.to_str().unwrap(), "--imu-link", "head"],
            "neck_roll",
        ),
        (
            vec!["--urdf", "/nonexistent/model.urdf"],
            "reading the URDF",
        ),
        (
            vec!["--urdf", path.to_str().unwrap(), "--joints", "a,b"],
            "three joint names",
        ),
        (vec!["--base-link", "chest"], "--urdf"),
    ] {
        let out = Command::new(PEER)
            .args(["--name-server-port", "0"])
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
