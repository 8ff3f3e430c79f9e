//! `headcal serve --robot yarp` end to end, as CI runs it: the YARP test peer
//! ([`headcal_yarp::peer`], in this test's process: a name server, the iCub head's board in
//! either YARP generation and an IMU that follows the head) is the robot, the `headcal
//! serve` process drives it over YARP's binary carrier, and `headcal calibrate --connect`
//! runs a full calibration through the bridge's WebSocket. Also: a port that vanishes
//! mid-calibration and a reply that comes too late; and an official iCub URDF's head on
//! both sides (the peer simulating it, the bridge's `[model] urdf`) calibrated to within
//! 3 sigma. (The `yarp-peer` program around the
//! same peer is tested in yarp/tests/peer_program.rs.)

use headcal_core::urdf::ChainSpec;
use headcal_testkit::icub::{ROBOTS, models_dir};
use headcal_testkit::serve::joints;
use headcal_yarp::bottle::Generation;
use headcal_yarp::peer::{Peer, PeerConfig, PeerPort, Quirks, urdf_head};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const HEADCAL: &str = env!("CARGO_BIN_EXE_headcal");

/// A child process whose stdout lines arrive on a channel and whose stderr is kept;
/// killed when dropped.
struct Proc {
    child: Child,
    lines: Receiver<String>,
    stderr: Arc<Mutex<String>>,
}

