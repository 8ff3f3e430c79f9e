//! `headcal calibrate --connect` against a real bridge when things go wrong: a run that ends
//! early still owes the robot its `stop`, and the bridge's recording shows whether it came;
//! the client's pings follow the bridge's watchdog, whatever it is.

use headcal_testkit::serve::Bridge;
use serde_json::{Value, json};
use std::io::ErrorKind;
use std::net::TcpListener;
use std::time::Duration;
use tungstenite::Message;
use tungstenite::stream::MaybeTlsStream;

const BIN: &str = env!("CARGO_BIN_EXE_headcal");

/// The `command` lines of every recording the bridge wrote, as (session, message type).
fn recorded_commands(bridge: &Bridge) -> Vec<(String, String)> {
    let mut v = Vec::new();
    for path in bridge.recordings() {
        let text = std::fs::read_to_string(&path).unwrap();
        let mut session = String::new();
        for line in text.lines() {
            let l: Value = serde_json::from_str(line).unwrap();
            if l["kind"] == "start" {
                session = l["session"].as_str().unwrap_or("").to_string();
            }
            if l["kind"] == "command" {
                let t = l["message"]["type"].as_str().unwrap_or("").to_string();
                v.push((session.clone(), t));
            }
        }
    }
    v
}

/// Takes control, injects `fault`, and gives control back (the fault stays).
fn inject_then_release(bridge: &Bridge, fault: Value) {
    let mut ctl = bridge.controller();
    let r = ctl.request(json!({"type":"inject","fault":fault}));
    assert_eq!(r["type"], "ack", "{r}");
    let r = ctl.request(json!({"type":"release_control"}));
    assert_eq!(r["role"], "observe", "{r}");
}

/// The commands the calibrating session (the last to take control) sent.
fn cli_session_commands(bridge: &Bridge) -> Vec<String> {
    let all = recorded_commands(bridge);
    let last = all.last().map(|(s, _)| s.clone()).unwrap_or_default();
    all.into_iter()
        .filter(|(s, _)| *s == last)
        .map(|(_, t)| t)
        .collect()
}

/// A WebSocket proxy between the command-line client and the bridge that refuses the
/// client's first `move` itself (`limit_exceeded`, as a bridge does) and forwards
/// everything else both ways. Returns the URL to connect to.
fn refusing_proxy(bridge_url: String) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("ws://{}/ws", listener.local_addr().unwrap());
    std::thread::spawn(move || {
        let (sock, _) = listener.accept().unwrap();
        let mut client = tungstenite::accept(sock).unwrap();
        let (mut bridge, _) = tungstenite::connect(&bridge_url).unwrap();
        let tick = Some(Duration::from_millis(5));
        client.get_mut().set_read_timeout(tick).unwrap();
        if let MaybeTlsStream::Plain(s) = bridge.get_mut() {
            s.set_read_timeout(tick).unwrap();
        }
        let mut refused = false;
        loop {
            match client.read() {
                Ok(Message::Text(t)) => {
                    let v: Value = serde_json::from_str(&t).unwrap();
                    if v["type"] == "move" && !refused {
                        refused = true;
                        let e = json!({"type":"error","id":v["id"],"code":"limit_exceeded",
                            "message":"move refused: the test's proxy refuses the first move"});
                        client.send(Message::text(e.to_string())).unwrap();
                    } else if bridge.send(Message::text(t)).is_err() {
                        return;
                    }
                }
                Ok(Message::Close(_)) => {
                    let _ = bridge.close(None);
                    let _ = client.flush();
                    return;
                }
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
                Err(_) => return,
            }
            match bridge.read() {
                Ok(Message::Text(t)) => {
                    if client.send(Message::text(t)).is_err() {
                        return;
                    }
                }
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
                Err(_) => return,
            }
        }
    });
    url
}

/// The fix of issue 11's first point, through the command-line client: after a refused
/// move, the core owes a stop, and the driver must send it before it leaves.
#[test]
fn a_refused_move_ends_the_run_with_a_stop_that_reaches_the_bridge() {
    let bridge = Bridge::start(BIN, &["--time-scale", "20"]);
    let url = refusing_proxy(bridge.url());
    let out = std::process::Command::new(BIN)
        .args(["calibrate", "--connect", &url, "--token", &bridge.token])
        .args(["--method", "designed"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "an aborted run: {stderr}");
    assert!(stderr.contains("move refused"), "{stderr}");
    let commands = cli_session_commands(&bridge);
    // The proxy kept the move from the bridge; the stop came after it, and the report of
    // the aborted run last.
    assert!(!commands.iter().any(|c| c == "move"), "{commands:?}");
    let stop = commands.iter().position(|c| c == "stop");
    let last_sample = commands.iter().rposition(|c| c == "sample");
    assert!(
        stop.is_some() && stop > last_sample,
        "the owed stop reached the bridge: {commands:?}"
    );
}

/// The same when the robot link is lost: the first sample is refused (robot_error).
#[test]
fn a_lost_link_ends_the_run_with_a_stop_that_reaches_the_bridge() {
    // On main the driver returned the sample's error without polling the core's stop.
    let bridge = Bridge::start(BIN, &["--allow-faults", "--time-scale", "20"]);
    inject_then_release(&bridge, json!({"kind":"link_drop"}));
    let out = bridge.calibrate(&["--method", "designed"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "a failed run: {stderr}");
    assert!(stderr.contains("RobotError"), "{stderr}");
    let commands = cli_session_commands(&bridge);
    assert_eq!(
        commands.last().map(String::as_str),
        Some("stop"),
        "the owed stop reached the bridge: {commands:?}"
    );
}

#[test]
fn samples_that_never_come_end_the_run_with_a_stop_that_reaches_the_bridge() {
    // On main the driver returned the error without polling the core's stop: the recording
    // had no stop.
    let bridge = Bridge::start(BIN, &["--allow-faults", "--time-scale", "20"]);
    // The IMU stops for an hour of robot time: every sample request ends in imu_stalled.
    inject_then_release(&bridge, json!({"kind":"imu_stall","seconds":3600}));
    let out = bridge.calibrate(&["--method", "designed"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "a failed run: {stderr}");
    assert!(
        stderr.contains("ImuStalled") || stderr.contains("imu"),
        "{stderr}"
    );
    let commands = cli_session_commands(&bridge);
    assert!(
        commands.iter().filter(|c| *c == "sample").count() >= 4,
        "{commands:?}"
    );
    assert_eq!(
        commands.last().map(String::as_str),
        Some("stop"),
        "the owed stop came last: {commands:?}"
    );
}

#[test]
fn a_short_watchdog_is_fed_by_pings_at_its_own_pace() {
    // Moves take most of a second of wall time here; a watchdog of 0.25 s stops the head
    // unless the client pings faster than that: a fixed 0.3 s interval trips it (checked by
    // hand), a third of the watchdog leaves 170 ms for a loaded machine's hiccups.
    let bridge = Bridge::start(BIN, &["--time-scale", "2", "--watchdog", "0.25"]);
    let mut observer = bridge.observer();
    let out = bridge.calibrate(&["--method", "designed"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        matches!(out.status.code(), Some(0 | 3)),
        "calibrate failed: {stderr}"
    );
    assert!(!stderr.contains("watchdog"), "{stderr}");
    // The observer saw no watchdog status either.
    while let Some(m) = observer.recv(Duration::from_millis(200)) {
        assert_ne!(m["state"], "watchdog", "{m}");
    }
    let commands = cli_session_commands(&bridge);
    assert!(commands.iter().filter(|c| *c == "move").count() >= 3);
}
