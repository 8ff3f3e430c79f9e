//! End-to-end: the console in real headless Chromium (fantoccini + chromedriver), served by
//! the real `headcal serve --robot sim`, clicked through as a technician would:
//!
//! 1. in a browser with WebGPU (SwiftShader's Vulkan, web/webdriver.json's flags), the
//!    offline demo as served, drawn with WebGPU: a typed truth, run, verify, apply the zero,
//!    download the JSON report, choose an iCub head-calib.xml and download it patched (read
//!    back from the download folder), copy to the clipboard, the basin map; then `?backend=webgl2` in the same browser, and
//!    the offline demo from a bare static file server (no bridge behind it);
//! 2. in a browser without a GPU (the WebGL2 fallback on software GL), live through the
//!    bridge: run, verify and apply the zero on the robot (an independent observer on the
//!    bridge sees the head at its true zero reading zero), Abort mid-run (the observer sees
//!    the head at rest), and the red STOP mid-run (at rest again);
//! 3. the bridge killed and restarted on the same address: the page says the head may still
//!    be moving, reconnects by itself as an observer only, and is in control again once
//!    Request control is clicked, with the IMU checks passing again.
//!
//! Displayed offsets are checked against the simulator's truth within the displayed
//! uncertainty; screenshots and timings go to tests/artifacts/.
//!
//! It takes a minute and a half of a browser, so plain `cargo test` skips it (and says so);
//! scripts/test.sh and scripts/test-web.sh run it with HEADCAL_E2E_REQUIRED=1, where a
//! missing piece (the built console from scripts/build-web.sh, Chromium, ChromeDriver from
//! scripts/setup.sh) fails the test. HEADCAL_E2E=1 runs it when everything is there.

mod checks;
mod during_run;
mod habits;
mod layout;
mod stop_latency;

use fantoccini::Client;
use headcal_tests::e2e::{self, *};
use serde_json::{Value, json};
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn console_calibrates_offline_and_live_in_headless_chromium() {
    if !should_run("console end-to-end test") {
        return;
    }
    let _one = one_browser_at_a_time().await;
    let downloads = artifacts().join("downloads");
    let _ = std::fs::remove_dir_all(&downloads);
    std::fs::create_dir_all(&downloads).unwrap();
    let bridge = Bridge::start("127.0.0.1:0", None);
    let mut report = json!({});
    {
        let (_driver, c) = browser(GPU_FLAGS, &downloads).await;
        offline_demo(&c, &bridge, &downloads, &mut report).await;
        checks::offline_result_stays_offline(&c, &bridge).await;
        basin_map(&c, &mut report).await;
        webgl2_on_request(&c, &bridge, &mut report).await;
        checks::loading_shows_progress(&c, &bridge, &mut report).await;
        offline_from_a_static_server(&c, &mut report).await;
        c.close().await.unwrap();
    }
    let (_driver, c) = browser(&["--disable-gpu"], &downloads).await;
    let bridge = live(&c, bridge, &mut report).await;
    reconnect_after_restart(&c, bridge, &mut report).await;

    // The core's step time in wasm (release build, in this page): `bench_core(n)` runs n
    // designed-pose calibrations on the simulated head, as the native example does. The
    // first call includes the JavaScript engine's tiering up; the best of three after it is
    // the steady state to set against native.
    let (mut per_iteration, mut iterations) = (Vec::new(), 0.0);
    for _ in 0..4 {
        let b = js(&c, "return window.headcal.constructor.bench_core(20)").await;
        iterations = b[1].as_f64().unwrap();
        per_iteration.push(b[0].as_f64().unwrap() / iterations);
    }
    let steady = per_iteration[1..]
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    report["wasm_core"] = json!({
        "calibrations": 20, "iterations_per_call": iterations,
        "first_call_ms_per_iteration": per_iteration[0],
        "steady_ms_per_iteration": steady,
        "calls_ms_per_iteration": per_iteration,
    });
    println!("console-bench: {}", serde_json::to_string(&report).unwrap());
    std::fs::write(
        artifacts().join("console-e2e.json"),
        serde_json::to_string_pretty(&report).unwrap(),
    )
    .unwrap();
    c.close().await.unwrap();
}