impl Proc {
    fn spawn(bin: &str, args: &[&str]) -> Proc {
        let mut child = Command::new(bin)
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("start {bin}: {e}"));
        let stdout = child.stdout.take().expect("stdout");
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let stderr = Arc::new(Mutex::new(String::new()));
        let (err, kept) = (child.stderr.take().expect("stderr"), Arc::clone(&stderr));
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                let mut k = kept.lock().unwrap();
                k.push_str(&line);
                k.push('\n');
            }
        });
        Proc {
            child,
            lines,
            stderr,
        }
    }

    /// What the process wrote on stderr so far.
    fn stderr(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }

    /// The rest of the first line that starts with `prefix`.
    fn wait_for(&self, prefix: &str) -> String {
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let line = self
                .lines
                .recv_timeout(left)
                .unwrap_or_else(|_| panic!("no line starting {prefix:?}"));
            if let Some(rest) = line.strip_prefix(prefix) {
                return rest.trim().to_string();
            }
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

struct Rig {
    peer: Peer,
    serve: Proc,
    url: String,
    token: String,
    truth: [f64; 3],
    _dir: std::path::PathBuf,
}

fn rig(generation: Generation) -> Rig {
    rig_with(generation, Quirks::default(), false)
}

/// A peer of `generation` with the board's `quirks` (and its eyes moving on their own when
/// `eyes_moving`), and `headcal serve` driving it.
fn rig_with(generation: Generation, quirks: Quirks, eyes_moving: bool) -> Rig {
    let peer = PeerConfig {
        generation,
        // As `yarp-peer` plays by default.
        offsets: headcal_core::Joints::parse_degrees("6.9,-4.6,5.7").unwrap(),
        quirks,
        eyes_moving,
        ..PeerConfig::default()
    };
    // The peer simulates the paper's chain (HeadModel::icub) with ±60 degrees of range: the
    // chain and the limits are written out, as a real robot needs.
    let model = "speed_limit = { tilt = 2.0, swing = 2.0, pan = 2.0 }\n\
                 mount = [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]\n\
                 limits = { min = { tilt = -1.0, swing = -1.0, pan = -1.0 }, max = { tilt = 1.0, swing = 1.0, pan = 1.0 } }\n\
                 [joints]\naxes = [\"y\", \"x\", \"z\"]\n\
                 [imu]\nkind = \"accelerometer\"\n\
                 noise = { orientation_variance = 0.0034, accel_std = 0.1, gravity = 9.81 }\n";
    rig_of(peer, model)
}

/// The peer `peer`, and `headcal serve --robot yarp` driving it with the robot
/// configuration `model` (the chain, limits, speeds and IMU; the `[link]` table pointing at
/// the peer is added here).
fn rig_of(peer: PeerConfig, model: &str) -> Rig {
    let generation = format!("{:?}", peer.generation);
    let peer = Peer::start(peer).expect("the peer starts on 127.0.0.1");
    let ns = peer.name_server();
    let truth = peer.true_offsets().to_array();
    let dir = std::env::temp_dir().join(format!(
        "headcal-yarp-{}-{generation}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("robot.toml");
    std::fs::write(
        &config,
        format!(
            "{model}[link]\nname_server = \"{ns}\"\nreply_timeout_s = 1.0\nstream_timeout_s = 1.5\n"
        ),
    )
    .unwrap();
    let serve = Proc::spawn(
        HEADCAL,
        &[
            "serve",
            "--robot",
            "yarp",
            "--listen",
            "127.0.0.1:0",
            "--no-record",
            "--config",
            config.to_str().unwrap(),
        ],
    );
    let addr = serve.wait_for("headcal: listening on ");
    let token = serve.wait_for("headcal: control token ");
    Rig {
        peer,
        serve,
        url: format!("ws://{addr}/ws"),
        token,
        truth,
        _dir: dir,
    }
}

/// `headcal calibrate --connect` to the rig's bridge with `method` and `samples` per pose,
/// the report as JSON on stdout.
fn calibrate_command(rig: &Rig, method: &str, samples: &str) -> Command {
    let mut c = Command::new(HEADCAL);
    c.args([
        "calibrate",
        "--connect",
        &rig.url,
        "--token",
        &rig.token,
        "--method",
        method,
        "--samples",
        samples,
        "--json",
    ]);
    c
}

fn calibrate(rig: &Rig) -> Child {
    calibrate_command(rig, "broyden-safe", "5")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start headcal calibrate")
}

fn finish(child: Child) -> (Output, String) {
    let out = child.wait_with_output().expect("calibrate ends");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    (out, err)
}

#[test]
fn serve_robot_yarp_calibrates_yarp3_and_yarp4() {
    for generation in [Generation::V3, Generation::V4] {
        let rig = rig(generation);
        let (out, err) = finish(calibrate(&rig));
        assert!(
            out.status.success(),
            "{generation:?}: calibrate failed: {err}"
        );
        let json: Value = serde_json::from_slice(&out.stdout).expect("JSON report");
        let offsets = &json["report"]["offsets"];
        for (i, k) in ["tilt", "swing", "pan"].iter().enumerate() {
            let got = offsets[k].as_f64().unwrap();
            assert!(
                (got - rig.truth[i]).abs() < 0.02,
                "{generation:?} {k}: {got} vs truth {}",
                rig.truth[i]
            );
        }
    }
}

/// Starts a calibration, waits until its first pose is measured (the head then moves to
/// the next), injects `fault`, and returns what `calibrate` said.
fn calibrate_with_fault(fault: impl FnOnce(&mut Peer)) -> String {
    calibrate_with_fault_on(&mut rig(Generation::V3), fault)
}

fn calibrate_with_fault_on(rig: &mut Rig, fault: impl FnOnce(&mut Peer)) -> String {
    let mut child = calibrate(rig);
    let stderr = child.stderr.take().expect("stderr");
    let (tx, lines) = channel();
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            all.push_str(&line);
            all.push('\n');
            let _ = tx.send(line);
        }
        all
    });
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let line = lines
            .recv_timeout(left)
            .expect("calibrate reports its first pose");
        if line.trim_start().starts_with("pose") {
            break;
        }
    }
    fault(&mut rig.peer);
    let status = child.wait().expect("calibrate ends");
    let err = reader.join().expect("stderr reader");
    assert!(!status.success(), "calibrated despite the fault: {err}");
    err
}

#[test]
fn a_vanished_imu_port_stops_the_calibration_with_a_clear_error() {
    let mut rig = rig(Generation::V3);
    let err = calibrate_with_fault_on(&mut rig, |p| p.vanish(PeerPort::Imu));
    assert!(
        err.contains("measures:o") && err.contains("head stopped"),
        "unclear error: {err}"
    );
    assert!(
        !err.contains("link lost: robot link lost"),
        "doubled: {err}"
    );
    // The bridge retries (after 1, 2, 4 s...) and says why it cannot reconnect once.
    std::thread::sleep(Duration::from_secs(4));
    let serve = rig.serve.stderr();
    let reasons: Vec<&str> = serve
        .lines()
        .filter(|l| l.contains("cannot reconnect"))
        .collect();
    assert_eq!(reasons.len(), 1, "{serve}");
    assert!(
        reasons[0].contains("does not know /icub/head/inertials/measures:o"),
        "{serve}"
    );
    assert_eq!(serve.matches("robot link lost").count(), 1, "{serve}");
    assert!(!serve.contains("link lost: robot link lost"), "{serve}");
}

