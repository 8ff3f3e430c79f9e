//! The console as a technician meets it (issue 13), clicked as a person would: a result that
//! stays where it came from, the connection's feedback, the workflow during a run, a
//! confirmation withdrawn mid-run, a background tab mid-run, the layout at four window
//! sizes, the accessibility audit, and a page that never throws.

use crate::e2e::audit::{axe, browser_log, catch_errors, caught_errors, page_faults};
use crate::e2e::*;
use fantoccini::Client;
use serde_json::{Value, json};
use std::time::{Duration, Instant};

/// How the page's .wasm came over the wire (the resource timing of the page's fetch).
pub async fn wasm_transfer(c: &Client) -> Value {
    let v = js(
        c,
        "const e = performance.getEntriesByType('resource').find(r => r.name.endsWith('headcal_web_bg.wasm'));
         return e ? { transfer: e.transferSize, encoded: e.encodedBodySize, decoded: e.decodedBodySize } : null",
    )
    .await;
    let (enc, dec) = (
        v["encoded"].as_f64().unwrap(),
        v["decoded"].as_f64().unwrap(),
    );
    assert!(
        enc < 0.5 * dec && enc < 1.5e6,
        "the .wasm is served compressed, under its 1.5 MB budget: {v}"
    );
    v
}

/// Issue 13, point 14: a value out of range is said where it is typed, with the range, and
/// blocks what depends on it (never clamped or ignored in silence).
pub async fn fields_say_what_is_wrong(c: &Client) {
    set_value(c, "truth-tilt-in", "-9999").await;
    set_value(c, "seed-in", "-1").await;
    wait_until(c, "the fields to say what is wrong", 5, || async {
        !enabled(c, "sim-start").await
    })
    .await;
    let err = text_of(c, "truth-err").await;
    assert!(err.contains("-40 to 40"), "{err}");
    assert!(text_of(c, "seed-err").await.contains("from 0"));
    let invalid = js(
        c,
        "return document.getElementById('truth-tilt-in').getAttribute('aria-invalid')",
    )
    .await;
    assert_eq!(invalid, json!("true"));
    set_value(c, "samples-in", "0").await;
    wait_until(c, "samples/pose to say its range", 5, || async {
        text_of(c, "samples-err").await.contains("1 to 100")
    })
    .await;
    for (id, v) in [
        ("truth-tilt-in", ""),
        ("seed-in", "1"),
        ("samples-in", "10"),
    ] {
        set_value(c, id, v).await;
    }
    wait_enabled(c, "sim-start", 5).await;
    assert!(text_of(c, "truth-err").await.is_empty());
}

/// Waits until the page shows an element (the next frame shows a panel a click asked for).
pub async fn wait_shown(c: &Client, id: &str) {
    wait_until(c, &format!("#{id} shown"), 5, || async {
        js(
            c,
            &format!("return document.getElementById('{id}').offsetParent !== null"),
        )
        .await
            == json!(true)
    })
    .await;
}

