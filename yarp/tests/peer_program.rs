//! The `yarp-peer` program (the test peer of `headcal_yarp::peer` as a process, for trying
//! `headcal serve --robot yarp` without a robot): what it prints, that a [`YarpLink`]
//! reads its head, and its fault commands on stdin.

use headcal_core::Joints;
use headcal_yarp::{HeadSpec, LinkError, YarpConfig, YarpLink};
use serde_json::Value;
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