#[test]
fn a_late_reply_stops_the_calibration_with_a_clear_error() {
    let err = calibrate_with_fault(|p| p.set_reply_delay(Duration::from_millis(3000)));
    assert!(
        err.contains("rpc:i") && err.contains("did not answer"),
        "unclear error: {err}"
    );
}

#[test]
fn the_bridge_serves_the_robot_again_once_a_vanished_port_is_back() {
    let mut rig = rig(Generation::V3);
    let err = calibrate_with_fault_on(&mut rig, |p| p.vanish(PeerPort::Imu));
    assert!(err.contains("measures:o"), "unclear error: {err}");
    rig.peer
        .restore(PeerPort::Imu)
        .expect("the IMU port opens again");
    // The bridge polls the lost link once a second and the link reconnects with backoff.
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let (out, err) = finish(calibrate(&rig));
        if out.status.success() {
            let json: Value = serde_json::from_slice(&out.stdout).expect("JSON report");
            let got = json["report"]["offsets"]["tilt"].as_f64().unwrap();
            assert!(
                (got - rig.truth[0]).abs() < 0.02,
                "tilt {got} vs {}",
                rig.truth[0]
            );
            return;
        }
        assert!(
            Instant::now() < deadline,
            "the robot never came back: {err}"
        );
        std::thread::sleep(Duration::from_secs(1));
    }
}

#[test]
fn no_name_server_at_start_up_says_what_to_do() {
    let free = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .to_string();
    // A head headcal has a model of (else it refuses before it looks for YARP at all).
    let config =
        std::env::temp_dir().join(format!("headcal-yarp-no-ns-{}.toml", std::process::id()));
    std::fs::write(
        &config,
        "mount = [[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]\n\
         limits = { min = { tilt = -0.3, swing = -0.3, pan = -0.3 }, max = { tilt = 0.3, swing = 0.3, pan = 0.3 } }\n\
         [joints]\naxes = [\"y\", \"x\", \"z\"]\n",
    )
    .unwrap();
    let out = Command::new(HEADCAL)
        .args([
            "serve",
            "--robot",
            "yarp",
            "--listen",
            "127.0.0.1:0",
            "--no-record",
            "--config",
            config.to_str().unwrap(),
            "--yarp-name-server",
            &free,
        ])
        .output()
        .expect("headcal serve runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    // Issue 12: the words asked for, and no "robot link lost" for a link never made.
    let expected = format!(
        "no YARP name server at {free} (is `yarpserver` running? `--yarp-name-server` sets \
         the address)"
    );
    assert!(err.contains(&expected), "{err}");
    assert!(!err.contains("link lost"), "{err}");
}

#[test]
fn a_board_that_never_reports_done_calibrates_through_the_bridge() {
    // Issue 12: against fakeMotionControl every calibration ended "did not answer within
    // 10s". The peer plays it; the bridge says once how moves end.
    for generation in [Generation::V3, Generation::V4] {
        // As `yarp-peer --fake-motion-control --eyes-moving` plays it.
        let fake = Quirks {
            never_done: true,
            ignores_stop: true,
            instant: true,
            no_axis_info: true,
            ..Quirks::default()
        };
        let rig = rig_with(generation, fake, true);
        let (out, err) = finish(calibrate(&rig));
        assert!(
            out.status.success(),
            "{generation:?}: calibrate failed: {err}"
        );
        let serve = rig.serve.stderr();
        assert_eq!(
            serve.matches("moves end by the encoders").count(),
            1,
            "{generation:?}: {serve}"
        );
        if generation == Generation::V4 {
            // getAxesRPC answers `([err6]) 0` on a board without IAxisInfo.
            assert!(
                serve.contains("(getAxesRPC) answered ([err6]) 0")
                    && serve.contains("counting the axes from the encoder reading"),
                "{serve}"
            );
        }
    }
}

#[test]
fn a_killed_bridge_is_said_once() {
    // Issue 12: the CLI printed "Connection reset without closing handshake" three times
    // in one line when the bridge was killed.
    let mut rig = rig(Generation::V3);
    let mut child = calibrate(&rig);
    let stderr = child.stderr.take().expect("stderr");
    let (tx, lines) = channel();
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            all.push_str(&line);
            all.push('\n');
            let _ = tx.send(line);
        }
        all
    });
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        match lines.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
            Ok(line) if line.trim_start().starts_with("pose") => break,
            Ok(_) => {}
            Err(e) => {
                let _ = child.kill();
                let said = reader.join().expect("stderr reader");
                panic!("calibrate never reported a pose ({e}); it said:\n{said}");
            }
        }
    }
    rig.serve.child.kill().expect("kill the bridge");
    let status = child.wait().expect("calibrate ends");
    let err = reader.join().expect("stderr reader");
    assert!(!status.success(), "{err}");
    let last = err.lines().last().unwrap_or_default();
    assert!(last.starts_with("headcal: error: "), "{err}");
    for word in ["reset", "went away", "closed"] {
        assert!(last.matches(word).count() <= 1, "said twice: {last}");
    }
    assert!(
        last.contains("went away") || last.contains("closed"),
        "{last}"
    );
}

