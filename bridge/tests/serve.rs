//! `headcal serve --robot sim` as a real process, talked to over real sockets.

use headcal_testkit::serve::{Bridge, SECS, joints, replay, temp_dir};
use serde_json::json;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::process::Command;
use std::time::Duration;

const BIN: &str = env!("CARGO_BIN_EXE_headcal");

/// A plain HTTP GET: (status, headers+body text).
fn http_get(addr: &str, path: &str) -> (u16, String, Vec<u8>) {
    http_get_with(addr, path, "")
}

/// A GET with extra header lines (each ending in `\r\n`).
fn http_get_with(addr: &str, path: &str, headers: &str) -> (u16, String, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\n{headers}\r\n").unwrap();
    let mut buf = Vec::new();
    s.read_to_end(&mut buf).unwrap();
    let split = buf.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let head = String::from_utf8_lossy(&buf[..split]).to_string();
    let status = head[9..12].parse().unwrap();
    (status, head, buf[split + 4..].to_vec())
}

/// Issue 13, point 18: the console's .wasm goes out precompressed where the browser takes
/// gzip (scripts/build-web.sh writes `headcal_web_bg.wasm.gz`), with its decoded size for
/// the page's progress bar and an ETag, so a reload costs a 304 and no body.
#[test]
fn the_wasm_is_served_precompressed_with_an_etag() {
    let web = temp_dir("web-gz");
    std::fs::create_dir_all(web.join("web/pkg")).unwrap();
    let raw = b"\0asm\x01\0\0\0 the module itself, longer than its gzip".to_vec();
    std::fs::write(web.join("web/pkg/headcal_web_bg.wasm"), &raw).unwrap();
    // Written after the module: fresh. (Not real gzip: the bridge never decodes it.)
    std::fs::write(web.join("web/pkg/headcal_web_bg.wasm.gz"), b"gz-bytes").unwrap();
    let bridge = Bridge::start(BIN, &["--web", web.to_str().unwrap()]);
    let path = "/web/pkg/headcal_web_bg.wasm";
    let chrome = "Accept-Encoding: gzip, deflate, br, zstd\r\n";
    let (status, head, body) = http_get_with(&bridge.addr, path, chrome);
    assert_eq!(status, 200);
    assert_eq!(body, b"gz-bytes");
    assert!(head.contains("Content-Encoding: gzip"), "{head}");
    assert!(head.contains("Content-Type: application/wasm"), "{head}");
    assert!(
        head.contains(&format!("X-Decoded-Length: {}", raw.len())),
        "{head}"
    );
    assert!(head.contains("Vary: Accept-Encoding"), "{head}");
    let tag = head
        .lines()
        // Header names are case-insensitive (the tokio edge writes `Etag`).
        .find_map(|l| {
            l.get(..6)
                .filter(|n| n.eq_ignore_ascii_case("etag: "))
                .map(|_| &l[6..])
        })
        .expect("an ETag")
        .to_string();
    let (status, head, body) = http_get_with(
        &bridge.addr,
        path,
        &format!("{chrome}If-None-Match: {tag}\r\n"),
    );
    assert_eq!(status, 304, "{head}");
    assert!(
        body.is_empty() && !head.contains("Content-Length"),
        "{head}"
    );
    // A client without gzip gets the module itself, under another tag.
    let (status, head, body) = http_get(&bridge.addr, path);
    assert_eq!(status, 200);
    assert_eq!(body, raw);
    assert!(!head.contains("Content-Encoding"), "{head}");
    assert!(!head.contains(&tag), "{head}");
    // A stale .gz (older than the module) is never served.
    std::thread::sleep(Duration::from_millis(20));
    std::fs::write(web.join("web/pkg/headcal_web_bg.wasm"), b"\0asm new").unwrap();
    let (_, _, body) = http_get_with(&bridge.addr, path, chrome);
    assert_eq!(body, b"\0asm new");
}