/// Waits for `name` in the download folder and returns its text.
async fn downloaded(dir: &Path, name: &str) -> String {
    let path = dir.join(name);
    let deadline = Instant::now() + Duration::from_secs(15);
    loop {
        // Chromium writes `name.crdownload` and renames it when complete.
        if let Some(text) = std::fs::read_to_string(&path)
            .ok()
            .filter(|t| !t.is_empty())
        {
            return text;
        }
        assert!(
            Instant::now() < deadline,
            "{name} was not downloaded: {:?}",
            std::fs::read_dir(dir).map(|d| d.flatten().map(|e| e.file_name()).collect::<Vec<_>>())
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// The last lines of the page's log in a state snapshot, newest first.
fn log_lines(state: &Value) -> Vec<String> {
    state["log"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_str().unwrap().to_string())
        .collect()
}

/// `?backend=webgl2` picks WebGL2 in a browser that has WebGPU.
async fn webgl2_on_request(c: &Client, bridge: &Bridge, report: &mut Value) {
    c.goto(&format!("http://{}/?backend=webgl2", bridge.addr))
        .await
        .unwrap();
    wait_state(c, "the console to load", 30, |s| !s.is_null()).await;
    let (first_ms, backend) = first_frame(c).await;
    assert_eq!(backend, "WebGL2", "?backend=webgl2 is honoured");
    let frames = raf_intervals(c, 30).await;
    report["webgl2_on_vulkan_swiftshader"] = json!({
        "first_frame_ms": first_ms, "frame_intervals_ms": frames, "start_marks_ms": marks(c).await,
    });
}

/// The offline demo from a bare static file server (no bridge, `.wasm` without its MIME
/// type): it loads, draws, and the core steps the simulated head.
async fn offline_from_a_static_server(c: &Client, report: &mut Value) {
    let addr = e2e::static_files::serve(root());
    c.goto(&format!("http://{addr}/")).await.unwrap();
    let s = wait_state(c, "the console from a static server", 30, |s| !s.is_null()).await;
    assert_eq!(s["mode"], "offline");
    let (first_ms, _) = first_frame(c).await;
    click(c, "sim-start").await;
    wait_state(c, "the simulated head", 10, |s| s["connected"] == true).await;
    click(c, "ws-clear").await;
    click(c, "limits-ok").await;
    wait_enabled(c, "step", 10).await;
    click(c, "step").await;
    let s = wait_state(c, "one iteration from a static server", 30, |s| {
        s["iterations"].as_u64() >= Some(1)
    })
    .await;
    assert_eq!(s["run"], "paused", "Step stops after one iteration: {s}");
    report["static_server_first_frame_ms"] = json!(first_ms);
}

/// Clicks `id` and waits until a line said after the click contains `text` (other lines,
/// such as the view's resolution steps, may come after it); returns the newest lines.
async fn click_and_wait_log(c: &Client, id: &str, text: &str) -> Vec<String> {
    let before = state(c).await["log_total"].as_u64().unwrap();
    click(c, id).await;
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let s = state(c).await;
        let total = s["log_total"].as_u64().unwrap();
        let log = log_lines(&s);
        let new = usize::try_from(total - before).unwrap().min(log.len());
        if log[..new].iter().any(|l| l.contains(text)) {
            return log;
        }
        assert!(
            Instant::now() < deadline,
            "the page never said {text:?} after clicking {id}: {log:?}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// Verify (the head moves to the estimated zero and checks r33 = 1), then Apply zero, as the
/// workflow's steps 6 and 7; waits until the page says the zero was applied.
/// `verify_wait_s`: how long Verify may take to be enabled after the run.
async fn verify_and_apply(c: &Client, what: &str, verify_wait_s: u64) {
    wait_enabled(c, "verify", verify_wait_s).await;
    click(c, "verify").await;
    wait_enabled(c, "apply", 30).await;
    click(c, "apply").await;
    wait_state(c, &format!("the zero applied {what}"), 10, |s| {
        !s["zero_applied"].is_null()
    })
    .await;
}

async fn offline_demo(c: &Client, bridge: &Bridge, downloads: &Path, report: &mut Value) {
    let t0 = Instant::now();
    c.goto(&format!("http://{}/", bridge.addr)).await.unwrap();
    let s = wait_state(c, "the console to load", 30, |s| !s.is_null()).await;
    assert_eq!(s["mode"], "offline");
    let (first_ms, backend) = first_frame(c).await;
    assert_eq!(
        backend, "WebGPU",
        "the page picks WebGPU where the browser has it"
    );
    report["offline_backend"] = backend;
    report["first_frame_ms_since_navigation"] = json!(first_ms);
    report["offline_start_marks_ms"] = marks(c).await;
    report["load_to_first_frame_seen_by_test_ms"] = json!(t0.elapsed().as_millis());
    report["wasm_transfer"] = checks::wasm_transfer(c).await;
    checks::fields_say_what_is_wrong(c).await;
    for (id, v) in [
        ("truth-tilt-in", "10"),
        ("truth-swing-in", "-12"),
        ("truth-pan-in", "20"),
    ] {
        type_into(c, id, v).await;
    }
    click(c, "sim-start").await;
    wait_state(c, "the simulated head", 10, |s| s["connected"] == true).await;
    assert!(!enabled(c, "run").await, "Run waits for the checks");
    click(c, "ws-clear").await;
    click(c, "limits-ok").await;
    wait_enabled(c, "run", 10).await;
    click(c, "run").await;
    let s = wait_state(c, "the offline run to finish", 90, |s| {
        s["run"] == "finished"
    })
    .await;
    assert_eq!(s["report"]["verdict"]["status"], "converged", "{s}");
    let shown = displayed(c).await;
    let truth = [10f64, -12.0, 20.0].map(f64::to_radians);
    for (k, (_, _, t)) in shown.iter().enumerate() {
        assert!((t.expect("truth shown after the run") - truth[k]).abs() < 1e-9);
    }
    check_within(&shown, truth, "offline");
    verify_and_apply(c, "offline", 10).await;

    // Exports: the files as the browser saved them, the clipboard as the page wrote it.
    click(c, "dl-json").await;
    let json_file: Value =
        serde_json::from_str(&downloaded(downloads, "headcal-report.json").await).unwrap();
    let s = state(c).await;
    assert_eq!(
        json_file["report"], s["report"],
        "the JSON download is the core's report"
    );
    assert_eq!(json_file["simulator_truth"], s["truth"]);
    // Issue 13, point 19: the export says when, which robot and session, the Verify result,
    // whether (and when) the zero was applied, and its units.
    assert_eq!(json_file["format"], "headcal-console-report/2");
    assert!(json_file["exported_at"].as_str().unwrap().ends_with("UTC"));
    let now_unix = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    assert!((json_file["exported_at_unix_s"].as_f64().unwrap() - now_unix).abs() < 120.0);
    assert_eq!(json_file["units"]["angles"], "rad", "{json_file}");
    assert_eq!(json_file["origin"]["session"], "offline demo");
    assert!(
        json_file["origin"]["robot"]
            .as_str()
            .unwrap()
            .contains("simulated")
    );
    assert_eq!(json_file["verify"]["pass"], true);
    assert_eq!(json_file["zero_applied"]["offsets"], s["report"]["offsets"]);
    assert!(
        json_file["zero_applied"]["at"]
            .as_str()
            .unwrap()
            .ends_with("UTC")
    );
    // The iCub export: before a file, the calibrationDelta correction; then the robot's
    // head-calib.xml chosen (the core's imitation of robots-configuration iCubGenova02's),
    // its diff shown and the patched file saved under the same name.
    let o = &s["report"]["offsets"];
    let deg = ["tilt", "swing", "pan"].map(|j| o[j].as_f64().unwrap().to_degrees());
    let shown_text = |c: &Client| {
        let c = c.clone();
        async move {
            js(&c, "return document.getElementById('snippet').textContent")
                .await
                .as_str()
                .unwrap_or("")
                .to_string()
        }
    };
    let note = shown_text(c).await;
    let wanted = deg.map(|d| format!("{:+.3}", (-d * 1000.0).round() / 1000.0 + 0.0));
    assert!(
        note.contains(&wanted.join(" ")),
        "the correction before a file: {note}"
    );
    // Issue 13, point 5: an applied zero says so, so nobody applies it twice.
    assert!(
        note.starts_with("APPLIED on simulated head (session offline demo)")
            && note.contains("Do not apply these offsets again"),
        "{note}"
    );
    assert!(!enabled(c, "apply").await, "a zero applies once");
    assert!(
        !enabled(c, "dl-config").await,
        "nothing to download before a file"
    );
    let calib_path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../core/src/export/icub_calib/testdata/genova02.xml")
        .canonicalize()
        .unwrap();
    let original = std::fs::read_to_string(&calib_path).unwrap();
    type_into(c, "calib-file", calib_path.to_str().unwrap()).await;
    let deadline = Instant::now() + Duration::from_secs(10);
    let diff = loop {
        let t = shown_text(c).await;
        if t.contains("+++ genova02.xml (headcal)") {
            break t;
        }
        assert!(
            Instant::now() < deadline,
            "no diff after choosing the file: {t}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    wait_enabled(c, "dl-config", 5).await;
    click(c, "dl-config").await;
    let patched = downloaded(downloads, "genova02.xml").await;
    let changed: Vec<(&str, &str)> = original
        .lines()
        .zip(patched.lines())
        .filter(|(a, b)| a != b)
        .collect();
    assert_eq!(original.lines().count(), patched.lines().count());
    assert_eq!(
        changed.len(),
        1,
        "only calibrationDelta changes: {changed:?}"
    );
    let values = |l: &str| -> Vec<f64> {
        l.split('>')
            .nth(1)
            .unwrap()
            .split('<')
            .next()
            .unwrap()
            .split_whitespace()
            .map(|t| t.parse().unwrap())
            .collect()
    };
    let (old, new) = (values(changed[0].0), values(changed[0].1));
    for k in 0..3 {
        assert!(
            (new[k] - (old[k] - deg[k])).abs() <= 0.0005 + 1e-9,
            "joint {k}: {} -> {} for an offset of {} deg",
            old[k],
            new[k],
            deg[k]
        );
    }
    assert_eq!(&new[3..], &old[3..], "the eyes keep their values");
    assert!(diff.contains(&format!("+{}", changed[0].1)), "{diff}");
    // The system clipboard, granted to the page as a technician's browser would: the copy
    // lands there and reads back as what the export shows.
    grant_clipboard(c, &format!("http://{}", bridge.addr)).await;
    let said = click_and_wait_log(c, "copy", "copied to the clipboard").await;
    let clip = c
        .execute_async(
            "navigator.clipboard.readText().then(arguments[0], (e) => arguments[0]('unreadable: ' + e))",
            vec![],
        )
        .await
        .unwrap();
    assert_eq!(
        clip.as_str(),
        Some(diff.as_str()),
        "the clipboard holds the iCub export: {said:?}"
    );
    // A refusal (a browser that does not allow it) is said, with the way out.
    js(
        c,
        "navigator.clipboard.writeText = () => Promise.reject(new DOMException('denied', 'NotAllowedError')); return 0",
    )
    .await;
    let said = click_and_wait_log(c, "copy", "the clipboard refused the iCub export").await;
    assert!(
        said.iter()
            .any(|l| l.contains("NotAllowedError: denied") && l.contains("use the download")),
        "{said:?}"
    );
    report["offline"] = json!({ "shown": shown, "truth": truth, "stats": stats(c).await });
    shot(c, "console-offline").await;
}

/// The basin explorer: a coarse map computed across frames while the page stays live.
async fn basin_map(c: &Client, report: &mut Value) {
    click(c, "basin-start").await;
    tokio::time::sleep(Duration::from_secs(3)).await;
    // The page still answers and draws while the map is computed.
    let during = raf_intervals(c, 30).await;
    let progress = js(c, "return document.getElementById('basin-bar').style.width").await;
    report["basin_progress_after_3s"] = progress.clone();
    report["basin_frame_interval_ms_max"] = json!(during.iter().copied().fold(0.0, f64::max));
    assert_ne!(progress, json!("0%"), "the basin map advances");
    shot(c, "console-basin").await;
    click(c, "basin-stop").await;
}

/// The last encoders the observer saw, and whether they were moving.
pub(crate) fn last_motion(seen: &Mutex<Seen>) -> Option<(bool, [f64; 3])> {
    seen.lock().unwrap().motion.last().map(|m| (m.1, m.2))
}

async fn live(c: &Client, bridge: Bridge, report: &mut Value) -> Bridge {
    let observer = observe(&bridge.addr);
    c.goto(&format!("http://{}/?token={}", bridge.addr, bridge.token))
        .await
        .unwrap();
    let s = wait_state(c, "the live console", 30, |s| !s.is_null()).await;
    assert_eq!(s["mode"], "live");
    let (_, backend) = first_frame(c).await;
    assert_eq!(
        backend, "WebGL2",
        "without a GPU the page falls back to WebGL2"
    );
    e2e::audit::catch_errors(c).await;
    checks::connection_feedback(c, &bridge, report).await;
    let pill = js(c, "return document.getElementById('conn').textContent").await;
    assert!(pill.as_str().unwrap().contains("in control"), "{pill}");
    confirm(c).await;
    wait_enabled(c, "run", 15).await;
    click(c, "run").await;
    checks::focus_moves_to_pause(c).await;
    during_run::workflow_keeps_its_step(c, &observer).await;
    let s = wait_state(c, "the live run to finish", 120, |s| s["run"] == "finished").await;
    assert_eq!(s["report"]["verdict"]["status"], "converged", "{s}");
    let truth = bridge.truth();
    let shown = displayed(c).await;
    check_within(&shown, truth, "live");

    // Verify on the robot, then apply the zero: at the verified pose the head is at its
    // true zero, so after the bridge applies the offsets its encoders read zero there.
    verify_and_apply(c, "live", 15).await;
    let deadline = Instant::now() + Duration::from_secs(5);
    while !observer
        .lock()
        .unwrap()
        .status
        .iter()
        .any(|s| s.1 == "zero_applied")
    {
        assert!(
            Instant::now() < deadline,
            "the observer never saw zero_applied"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    tokio::time::sleep(Duration::from_millis(300)).await;
    let (moving, enc) = last_motion(&observer).expect("motion seen");
    assert!(!moving, "the head rests at the zero pose");
    for (k, (_, sigma, _)) in shown.iter().enumerate() {
        assert!(
            enc[k].abs() <= SIGMAS * sigma + 2e-3,
            "joint {k} reads {} rad at the true zero after apply (sigma {sigma})",
            enc[k]
        );
    }
    report["live"] = json!({
        "shown": shown, "truth": truth, "encoders_at_zero_after_apply": enc,
        "stats": stats(c).await,
    });
    shot(c, "console-live").await;
    checks::layouts(c, report).await;
    checks::accessibility(c, "live, after a run", report).await;
    during_run::withdrawn_mid_run(c, &observer, report).await;
    during_run::background_tab_mid_run(c, &bridge, &observer, report).await;

    // Abort mid-run, the red STOP mid-run, and its key (Esc): the bridge must report the
    // head at rest soon after each.
    report["abort_to_stopped_ms"] = json!(interrupt_mid_run(c, &observer, "abort").await);
    report["stop_to_stopped_ms"] = json!(interrupt_mid_run(c, &observer, "stop").await);
    report["esc_to_stopped_ms"] = json!(interrupt_mid_run(c, &observer, "Escape").await);
    shot(c, "console-live-aborted").await;
    let s = state(c).await;
    assert!(
        s["status_line"]
            .as_str()
            .unwrap()
            .contains("aborted: STOP pressed on this page"),
        "the verdict says why the run ended: {s}"
    );
    checks::no_page_faults(c, "the live console").await;
    bridge
}

/// Starts a run, clicks `button` once the head moves, and checks the run ends aborted and
/// the observer sees the head at rest within a second (and still at rest after); returns
/// the milliseconds from the click to the head at rest.
async fn interrupt_mid_run(c: &Client, observer: &Mutex<Seen>, button: &str) -> u128 {
    confirm(c).await;
    wait_enabled(c, "run", 15).await;
    click(c, "run").await;
    let deadline = Instant::now() + Duration::from_secs(30);
    while !last_motion(observer).is_some_and(|m| m.0) {
        assert!(
            Instant::now() < deadline,
            "the head never moved before {button}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    if button == "Escape" {
        // The key, wherever the focus is.
        c.active_element()
            .await
            .unwrap()
            .send_keys("\u{e00c}")
            .await
            .unwrap();
    } else {
        click(c, button).await;
    }
    let clicked_at = Instant::now();
    let s = wait_state(c, &format!("the {button}"), 5, |s| s["run"] == "finished").await;
    assert_eq!(s["report"]["verdict"]["status"], "aborted", "{button}");
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let seen = observer.lock().unwrap().clone();
    let after: Vec<_> = seen.motion.iter().filter(|m| m.0 > clicked_at).collect();
    let stopped = after.iter().find(|m| !m.1).map(|m| m.0 - clicked_at);
    assert!(
        stopped.is_some_and(|d| d < Duration::from_millis(1000)),
        "head still moving after {button}: {after:?}"
    );
    assert!(
        after
            .iter()
            .filter(|m| m.0 > clicked_at + Duration::from_millis(1000))
            .all(|m| !m.1),
        "the head moved again after {button}"
    );
    stopped.unwrap().as_millis()
}

/// The bridge dies; a new one comes up on the same address with the same token: the page
/// shows the lost link (beside STOP too: a dead bridge stops nothing), reconnects with its
/// backoff as an observer only, and is in control again once Request control is clicked
/// (taking control is the technician's act, every time: issue 20, point 4).
async fn reconnect_after_restart(c: &Client, bridge: Bridge, report: &mut Value) {
    let (addr, token) = (bridge.addr.clone(), bridge.token.clone());
    bridge.kill();
    let killed = Instant::now();
    wait_state(c, "the lost link to show", 10, |s| {
        s["connected"] == false
            && s["connection"]
                .as_str()
                .unwrap_or("")
                .contains("reconnecting")
    })
    .await;
    let note = text_of(c, "stop-note").await;
    assert!(
        note.contains("bridge unreachable: the head may still be moving; use the robot's e-stop"),
        "{note}"
    );
    shot(c, "console-link-lost").await;
    tokio::time::sleep(Duration::from_secs(1)).await;
    let _bridge = Bridge::start(&addr, Some(&token));
    let restarted = Instant::now();
    wait_state(c, "the page to reconnect", 20, |s| s["connected"] == true).await;
    let back = restarted.elapsed();
    let pill = js(c, "return document.getElementById('conn').textContent").await;
    assert!(
        pill.as_str().unwrap().contains("observing only"),
        "the page took control again without a click: {pill}"
    );
    set_value(c, "token-in", &token).await;
    click(c, "request-control").await;
    wait_state(c, "control, on the technician's click", 10, |s| {
        s["connection"]
            .as_str()
            .unwrap_or("")
            .contains("in control")
    })
    .await;
    // A new connection: the confirmations are asked for again, and the checks gate motion
    // again: Run comes back once they are ticked and the IMU is live.
    assert!(!checked(c, "ws-clear").await && !checked(c, "limits-ok").await);
    assert!(!enabled(c, "run").await);
    confirm(c).await;
    wait_enabled(c, "run", 15).await;
    report["reconnect"] = json!({
        "bridge_down_ms": (restarted - killed).as_millis(),
        "restart_to_connected_ms": back.as_millis(),
    });
    shot(c, "console-reconnected").await;
}