#[test]
fn an_official_urdf_head_calibrates_through_the_peer_within_three_sigma() {
    // Issue 9: the head an official iCub URDF describes, simulated by the peer from that
    // URDF (the core's reader, as `yarp-peer --urdf` does), and the bridge's `[model] urdf`
    // the same file: the calibration recovers the peer's offsets within 3 sigma of the
    // uncertainty it reports. (icub-models 3.2.0 has no iCubGenova09; iCubGenova04 and
    // iCubGenova11 are real robots' models.)
    let Some(dir) = models_dir() else { return };
    // A v2.5-type head over YARP 3, a newer one over YARP 4.
    for (robot, generation) in [
        ("iCubGenova04", Generation::V3),
        ("iCubGenova11", Generation::V4),
    ] {
        let urdf = dir.join(ROBOTS).join(robot).join("model.urdf");
        calibrate_urdf_head(&urdf, generation);
    }
}

fn calibrate_urdf_head(urdf: &std::path::Path, generation: Generation) {
    let head = urdf_head(urdf, &ChainSpec::default()).expect("the official model reads");
    let peer = PeerConfig {
        generation,
        head: head.model,
        // Within the 5 degrees of start-up offset the URDF's limits leave room for.
        offsets: headcal_core::Joints::parse_degrees("3.4,-2.6,4.1").unwrap(),
        accel_std: 0.05,
        seed: 3,
        ..PeerConfig::default()
    };
    // The chain and the limits from the URDF; faster than the iCub's 10 deg/s so the test
    // is short; the IMU noise the peer has.
    let model = format!(
        "speed_limit = {{ tilt = 1.0, swing = 1.0, pan = 1.0 }}\n\
         [model]\nurdf = {:?}\n\
         [imu]\nkind = \"accelerometer\"\n\
         noise = {{ orientation_variance = 0.0034, accel_std = 0.05, gravity = 9.81 }}\n",
        urdf.to_str().unwrap()
    );
    let rig = rig_of(peer, &model);
    let out = calibrate_command(&rig, "designed", "20")
        .output()
        .expect("run headcal calibrate");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "{} {generation:?}: calibrate failed: {err}",
        urdf.display()
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON report");
    let report = &v["report"];
    assert_eq!(report["chain_check"]["passed"], true, "{report}");
    let (found, sigma, bound) = (
        joints(&report["offsets"]),
        joints(&report["sigma"]),
        joints(&report["bound"]),
    );
    for (i, k) in ["tilt", "swing", "pan"].iter().enumerate() {
        let e = (found[i] - rig.truth[i]).abs();
        eprintln!(
            "{} {generation:?} {k}: error {:.4} deg, sigma {:.4} deg, bound {:.4} deg",
            urdf.display(),
            e.to_degrees(),
            sigma[i].to_degrees(),
            bound[i].to_degrees()
        );
        assert!(
            sigma[i] > 0.0 && sigma[i] < 0.5f64.to_radians(),
            "{k}: sigma {}",
            sigma[i]
        );
        assert!(
            e <= 3.0 * sigma[i],
            "{k}: {} vs truth {} (error {e:e}, sigma {:e})",
            found[i],
            rig.truth[i],
            sigma[i]
        );
    }
    // Every pose inside the URDF's limits shrunk by the default margin (2 degrees) and
    // largest start-up offset (5 degrees).
    let limits = head
        .calibration_limits(2f64.to_radians(), 5f64.to_radians())
        .expect("the URDF has neck limits");
    let (lo, hi) = (limits.min.to_array(), limits.max.to_array());
    for pose in report["poses"].as_array().unwrap() {
        let e = joints(&pose["encoders"]);
        for i in 0..3 {
            assert!(e[i] >= lo[i] - 1e-6 && e[i] <= hi[i] + 1e-6, "{pose}");
        }
    }
}