#[test]
fn hello_version_check_and_static_files() {
    let web = temp_dir("web");
    std::fs::write(
        web.join("index.html"),
        "<!doctype html><title>headcal</title>",
    )
    .unwrap();
    std::fs::create_dir_all(web.join("web/pkg")).unwrap();
    std::fs::write(web.join("web/pkg/headcal_web_bg.wasm"), b"\0asm\x01\0\0\0").unwrap();
    std::fs::write(web.join("Cargo.toml"), "secret").unwrap();
    let bridge = Bridge::start(BIN, &["--web", web.to_str().unwrap()]);

    let (status, head, body) = http_get(&bridge.addr, "/?token=x");
    assert_eq!(status, 200);
    assert!(head.contains("text/html"), "{head}");
    assert!(String::from_utf8_lossy(&body).contains("headcal"));
    let (status, head, _) = http_get(&bridge.addr, "/pkg/headcal_web_bg.wasm");
    assert_eq!(status, 200);
    assert!(head.contains("Content-Type: application/wasm"), "{head}");
    let (status, _, _) = http_get(&bridge.addr, "/web/pkg/headcal_web_bg.wasm");
    assert_eq!(status, 200);
    for path in [
        "/Cargo.toml",
        "/web/pkg/../../Cargo.toml",
        "/nothing.js",
        "/data/x.jsonl",
    ] {
        let (status, _, body) = http_get(&bridge.addr, path);
        assert_eq!(status, 404, "{path}");
        assert!(String::from_utf8_lossy(&body).contains("not found"));
    }

    // /ws without an upgrade, other methods, and a runaway request head.
    let (status, _, _) = http_get(&bridge.addr, "/ws");
    assert_eq!(status, 426);
    let mut s = TcpStream::connect(&bridge.addr).unwrap();
    write!(s, "POST / HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
    let mut buf = String::new();
    s.read_to_string(&mut buf).unwrap();
    assert!(buf.starts_with("HTTP/1.1 405"), "{buf}");
    let mut s = TcpStream::connect(&bridge.addr).unwrap();
    let _ = write!(s, "GET / HTTP/1.1\r\nX: {}\r\n", "a".repeat(20_000));
    let mut buf = String::new();
    let _ = s.read_to_string(&mut buf);
    assert!(buf.starts_with("HTTP/1.1 431"), "{buf}");

    let mut ws = bridge.connect();
    let r = ws.request(json!({"type":"ping"}));
    assert_eq!(r["code"], "no_hello", "{r}");
    ws.send(json!({"type":"hello","version":2,"client":"t","role":"observe"}));
    let r = ws.expect(SECS(5), "version error", |v| v["type"] == "error");
    assert_eq!(r["code"], "unsupported_version");
    let hello = ws.hello("observe", None);
    assert_eq!(hello["type"], "hello");
    assert_eq!(hello["version"], 1);
    assert_eq!(hello["role"], "observe");
    assert_eq!(hello["robot"]["link"], "sim");
    assert_eq!(hello["robot"]["imu_rate_hz"], 100.0);
    assert!(hello["session"].as_str().is_some_and(|s| !s.is_empty()));
    assert!(hello["limits"]["watchdog_s"].as_f64().unwrap() > 0.0);
    let caps: Vec<&str> = hello["capabilities"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|c| c.as_str())
        .collect();
    assert!(
        caps.contains(&"imu") && caps.contains(&"record"),
        "{caps:?}"
    );
    ws.send(json!({"type":"hello","version":1,"client":"t","role":"observe"}));
    let r = ws.expect(SECS(5), "second hello refused", |v| v["type"] == "error");
    assert_eq!(r["code"], "no_hello");
    assert!(ws.alive());
}

/// Issue 18: the design's next pose depends on the robot-seconds left in its budget. Live
/// and replayed, the calibration runs on one clock, the robot's (the bridge's stamps on each
/// `move_done` and sample, which the recording keeps): at `--time-scale 20` the CLI's wall
/// clock runs at 1/20 of it, and a replay that modelled the time (a second per move, the
/// IMU's period per sample) asked for poses the run never took.
#[test]
fn replaying_the_default_time_optimal_run_reproduces_it() {
    let bridge = Bridge::start(BIN, &["--time-scale", "20", "--sim-seed", "7"]);
    let out = bridge.calibrate(&["--method", "designed", "--samples", "10", "--json"]);
    assert!(matches!(out.status.code(), Some(0 | 3)));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON report");
    let found = joints(&v["report"]["offsets"]);
    let recs = bridge.recordings();
    let (ok, r) = replay(BIN, &recs[0], &["--method", "designed", "--samples", "10"]);
    assert!(ok, "{r}");
    assert!(r["stopped_early"].is_null(), "{r}");
    assert_eq!(joints(&r["report"]["offsets"]), found);
    // One clock: every pose's time, live and replayed, is the robot's stamp.
    let times = |report: &serde_json::Value| -> Vec<f64> {
        report["poses"]
            .as_array()
            .expect("poses")
            .iter()
            .map(|p| p["time"].as_f64().expect("a pose's time"))
            .collect()
    };
    let live = times(&v["report"]);
    assert!(live.len() >= 3, "{live:?}");
    assert_eq!(times(&r["report"]), live);
    // Robot time, not the CLI's wall clock at 1/20 of it: the poses' moves alone take
    // seconds of robot time.
    assert!(live[live.len() - 1] - live[0] > 3.0, "{live:?}");
}

#[test]
fn full_calibration_over_the_protocol_matches_the_truth() {
    let bridge = Bridge::start(BIN, &["--time-scale", "20", "--sim-seed", "7"]);
    // An observer watches the whole run: it must see the motion but may not command.
    let mut observer = bridge.observer();
    let r =
        observer.request(json!({"type":"subscribe","streams":[{"stream":"motion","rate_hz":20}]}));
    assert_eq!(r["type"], "ack");
    let out = bridge.calibrate(&["--method", "designed", "--samples", "10", "--json"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    // Exit 3 (not converged) is allowed: the method's final check, upright within 3.5 sigma
    // at the estimated zero (`methods::upright_threshold`), fails by chance in about 0.2% of
    // runs (the noise is real). The accuracy check below holds either way.
    assert!(
        matches!(out.status.code(), Some(0 | 3)),
        "calibrate failed: {stderr}"
    );
    assert!(stderr.contains("pose  1"), "progress on stderr: {stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON report on stdout");
    let report = &v["report"];
    let verdict = report["verdict"]["status"].as_str().unwrap_or("");
    assert!(
        verdict == "converged" || verdict == "not_converged",
        "{report}"
    );
    let found = joints(&report["offsets"]);
    let sigma = joints(&report["sigma"]);
    let truth = bridge.truth_offsets();
    for i in 0..3 {
        // Four sigma, plus the encoder tick the estimator does not model.
        let tol = 4.0 * sigma[i] + 0.0015;
        assert!(
            (found[i] - truth[i]).abs() <= tol,
            "joint {i}: found {} truth {} sigma {}",
            found[i],
            truth[i],
            sigma[i]
        );
    }
    let seen = observer.expect(SECS(5), "motion stream", |m| m["type"] == "motion");
    assert!(seen["encoders"].is_object());

    // The session was recorded, and replaying it re-estimates the same offsets.
    let recs = bridge.recordings();
    assert_eq!(recs.len(), 1, "{recs:?}");
    let text = std::fs::read_to_string(&recs[0]).unwrap();
    assert!(text.lines().next().unwrap().contains("\"kind\":\"start\""));
    assert!(text.contains("\"kind\":\"samples\"") && text.contains("\"type\":\"report\""));
    let (ok, r) = replay(BIN, &recs[0], &[]);
    assert!(ok, "{r}");
    let again = joints(&r["reestimate"]["estimate"]["offsets"]);
    for i in 0..3 {
        assert!(
            (again[i] - found[i]).abs() <= 0.1 * sigma[i],
            "replay {again:?} vs {found:?}"
        );
    }
    // Re-running `designed` on the recording: see
    // `replaying_the_default_time_optimal_run_reproduces_it`.
    // Another method follows the recording only while it asks for poses it visited.
    let (ok, r) = replay(BIN, &recs[0], &["--method", "systematic"]);
    assert!(!ok, "a replay that stops early fails");
    assert!(
        r["stopped_early"]
            .as_str()
            .is_some_and(|s| s.contains("never visited")),
        "{r}"
    );

    // Applying the zero makes the encoders read true angles: a second calibration through
    // the bridge then finds offsets of zero.
    let run = |extra: &[&str]| {
        let args = [
            &["--method", "designed", "--samples", "10", "--json"],
            extra,
        ]
        .concat();
        let out = bridge.calibrate(&args);
        assert!(
            matches!(out.status.code(), Some(0 | 3)),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        (
            out.status.code() == Some(0),
            joints(&v["report"]["offsets"]),
            joints(&v["report"]["sigma"]),
        )
    };
    // The zero is applied only after a converged run (see above: ~0.2% are not).
    let first = (0..3)
        .map(|_| run(&["--apply-zero"]))
        .find(|r| r.0)
        .expect("a converged run in three")
        .1;
    let (_, second, sigma) = run(&[]);
    for i in 0..3 {
        assert!(
            second[i].abs() <= 4.0 * sigma[i] + 0.0015 + (first[i] - truth[i]).abs(),
            "after the zero, joint {i} offset {} (sigma {})",
            second[i],
            sigma[i]
        );
    }
}

#[test]
fn a_second_client_is_an_observer_until_control_is_free() {
    let bridge = Bridge::start(BIN, &["--time-scale", "10"]);
    let mut first = bridge.controller();
    let mut second = bridge.connect();
    let hello = second.hello("control", Some(&bridge.token));
    assert_eq!(hello["role"], "observe");
    let e = second.expect(SECS(5), "control_taken", |v| v["type"] == "error");
    assert_eq!(e["code"], "control_taken");
    let r = second.request(json!({"type":"move","target":{"tilt":0.1,"swing":0.0,"pan":0.0}}));
    assert_eq!(r["code"], "not_controller");
    let r = second.request(json!({"type":"subscribe","streams":[{"stream":"imu","rate_hz":100}]}));
    assert_eq!(r["type"], "ack");
    let imu = second.expect(SECS(5), "imu stream", |v| v["type"] == "imu");
    assert_eq!(imu["observation"]["imu"]["kind"], "orientation");
    let r = second.request(json!({"type":"request_control","token":bridge.token}));
    assert_eq!(r["code"], "control_taken");
    assert!(first.alive());
    drop(first);
    second.expect(SECS(5), "control_free", |v| {
        v["type"] == "status" && v["state"] == "control_free"
    });
    let r = second.request(json!({"type":"request_control","token":"wrong-token"}));
    assert_eq!(r["code"], "unauthorized");
    let r = second.request(json!({"type":"request_control","token":bridge.token}));
    assert_eq!(r["type"], "role");
    assert_eq!(r["role"], "control");
    let r = second.request(json!({"type":"sample","count":3}));
    assert_eq!(r["type"], "samples", "{r}");
    assert_eq!(r["samples"].as_array().unwrap().len(), 3);
}

#[test]
fn a_wrong_token_and_a_foreign_origin_are_refused() {
    let bridge = Bridge::start(BIN, &[]);
    let mut ws = bridge.connect();
    let r = ws.hello("control", Some("not-the-token"));
    assert_eq!(r["type"], "error");
    assert_eq!(r["code"], "unauthorized");
    let r = ws.hello("control", None);
    assert_eq!(r["code"], "unauthorized");
    // Still usable: an observer needs no token.
    let r = ws.hello("observe", None);
    assert_eq!(r["type"], "hello");
    // Anyone may stop the head (an observer's STOP button works); nothing else.
    let r = ws.request(json!({"type":"stop"}));
    assert_eq!(r["type"], "stopped", "{r}");
    assert!(
        r["reason"]
            .as_str()
            .unwrap()
            .contains("stopped by observer"),
        "{r}"
    );
    let r = ws.request(json!({"type":"sample","count":1}));
    assert_eq!(r["code"], "not_controller");

    match bridge.connect_with(Some("http://evil.example")) {
        Err(tungstenite::Error::Http(resp)) => assert_eq!(resp.status(), 403),
        Err(e) => panic!("expected HTTP 403, got {e}"),
        Ok(_) => panic!("a foreign Origin was let in"),
    }
    let port = bridge.addr.rsplit(':').next().unwrap();
    assert!(
        bridge
            .connect_with(Some(&format!("http://evil.example:{port}")))
            .is_err()
    );
    // The command-line client reports a refused token and fails.
    let out = bridge.calibrate_with_token("wrong-token", &[]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("Unauthorized"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let own = format!("http://{}", bridge.addr);
    let mut ws = bridge
        .connect_with(Some(&own))
        .expect("own origin is let in");
    assert_eq!(ws.hello("control", Some(&bridge.token))["role"], "control");
}

#[test]
fn a_controller_that_disconnects_mid_move_stops_the_head() {
    let bridge = Bridge::start(BIN, &[]);
    let mut observer = bridge.observer();
    let mut ctl = bridge.controller();
    // 1 rad at 0.5 rad/s: 2 s. The head must stop well short of it (with room for a loaded
    // CI machine to be slow to notice).
    let r = ctl.request(json!({"type":"move","target":{"tilt":1.0,"swing":0.0,"pan":0.0}}));
    assert_eq!(r["type"], "ack", "{r}");
    std::thread::sleep(Duration::from_millis(200));
    drop(ctl);
    // Both, in either order: the `stopped` goes out once the robot has confirmed the stop.
    let (mut stopped, mut s) = (None, None);
    while stopped.is_none() || s.is_none() {
        let v = observer.expect(SECS(5), "stopped and the watchdog status", |v| {
            v["type"] == "stopped" || (v["type"] == "status" && v["state"] == "watchdog")
        });
        if v["type"] == "stopped" {
            stopped = Some(v);
        } else {
            s = Some(v);
        }
    }
    let (stopped, s) = (stopped.unwrap(), s.unwrap());
    assert_eq!(stopped["stop_confirmed"], true, "{stopped}");
    assert!(
        s["message"].as_str().unwrap().contains("disconnected"),
        "{s}"
    );
    let tilt = joints(&stopped["encoders"])[0];
    assert!((0.0..0.9).contains(&tilt), "stopped at tilt {tilt}");
    std::thread::sleep(Duration::from_millis(500));
    let r =
        observer.request(json!({"type":"subscribe","streams":[{"stream":"motion","rate_hz":50}]}));
    assert_eq!(r["type"], "ack");
    let m = observer.expect(SECS(5), "motion at rest", |v| {
        v["type"] == "motion" && v["moving"] == false
    });
    assert!(joints(&m["encoders"])[0] < 0.9, "{m}");
}

// The watchdog's rules (a silent controller stopped at its deadline, a talking one reaching
// its target) are tested on virtual time in hub/tests/hub/rules.rs.

#[test]
fn injected_faults_are_reported() {
    let bridge = Bridge::start(BIN, &["--time-scale", "10", "--allow-faults"]);
    let mut ctl = bridge.controller();
    let r = ctl.request(json!({"type":"inject","fault":{"kind":"imu_stall","seconds":5.0}}));
    assert_eq!(r["type"], "ack", "{r}");
    // A move (here, one on the spot) during the stall: no samples at its rest yet (those
    // kept from before it are forgotten), so the request must wait for the stream.
    let r = ctl.request(json!({"type":"move","target":{"tilt":0.0,"swing":0.0,"pan":0.0}}));
    assert_eq!(r["type"], "ack", "{r}");
    ctl.expect(SECS(5), "move_done", |v| v["type"] == "move_done");
    let id = ctl.id();
    ctl.send(json!({"type":"sample","id":id,"count":5}));
    // Whether the stall is noticed before or after the request, the controller is told that
    // its sampling is paused.
    ctl.expect(SECS(5), "imu_stalled, sampling paused", |v| {
        v["type"] == "status"
            && v["state"] == "imu_stalled"
            && v["message"]
                .as_str()
                .unwrap_or("")
                .contains("sampling paused")
    });
    ctl.expect(SECS(5), "imu_ok", |v| {
        v["type"] == "status" && v["state"] == "imu_ok"
    });
    let r = ctl.reply(id);
    assert_eq!(
        r["type"], "samples",
        "sampling resumes after the stall: {r}"
    );

    let r = ctl.request(json!({"type":"inject","fault":{"kind":"stop_short","fraction":0.5}}));
    assert_eq!(r["type"], "ack");
    let id = ctl.id();
    ctl.send(json!({"type":"move","id":id,"target":{"tilt":0.4,"swing":0.0,"pan":0.0}}));
    let done = ctl.expect(SECS(5), "move_done", |v| v["type"] == "move_done");
    assert_eq!(done["reached"], false);
    assert!((joints(&done["encoders"])[0] - 0.2).abs() < 0.01, "{done}");

    let r = ctl.request(json!({"type":"inject","fault":{"kind":"link_drop"}}));
    assert_eq!(r["type"], "ack");
    ctl.expect(SECS(5), "link_lost", |v| {
        v["type"] == "status" && v["state"] == "link_lost"
    });
    let r = ctl.request(json!({"type":"move","target":{"tilt":0.1,"swing":0.0,"pan":0.0}}));
    assert_eq!(r["code"], "robot_error");
    assert!(ctl.alive());

    let plain = Bridge::start(BIN, &[]);
    let mut ctl = plain.controller();
    let r = ctl.request(json!({"type":"inject","fault":{"kind":"link_drop"}}));
    assert_eq!(r["code"], "unsupported");
}

#[test]
fn moves_past_a_limit_are_refused() {
    let bridge = Bridge::start(BIN, &["--time-scale", "10"]);
    let mut ctl = bridge.controller();
    for target in [
        json!({"tilt":1.5,"swing":0.0,"pan":0.0}),
        json!({"tilt":0.0,"swing":-1.01,"pan":0.0}),
        json!({"tilt":0.0,"swing":0.0,"pan":1e308}),
    ] {
        let r = ctl.request(json!({"type":"move","target":target}));
        assert_eq!(r["type"], "error", "{r}");
        assert_eq!(r["code"], "limit_exceeded", "{r}");
    }
    let r = ctl.request(json!({"type":"apply_zero","offsets":{"tilt":10.0,"swing":0.0,"pan":0.0}}));
    assert_eq!(r["code"], "limit_exceeded");
    // Inside the limits it moves; a second move while moving is busy.
    let id = ctl.id();
    ctl.send(json!({"type":"move","id":id,"target":{"tilt":0.5,"swing":0.0,"pan":0.0}}));
    assert_eq!(ctl.reply(id)["type"], "ack");
    let r = ctl.request(json!({"type":"move","target":{"tilt":0.0,"swing":0.0,"pan":0.0}}));
    assert_eq!(r["code"], "busy");
    let done = ctl.expect(SECS(5), "move_done", |v| {
        v["type"] == "move_done" && v["id"] == id
    });
    assert_eq!(done["reached"], true);
    // apply_zero shifts the frame: the limits move with it.
    let r = ctl.request(json!({"type":"apply_zero","offsets":{"tilt":0.5,"swing":0.0,"pan":0.0}}));
    assert_eq!(r["type"], "zero_applied");
    let r = ctl.request(json!({"type":"move","target":{"tilt":1.4,"swing":0.0,"pan":0.0}}));
    assert_eq!(
        r["type"], "ack",
        "1.4 is inside [-0.5, 1.5] after the zero: {r}"
    );
}

#[test]
fn ctrl_c_stops_the_head_and_exits_cleanly() {
    let mut bridge = Bridge::start(BIN, &[]);
    let mut observer = bridge.observer();
    let mut ctl = bridge.controller();
    let r = ctl.request(json!({"type":"move","target":{"tilt":0.8,"swing":0.0,"pan":0.0}}));
    assert_eq!(r["type"], "ack");
    std::thread::sleep(Duration::from_millis(200));
    let status = bridge.interrupt();
    assert!(status.success(), "{status:?}");
    let s = observer.expect(SECS(5), "shutdown", |v| {
        v["type"] == "status" && v["state"] == "shutdown"
    });
    assert!(s["message"].as_str().unwrap().contains("stopped"));
    // The process has ended; its last line may still be on its way through the pipe.
    let deadline = std::time::Instant::now() + SECS(5);
    let said = || {
        let lines = bridge.lines.lock().unwrap().join("\n");
        lines
            .contains("stopped; the head is at rest")
            .then_some(())
            .ok_or(lines)
    };
    while said().is_err() && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    if let Err(lines) = said() {
        panic!("no last line: {lines}");
    }
}

#[test]
fn the_robot_config_file_sets_limits_speed_and_imu() {
    let dir = temp_dir("config");
    let path = dir.join("robot.toml");
    std::fs::write(
        &path,
        r#"name = "test head"
settle_s = 0.1

[limits.min]
tilt = -0.5
swing = -0.4
pan = -0.3

[limits.max]
tilt = 0.5
swing = 0.4
pan = 0.3

[speed_limit]
tilt = 2.0
swing = 2.0
pan = 2.0

[imu]
kind = "accelerometer"
rate_hz = 50.0
noise = { orientation_variance = 0.0034, accel_std = 0.5, gravity = 9.81 }
"#,
    )
    .unwrap();
    let bridge = Bridge::start(
        BIN,
        &["--config", path.to_str().unwrap(), "--time-scale", "5"],
    );
    let mut ctl = bridge.connect();
    let hello = ctl.hello("control", Some(&bridge.token));
    assert_eq!(hello["robot"]["name"], "test head");
    assert_eq!(hello["robot"]["imu"], "accelerometer");
    assert_eq!(hello["robot"]["imu_rate_hz"], 50.0);
    assert_eq!(joints(&hello["robot"]["limits"]["max"]), [0.5, 0.4, 0.3]);
    assert_eq!(joints(&hello["robot"]["speed_limit"]), [2.0, 2.0, 2.0]);
    let r = ctl.request(json!({"type":"move","target":{"tilt":0.0,"swing":0.0,"pan":0.35}}));
    assert_eq!(r["code"], "limit_exceeded", "{r}");
    let r = ctl.request(json!({"type":"sample","count":2}));
    assert_eq!(r["samples"][0]["imu"]["kind"], "specific_force", "{r}");

    // A bad file is refused at start with a clear message.
    std::fs::write(
        &path,
        "[speed_limit]\ntilt = -1.0\nswing = 1.0\npan = 1.0\n",
    )
    .unwrap();
    let out = Command::new(BIN)
        .args([
            "serve",
            "--listen",
            "127.0.0.1:0",
            "--config",
            path.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("speed_limit"));
    // The built-in defaults print as a config that loads back.
    let out = Command::new(BIN)
        .args(["serve", "--print-config"])
        .output()
        .unwrap();
    std::fs::write(&path, &out.stdout).unwrap();
    let out = Command::new(BIN)
        .args([
            "serve",
            "--print-config",
            "--config",
            path.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn a_client_that_does_not_read_cannot_stall_the_others() {
    // 5000 IMU messages per second for a client that never reads: its socket buffers and
    // outbox fill, and the bridge must go on serving everyone else on time.
    let mut bridge = Bridge::start(BIN, &["--time-scale", "50"]);
    let mut lazy = bridge.observer();
    let r = lazy.request(json!({"type":"subscribe","streams":[
        {"stream":"imu","rate_hz":100},{"stream":"encoders","rate_hz":100},{"stream":"motion","rate_hz":100}]}));
    assert_eq!(r["type"], "ack");
    let mut ctl = bridge.controller();
    let start = std::time::Instant::now();
    let mut worst = Duration::ZERO;
    while start.elapsed() < Duration::from_secs(4) {
        let t0 = std::time::Instant::now();
        assert!(ctl.alive(), "the controller is still served");
        worst = worst.max(t0.elapsed());
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(worst < Duration::from_secs(1), "slowest ping {worst:?}");
    let r = ctl.request(json!({"type":"sample","count":10}));
    assert_eq!(r["type"], "samples");
    drop(lazy);
    assert!(bridge.interrupt().success());
    let errors = bridge.errors.lock().unwrap().join("\n");
    assert!(
        errors.contains("stream messages dropped"),
        "the lazy client's outbox filled: {errors}"
    );
}
