//! End-to-end: the console in real headless Chromium (fantoccini + chromedriver), served by
//! the real `headcal serve --robot sim`. Clicks through an offline demo calibration and a
//! live one through the bridge, checks the displayed offsets against the simulator's truth
//! within the displayed uncertainty, checks that Abort stops the head (as an independent
//! observer on the bridge sees it), and saves screenshots and timings under
//! tests/artifacts/.
//!
//! It takes a minute and a half of a browser, so plain `cargo test` skips it (and says so);
//! scripts/test.sh and scripts/test-web.sh run it with HEADCAL_E2E_REQUIRED=1, where a missing piece (the
//! built console from scripts/build-web.sh, Chromium, ChromeDriver from scripts/setup.sh)
//! fails the test. HEADCAL_E2E=1 runs it when everything is there and skips otherwise.

use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{Value, json};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn artifacts() -> PathBuf {
    let d = root().join("tests/artifacts");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Kills the child when the test ends, however it ends.
struct Reaper(Child);
impl Drop for Reaper {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn headcal_binary() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR").map_or(root().join("target"), PathBuf::from);
    let bin = target.join("debug/headcal");
    if !bin.exists() {
        let ok = Command::new(env!("CARGO"))
            .args(["build", "-p", "headcal-bridge", "--bin", "headcal"])
            .current_dir(root())
            .status()
            .expect("cargo build headcal");
        assert!(ok.success(), "building headcal failed");
    }
    bin
}

struct Bridge {
    _child: Reaper,
    addr: String,
    token: String,
    truth: Value,
}

fn start_bridge() -> Bridge {
    let mut child = Command::new(headcal_binary())
        .args([
            "serve",
            "--robot",
            "sim",
            "--listen",
            "127.0.0.1:0",
            "--no-record",
            "--time-scale",
            "3",
        ])
        .args(["--sim-offsets", "14,-9,12", "--sim-seed", "5", "--web"])
        .arg(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start headcal serve");
    let out = BufReader::new(child.stdout.take().unwrap());
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in out.lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let (mut addr, mut token, mut truth) = (None, None, None);
    while addr.is_none() || token.is_none() || truth.is_none() {
        let line = rx
            .recv_timeout(Duration::from_secs(20))
            .expect("headcal serve printed its address");
        if let Some(a) = line.strip_prefix("headcal: listening on ") {
            addr = Some(a.trim().to_string());
        } else if let Some(t) = line.strip_prefix("headcal: control token ") {
            token = Some(t.trim().to_string());
        } else if let Some(t) = line.strip_prefix("headcal: sim truth ") {
            truth = Some(serde_json::from_str(t).expect("truth JSON"));
        }
    }
    Bridge {
        _child: Reaper(child),
        addr: addr.unwrap(),
        token: token.unwrap(),
        truth: truth.unwrap(),
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

async fn browser() -> (Reaper, Client) {
    let port = free_port();
    let driver = Command::new("chromedriver")
        .arg(format!("--port={port}"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start chromedriver");
    let driver = Reaper(driver);
    let deadline = Instant::now() + Duration::from_secs(20);
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(Instant::now() < deadline, "chromedriver did not start");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let caps = json!({
        "goog:chromeOptions": {
            "binary": "/usr/bin/chromium",
            "args": ["--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                     "--disable-background-networking", "--disable-component-update", "--disable-sync",
                     "--no-first-run", "--disable-quic", "--window-size=1600,1900"]
        }
    });
    let caps = caps.as_object().unwrap().clone().into_iter().collect();
    let client = ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new())
        .capabilities(caps)
        .connect(&format!("http://127.0.0.1:{port}"))
        .await
        .expect("a WebDriver session");
    (driver, client)
}

async fn js(c: &Client, script: &str) -> Value {
    c.execute(script, vec![])
        .await
        .unwrap_or_else(|e| panic!("{script}: {e}"))
}

async fn state(c: &Client) -> Value {
    let s = js(c, "return window.headcal ? window.headcal.state() : 'null'").await;
    serde_json::from_str(s.as_str().unwrap_or("null")).unwrap()
}

async fn stats(c: &Client) -> Value {
    let s = js(c, "return window.headcal ? window.headcal.stats() : 'null'").await;
    serde_json::from_str(s.as_str().unwrap_or("null")).unwrap()
}

/// Polls `cond` on the console's state until it holds.
async fn wait_state(c: &Client, what: &str, secs: u64, cond: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + Duration::from_secs(secs);
    loop {
        let s = state(c).await;
        if cond(&s) {
            return s;
        }
        if Instant::now() > deadline {
            let _ = shot(c, &format!("failed-{}", what.replace(' ', "-"))).await;
            panic!("timed out waiting for {what}: {s}");
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

async fn enabled(c: &Client, id: &str) -> bool {
    js(
        c,
        &format!("return !document.getElementById('{id}').disabled"),
    )
    .await
        == json!(true)
}

async fn wait_enabled(c: &Client, id: &str, secs: u64) {
    let deadline = Instant::now() + Duration::from_secs(secs);
    while !enabled(c, id).await {
        if Instant::now() > deadline {
            let title = js(c, &format!("return document.getElementById('{id}').title")).await;
            let _ = shot(c, &format!("failed-enable-{id}")).await;
            panic!("#{id} stayed disabled: {title}; {}", state(c).await);
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

async fn click(c: &Client, id: &str) {
    c.find(Locator::Id(id))
        .await
        .unwrap_or_else(|e| panic!("#{id}: {e}"))
        .click()
        .await
        .unwrap();
}

async fn shot(c: &Client, name: &str) -> PathBuf {
    let png = c.screenshot().await.unwrap();
    let p = artifacts().join(format!("{name}.png"));
    std::fs::write(&p, png).unwrap();
    p
}

/// The estimate, its sigma and the truth the page shows, per joint (radians).
async fn displayed(c: &Client) -> Vec<(f64, f64, Option<f64>)> {
    let v = js(
        c,
        r#"return ['tilt','swing','pan'].map(j => {
        const e = document.getElementById('est-' + j), t = document.getElementById('truth-' + j);
        return [e.dataset.rad, e.dataset.sigma, t ? t.dataset.rad : null, e.textContent];
    })"#,
    )
    .await;
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let f = |x: &Value| x.as_str().and_then(|s| s.parse::<f64>().ok());
            assert!(
                r[3].as_str().unwrap().contains('±'),
                "the uncertainty is displayed: {r}"
            );
            (
                f(&r[0]).expect("estimate shown"),
                f(&r[1]).expect("sigma shown"),
                f(&r[2]),
            )
        })
        .collect()
}

fn check_within(shown: &[(f64, f64, Option<f64>)], truth: [f64; 3], what: &str) {
    for (k, (est, sigma, _)) in shown.iter().enumerate() {
        let err = (est - truth[k]).abs();
        // 3 displayed sigmas: a 1-sigma band is missed by chance one time in three.
        assert!(
            err <= 3.0 * sigma + 1e-4,
            "{what} joint {k}: estimate {est} truth {} sigma {sigma}",
            truth[k]
        );
        assert!(
            *sigma < 0.05,
            "{what} joint {k}: sigma {sigma} rad is not a usable result"
        );
    }
}

/// An independent observer on the bridge: records (when, moving) from the motion stream.
fn observe_motion(addr: &str) -> Arc<Mutex<Vec<(Instant, bool)>>> {
    let log = Arc::new(Mutex::new(Vec::new()));
    let sink = log.clone();
    let url = format!("ws://{addr}/ws");
    // A few tries: the bridge may be busy closing the page's previous connections.
    let mut ws = None;
    for _ in 0..20 {
        match tungstenite::connect(url.as_str()) {
            Ok((w, _)) => {
                ws = Some(w);
                break;
            }
            Err(e) => {
                eprintln!("observer: {e}; retrying");
                std::thread::sleep(Duration::from_millis(250));
            }
        }
    }
    let mut ws = ws.expect("the observer connects to the bridge");
    let hello = json!({"type":"hello","version":1,"client":"e2e observer","role":"observe"});
    ws.send(tungstenite::Message::text(hello.to_string()))
        .unwrap();
    let sub = json!({"type":"subscribe","id":1,"streams":[{"stream":"motion","rate_hz":20.0}]});
    ws.send(tungstenite::Message::text(sub.to_string()))
        .unwrap();
    std::thread::spawn(move || {
        while let Ok(m) = ws.read() {
            let motion = m
                .to_text()
                .ok()
                .and_then(|t| serde_json::from_str::<Value>(t).ok())
                .filter(|v| v["type"] == "motion");
            if let Some(v) = motion {
                sink.lock()
                    .unwrap()
                    .push((Instant::now(), v["moving"] == json!(true)));
            }
        }
    });
    log
}

fn prerequisites() -> Result<(), String> {
    if !root().join("web/pkg/headcal_web_bg.wasm").exists() {
        return Err("the console is not built (scripts/build-web.sh)".into());
    }
    for b in ["/usr/bin/chromium", "/usr/bin/chromedriver"] {
        if !Path::new(b).exists() {
            return Err(format!("{b} is missing (scripts/setup.sh)"));
        }
    }
    Ok(())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn console_calibrates_offline_and_live_in_headless_chromium() {
    let required = std::env::var("HEADCAL_E2E_REQUIRED").as_deref() == Ok("1");
    if !required && std::env::var("HEADCAL_E2E").as_deref() != Ok("1") {
        eprintln!("SKIPPED console end-to-end test: set HEADCAL_E2E=1 or run scripts/test-web.sh");
        return;
    }
    if let Err(why) = prerequisites() {
        if required {
            panic!("end-to-end test cannot run: {why}");
        }
        eprintln!("SKIPPED console end-to-end test: {why}");
        return;
    }
    let bridge = start_bridge();
    let (_driver, c) = browser().await;
    let mut report = json!({});

    // ---- Offline demo, typed truth, from the page the bridge serves.
    let t0 = Instant::now();
    c.goto(&format!("http://{}/", bridge.addr)).await.unwrap();
    let s = wait_state(&c, "the console to load", 30, |s| !s.is_null()).await;
    assert_eq!(s["mode"], "offline");
    let deadline = Instant::now() + Duration::from_secs(30);
    let first = loop {
        let st = stats(&c).await;
        if let Some(ms) = st["first_frame_ms"].as_f64() {
            break (ms, st["backend"].clone());
        }
        assert!(
            Instant::now() < deadline,
            "no frame drawn: {st} {}",
            state(&c).await
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    report["first_frame_ms_since_navigation"] = json!(first.0);
    report["backend"] = first.1.clone();
    report["load_to_first_frame_seen_by_test_ms"] = json!(t0.elapsed().as_millis());
    for (id, v) in [
        ("truth-tilt-in", "10"),
        ("truth-swing-in", "-12"),
        ("truth-pan-in", "20"),
    ] {
        c.find(Locator::Id(id))
            .await
            .unwrap()
            .send_keys(v)
            .await
            .unwrap();
    }
    click(&c, "sim-start").await;
    wait_state(&c, "the simulated head", 10, |s| s["connected"] == true).await;
    assert!(!enabled(&c, "run").await, "Run waits for the checks");
    click(&c, "ws-clear").await;
    click(&c, "limits-ok").await;
    wait_enabled(&c, "run", 10).await;
    click(&c, "run").await;
    let s = wait_state(&c, "the offline run to finish", 90, |s| {
        s["run"] == "finished"
    })
    .await;
    assert_eq!(s["report"]["verdict"]["status"], "converged", "{s}");
    let shown = displayed(&c).await;
    let truth = [
        10f64.to_radians(),
        (-12f64).to_radians(),
        20f64.to_radians(),
    ];
    for (k, (_, _, t)) in shown.iter().enumerate() {
        assert!((t.expect("truth shown after the run") - truth[k]).abs() < 1e-9);
    }
    check_within(&shown, truth, "offline");
    wait_enabled(&c, "verify", 10).await;
    click(&c, "verify").await;
    let deadline = Instant::now() + Duration::from_secs(30);
    while !enabled(&c, "apply").await {
        assert!(
            Instant::now() < deadline,
            "verify did not pass: {}",
            state(&c).await
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    click(&c, "apply").await;
    click(&c, "dl-json").await;
    let st = stats(&c).await;
    report["offline"] = json!({ "shown": shown, "truth": truth, "stats": st });
    shot(&c, "console-offline").await;

    // Basin explorer: a coarse map computed across frames while the page stays live.
    click(&c, "basin-start").await;
    tokio::time::sleep(Duration::from_secs(4)).await;
    let progress = js(
        &c,
        "return document.getElementById('basin-bar').style.width",
    )
    .await;
    report["basin_progress_after_4s"] = progress.clone();
    assert_ne!(progress, json!("0%"), "the basin map advances");
    shot(&c, "console-basin").await;
    click(&c, "basin-stop").await;

    // ---- Live, through the bridge: the page opened as headcal serve prints it.
    let observer = observe_motion(&bridge.addr);
    c.goto(&format!("http://{}/?token={}", bridge.addr, bridge.token))
        .await
        .unwrap();
    let s = wait_state(&c, "the live console", 30, |s| !s.is_null()).await;
    assert_eq!(s["mode"], "live");
    click(&c, "connect").await;
    wait_state(&c, "the bridge", 15, |s| s["connected"] == true).await;
    let pill = js(&c, "return document.getElementById('conn').textContent").await;
    assert!(pill.as_str().unwrap().contains("in control"), "{pill}");
    click(&c, "ws-clear").await;
    click(&c, "limits-ok").await;
    wait_enabled(&c, "run", 15).await;
    click(&c, "run").await;
    let s = wait_state(&c, "the live run to finish", 120, |s| {
        s["run"] == "finished"
    })
    .await;
    assert_eq!(s["report"]["verdict"]["status"], "converged", "{s}");
    let t = &bridge.truth["offsets"];
    let truth = [
        t["tilt"].as_f64().unwrap(),
        t["swing"].as_f64().unwrap(),
        t["pan"].as_f64().unwrap(),
    ];
    let shown = displayed(&c).await;
    check_within(&shown, truth, "live");
    report["live"] = json!({ "shown": shown, "truth": truth, "stats": stats(&c).await });
    shot(&c, "console-live").await;

    // Abort mid-run: the bridge must report the head at rest soon after.
    wait_enabled(&c, "run", 15).await;
    click(&c, "run").await;
    let deadline = Instant::now() + Duration::from_secs(30);
    while !observer.lock().unwrap().iter().rev().take(1).any(|m| m.1) {
        assert!(
            Instant::now() < deadline,
            "the head never moved in the second run"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    click(&c, "abort").await;
    let aborted_at = Instant::now();
    let s = wait_state(&c, "the abort", 5, |s| s["run"] == "finished").await;
    assert_eq!(s["report"]["verdict"]["status"], "aborted");
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let log = observer.lock().unwrap().clone();
    let after: Vec<_> = log.iter().filter(|m| m.0 > aborted_at).collect();
    let stopped = after.iter().find(|m| !m.1).map(|m| m.0 - aborted_at);
    assert!(
        stopped.is_some_and(|d| d < Duration::from_millis(1000)),
        "head still moving after abort: {after:?}"
    );
    assert!(
        after
            .iter()
            .filter(|m| m.0 > aborted_at + Duration::from_millis(1000))
            .all(|m| !m.1)
    );
    report["abort_to_stopped_ms"] = json!(stopped.unwrap().as_millis());
    shot(&c, "console-live-aborted").await;

    // The core's step time in wasm (release build, in this page): `bench_core(n)` runs n
    // designed-pose calibrations on the simulated head, as the native example does.
    let b = js(&c, "return window.headcal.constructor.bench_core(20)").await;
    let (ms, its) = (b[0].as_f64().unwrap(), b[1].as_f64().unwrap());
    report["wasm_core"] =
        json!({ "calibrations": 20, "ms": ms, "iterations": its, "ms_per_iteration": ms / its });
    println!("console-bench: {}", serde_json::to_string(&report).unwrap());
    std::fs::write(
        artifacts().join("console-e2e.json"),
        serde_json::to_string_pretty(&report).unwrap(),
    )
    .unwrap();
    c.close().await.unwrap();
}