#[test]
fn a_head_moved_between_two_runs_is_calibrated_from_where_it_is() {
    // Issue 18: with the head moved behind headcal's back between two runs, the second
    // started from the samples of the pose before (kept while the bridge was idle), and
    // its first move jumped by the difference. It must start from where the head is.
    for generation in [Generation::V3, Generation::V4] {
        let rig = rig(generation);
        let (out, err) = finish(calibrate(&rig));
        assert!(out.status.success(), "{generation:?}: run 1 failed: {err}");
        // Someone else moves the head (the peer's 10 deg/s), and it is still again.
        let before = rig.peer.encoders();
        let moved = [before[0] + 12.0, before[1] - 5.0, before[2] + 15.0];
        for (axis, &deg) in moved.iter().enumerate() {
            assert!(rig.peer.move_head(axis, deg), "{deg} on axis {axis}");
        }
        let deadline = Instant::now() + Duration::from_secs(10);
        while rig.peer.is_moving() {
            assert!(Instant::now() < deadline, "the peer's head never stopped");
            std::thread::sleep(Duration::from_millis(10));
        }
        // The bridge counts the head as moving until it has been still for settle_s
        // (0.3 s); a sample asked before that is refused as busy. A second later (well
        // inside the 10 s of rest samples the bridge keeps) the next run starts.
        std::thread::sleep(Duration::from_secs(1));
        let (out, err) = finish(calibrate(&rig));
        assert!(out.status.success(), "{generation:?}: run 2 failed: {err}");
        let json: Value = serde_json::from_slice(&out.stdout).expect("JSON report");
        let first = &json["report"]["poses"][0]["encoders"];
        for (i, k) in ["tilt", "swing", "pan"].iter().enumerate() {
            let got = first[k].as_f64().unwrap().to_degrees();
            assert!(
                (got - moved[i]).abs() < 0.2,
                "{generation:?}: run 2 started at {k} {got:.2}°, the head is at {:.2}° \
                 (it was at {:.2}°)",
                moved[i],
                before[i]
            );
            let offset = json["report"]["offsets"][k].as_f64().unwrap();
            assert!(
                (offset - rig.truth[i]).abs() < 0.02,
                "{generation:?} {k}: {offset} vs truth {}",
                rig.truth[i]
            );
        }
    }
}

/// Sends SIGTERM to the rig's bridge; returns its exit status and its last "stopped" line.
fn terminate(rig: &mut Rig) -> (std::process::ExitStatus, String) {
    let pid = rig.serve.child.id().to_string();
    Command::new("kill")
        .args(["-TERM", &pid])
        .status()
        .expect("kill -TERM");
    let said = rig.serve.wait_for("headcal: stopped;");
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(s) = rig.serve.child.try_wait().expect("wait") {
            return (s, said);
        }
        assert!(
            Instant::now() < deadline,
            "the bridge did not end on SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_stop_that_does_not_reach_the_board_is_not_called_at_rest() {
    // Issue 18: on SIGTERM serve printed "stopped; the head is at rest" although the board
    // had never received a stop. A board that cannot read the neck-only stop is stopped
    // whole (stopAllRPC), and that is a stop; a board that is gone is not stopped, and
    // serve says so and fails.
    let unreadable = Quirks {
        unreadable_group_calls: true,
        ..Quirks::default()
    };
    let mut whole = rig_with(Generation::V4, unreadable, false);
    std::thread::sleep(Duration::from_millis(500));
    let (status, said) = terminate(&mut whole);
    assert!(status.success(), "{status:?}: {said}");
    assert_eq!(said, "the head is at rest");
    // (The hub's own shutdown stops the head once more.)
    let stops = whole.peer.stops();
    assert!(
        stops.iter().all(|&n| n >= 1),
        "stopAllRPC reached every axis: {stops:?}"
    );
    assert!(
        whole.serve.stderr().contains("stopAllRPC instead"),
        "{}",
        whole.serve.stderr()
    );

    let mut gone = rig(Generation::V4);
    std::thread::sleep(Duration::from_millis(500));
    gone.peer.vanish(PeerPort::Rpc);
    let (status, said) = terminate(&mut gone);
    assert!(!status.success(), "{status:?}: {said}");
    assert!(
        said.starts_with("the head's stop was NOT confirmed") && said.contains("nws/rpc:i"),
        "{said}"
    );
}