/// Polls an async condition until it holds.
pub async fn wait_until<F, Fut>(c: &Client, what: &str, secs: u64, cond: F)
where
    F: Fn() -> Fut,
    Fut: std::future::Future<Output = bool>,
{
    let deadline = Instant::now() + Duration::from_secs(secs);
    while !cond().await {
        if Instant::now() > deadline {
            let _ = shot(c, &format!("failed-{}", what.replace(' ', "-"))).await;
            panic!("timed out waiting for {what}: {}", state(c).await);
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// Issue 13, point 1: after an offline run (verified, applied), Live mode starts clean: no
/// estimate, no truth, no ticked step or confirmation, nothing to verify or apply; and
/// (point 8) neither the disconnect nor a tab switch while connected throws.
pub async fn offline_result_stays_offline(c: &Client, bridge: &Bridge) {
    catch_errors(c).await;
    let s = state(c).await;
    assert!(!s["report"].is_null() && !s["zero_applied"].is_null());
    click(c, "mode-live").await;
    let s = wait_state(c, "live mode", 5, |s| s["mode"] == "live").await;
    wait_shown(c, "url-in").await;
    assert!(
        s["report"].is_null() && s["truth"].is_null() && s["zero_applied"].is_null(),
        "{s}"
    );
    assert!(!checked(c, "ws-clear").await && !checked(c, "limits-ok").await);
    set_value(c, "url-in", &format!("ws://{}/ws", bridge.addr)).await;
    set_value(c, "token-in", &bridge.token).await;
    click(c, "connect").await;
    wait_state(c, "the bridge", 15, |s| s["connected"] == true).await;
    for id in ["verify", "apply", "dl-config", "run"] {
        assert!(!enabled(c, id).await, "#{id} after the switch");
    }
    let steps = js(
        c,
        "return [...document.querySelectorAll('#steps li')].map(li => li.className)",
    )
    .await;
    assert_ne!(
        steps[2], "done",
        "the workspace step is not carried: {steps}"
    );
    // A tab switch while connected, then a disconnect: no error on the page.
    click(c, "mode-offline").await;
    wait_state(c, "offline mode", 5, |s| s["mode"] == "offline").await;
    click(c, "mode-live").await;
    wait_shown(c, "connect").await;
    click(c, "connect").await;
    wait_state(c, "the bridge again", 15, |s| s["connected"] == true).await;
    click(c, "disconnect").await;
    wait_state(c, "disconnected", 5, |s| s["connected"] == false).await;
    // The socket's close event comes after the disconnect.
    tokio::time::sleep(Duration::from_millis(500)).await;
    let errors = caught_errors(c).await;
    assert!(errors.is_empty(), "the page threw: {errors:?}");
}

/// Issue 13, point 12 (and 13): a missing or wrong token is refused at once with the
/// reason; a token with spaces and an address without `/ws` connect; the example address
/// is the page's own; Watch only needs no token, and Request control then takes control;
/// typing in the fields adds nothing to the log. Ends connected, in control.
pub async fn connection_feedback(c: &Client, bridge: &Bridge, report: &mut Value) {
    let placeholder = js(
        c,
        "return document.getElementById('url-in').getAttribute('placeholder')",
    )
    .await;
    assert_eq!(placeholder, json!(format!("ws://{}/ws", bridge.addr)));
    let url = format!("ws://{}/ws", bridge.addr);
    set_value(c, "url-in", &url).await;

    set_value(c, "token-in", "").await;
    click(c, "connect").await;
    let s = wait_state(c, "a missing token refused", 2, |s| {
        s["connection"]
            .as_str()
            .unwrap_or("")
            .contains("no control token")
    })
    .await;
    assert!(enabled(c, "connect").await, "{s}");

    set_value(c, "token-in", "not-the-token").await;
    let t0 = Instant::now();
    click(c, "connect").await;
    let s = wait_state(c, "a wrong token refused", 5, |s| {
        s["connection"]
            .as_str()
            .unwrap_or("")
            .contains("refused this token")
    })
    .await;
    report["wrong_token_refused_ms"] = json!(t0.elapsed().as_millis());
    assert!(enabled(c, "connect").await, "Connect again at once: {s}");
    shot(c, "console-wrong-token").await;

    // A pasted token with spaces, an address without its path.
    set_value(c, "url-in", &format!("ws://{}", bridge.addr)).await;
    set_value(c, "token-in", &format!("  {}  ", bridge.token)).await;
    click(c, "connect").await;
    let s = wait_state(c, "the bridge (no /ws, spaces)", 15, |s| {
        s["connected"] == true
    })
    .await;
    assert!(
        s["connection"].as_str().unwrap().contains("in control"),
        "{s}"
    );
    let typed = js(c, "return document.getElementById('url-in').value").await;
    assert_eq!(typed, json!(url), "the address says what was used");
    click(c, "disconnect").await;
    wait_state(c, "disconnected", 5, |s| s["connected"] == false).await;

    // Watch only, then Request control (nobody else holds it).
    set_value(c, "token-in", "").await;
    click(c, "watch").await;
    let s = wait_state(c, "watching", 15, |s| s["connected"] == true).await;
    assert!(
        s["connection"].as_str().unwrap().contains("observing only"),
        "{s}"
    );
    let shown = js(
        c,
        "return getComputedStyle(document.getElementById('request-control')).display",
    )
    .await;
    assert_ne!(
        shown,
        json!("none"),
        "an observer is offered Request control"
    );
    set_value(c, "token-in", &bridge.token).await;
    click(c, "request-control").await;
    wait_state(c, "control", 10, |s| {
        s["connection"]
            .as_str()
            .unwrap_or("")
            .contains("in control")
    })
    .await;
    let log = text_of(c, "log").await;
    assert!(
        !log.contains("unknown field"),
        "typing makes no log noise: {log}"
    );
}

/// Issue 13, point 17: when Run disables under the focus, the focus goes to Pause.
pub async fn focus_moves_to_pause(c: &Client) {
    wait_until(c, "the focus on Pause", 5, || async {
        js(
            c,
            "return document.activeElement && document.activeElement.id",
        )
        .await
            == json!("pause")
    })
    .await;
}

/// Issue 13, point 16: the result and the STOP are on screen at the end of a run at
/// 1280×720 (and at 1400×900, 1920×1080 and a phone's width), and the confirmations sit
/// with Run; a screenshot of each.
pub async fn layouts(c: &Client, report: &mut Value) {
    let mut seen = serde_json::Map::new();
    for (w, h) in [(1280, 720), (1400, 900), (1920, 1080), (390, 844)] {
        if w < 600 {
            // A phone (390 x 844 CSS pixels at 3x, touch): a window cannot be that narrow.
            cdp(
                c,
                "Emulation.setDeviceMetricsOverride",
                json!({"width": w, "height": h, "deviceScaleFactor": 3, "mobile": true}),
            )
            .await;
        } else {
            // The page's viewport at w x h: the window is larger by its own frame.
            c.set_window_size(w, h).await.unwrap();
            raf_intervals(c, 2).await;
            let frame = js(
                c,
                "return [outerWidth - innerWidth, outerHeight - innerHeight]",
            )
            .await;
            let (fw, fh) = (
                frame[0].as_u64().unwrap() as u32,
                frame[1].as_u64().unwrap() as u32,
            );
            c.set_window_size(w + fw, h + fh).await.unwrap();
        }
        js(c, "window.scrollTo(0, 0); return 0").await;
        raf_intervals(c, 3).await;
        let v = js(
            c,
            "const vis = (id) => { const r = document.getElementById(id).getBoundingClientRect();
               return r.width > 0 && r.top >= 0 && r.bottom <= innerHeight && r.left >= 0 && r.right <= innerWidth; };
             const top = (id) => document.getElementById(id).getBoundingClientRect().top;
             return { inner: [innerWidth, innerHeight], stop: vis('stop'), verdict: vis('verdict'),
               verdict_text: document.getElementById('verdict').textContent,
               header_fraction: document.querySelector('header').getBoundingClientRect().height / innerHeight,
               confirm_to_run_px: Math.abs(top('ws-clear') - top('run')) }",
        )
        .await;
        shot(c, &format!("console-{w}x{h}")).await;
        assert_eq!(v["stop"], true, "STOP on screen at {w}x{h}: {v}");
        assert!(
            v["verdict"] == true && v["verdict_text"].as_str().unwrap().contains("converged"),
            "the result on screen at {w}x{h}: {v}"
        );
        assert!(
            v["confirm_to_run_px"].as_f64().unwrap() < 160.0,
            "the confirmations sit with Run at {w}x{h}: {v}"
        );
        if w < 600 {
            // A phone: the header scrolls away, the STOP stays.
            js(c, "window.scrollTo(0, 600); return 0").await;
            raf_intervals(c, 3).await;
            let stop = js(
                c,
                "const r = document.getElementById('stop').getBoundingClientRect(); return r.top >= 0 && r.bottom <= innerHeight",
            )
            .await;
            assert_eq!(stop, json!(true), "STOP stays on a phone's screen");
            js(c, "window.scrollTo(0, 0); return 0").await;
        }
        seen.insert(format!("{w}x{h}"), v);
    }
    cdp(c, "Emulation.clearDeviceMetricsOverride", json!({})).await;
    c.set_window_size(1600, 1900).await.unwrap();
    report["layouts"] = Value::Object(seen);
}

/// Issue 13, point 17: axe-core finds no serious or critical violation.
pub async fn accessibility(c: &Client, when: &str, report: &mut Value) {
    let Some(violations) = axe(c).await else {
        return;
    };
    report["axe_serious_or_critical"] = json!(violations.len());
    assert!(
        violations.is_empty(),
        "axe-core ({when}): {}",
        serde_json::to_string_pretty(&violations).unwrap()
    );
}

/// Issue 13, point 8: nothing on the page threw, no request failed with a 404 (the
/// favicon), no freed closure was called.
pub async fn no_page_faults(c: &Client, what: &str) {
    let errors = caught_errors(c).await;
    assert!(errors.is_empty(), "{what} threw: {errors:?}");
    // A marker first, so that an empty log means a clean page, not a deaf channel.
    js(c, "console.error('e2e log marker'); return 0").await;
    let log = browser_log(c).await;
    assert!(
        log.iter().any(|(_, m)| m.contains("e2e log marker")),
        "the browser's log is read: {log:?}"
    );
    let faults = page_faults(&log);
    assert!(faults.is_empty(), "{what}: {faults:#?}");
}

/// Issue 13, point 18: on a slow link (1.5 Mbit/s, no cache) the page shows how far the
/// download is, and the compressed .wasm loads in a fraction of the 21.8 s it took raw.
pub async fn loading_shows_progress(c: &Client, bridge: &Bridge, report: &mut Value) {
    cdp(c, "Network.enable", json!({})).await;
    cdp(
        c,
        "Network.setCacheDisabled",
        json!({"cacheDisabled": true}),
    )
    .await;
    let bytes_per_s = 1.5e6 / 8.0;
    cdp(
        c,
        "Network.emulateNetworkConditions",
        json!({"offline": false, "latency": 40, "downloadThroughput": bytes_per_s, "uploadThroughput": bytes_per_s}),
    )
    .await;
    let t0 = Instant::now();
    c.goto(&format!("http://{}/?view=off", bridge.addr))
        .await
        .unwrap();
    let mut progress = Vec::new();
    let mut shot_taken = false;
    loop {
        let v = js(
            c,
            "const b = document.getElementById('hc-loading-bar'), t = document.getElementById('hc-loading-text');
             return window.headcal ? 'ready' : (b ? [b.value, b.max, t.textContent] : null)",
        )
        .await;
        if v == json!("ready") {
            break;
        }
        if let Some(a) = v.as_array() {
            let (value, max) = (a[0].as_f64().unwrap_or(0.0), a[1].as_f64().unwrap_or(1.0));
            if value > 0.0 && value < max {
                if !shot_taken {
                    shot(c, "console-loading").await;
                    shot_taken = true;
                }
                progress.push(value / max);
            }
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the page never loaded: {v}"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    let loaded = t0.elapsed();
    cdp(
        c,
        "Network.emulateNetworkConditions",
        json!({"offline": false, "latency": 0, "downloadThroughput": -1, "uploadThroughput": -1}),
    )
    .await;
    cdp(
        c,
        "Network.setCacheDisabled",
        json!({"cacheDisabled": false}),
    )
    .await;
    assert!(
        progress.len() >= 2 && progress.windows(2).all(|w| w[1] >= w[0]),
        "the progress bar moved while the .wasm loaded: {progress:?}"
    );
    report["load_at_1_5_mbit_s_ms"] = json!(loaded.as_millis());
    report["loading_progress_seen"] = json!(progress);
}
