//! Where the console's frame time goes in headless Chromium without a GPU: the frame
//! interval of the same page with the 3D view at full resolution (`?scale=1`) at 4 samples,
//! at 1 sample (`?msaa=1`), off (`?view=off`), in a smaller window, and of an empty page,
//! all in one browser; idle, and while an offline calibration runs; then the default page,
//! whose view adapts its resolution (crate `headcal_web::quality`), while calibrating.
//!
//! A measurement, not a check: ignored by `cargo test`; `scripts/bench-web.sh` runs it and
//! prints one `frame-probe:` JSON line for docs/benchmarks.md.

use fantoccini::Client;
use headcal_tests::e2e::*;
use serde_json::{Value, json};
use std::time::Duration;

fn summary(v: &[f64]) -> Value {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let mean = s.iter().sum::<f64>() / s.len() as f64;
    let p95 = s[((s.len() as f64 * 0.95) as usize).min(s.len() - 1)];
    json!({ "frames": s.len(), "mean_ms": (mean * 10.0).round() / 10.0, "p95_ms": p95, "fps": (1000.0 / mean).round() })
}

async fn probe(c: &Client, url: &str) -> Value {
    c.goto(url).await.unwrap();
    tokio::time::sleep(Duration::from_millis(2500)).await;
    let frames = raf_intervals(c, 120).await;
    let canvas = js(
        c,
        "const v = document.getElementById('view'); return v ? [v.width, v.height] : null",
    )
    .await;
    let mut out = summary(&frames);
    out["canvas_px"] = canvas;
    let st = stats(c).await;
    out["backend"] = st["backend"].clone();
    out["render_scale"] = st["render_scale"].clone();
    out
}

/// The same as [`probe`], while the offline demo calibrates (`settle_ms` after loading).
async fn probe_calibrating(c: &Client, url: &str, settle_ms: u64) -> Value {
    c.goto(url).await.unwrap();
    wait_state(c, "the console to load", 30, |s| !s.is_null()).await;
    tokio::time::sleep(Duration::from_millis(settle_ms)).await;
    click(c, "sim-start").await;
    click(c, "ws-clear").await;
    click(c, "limits-ok").await;
    wait_enabled(c, "run", 15).await;
    click(c, "run").await;
    tokio::time::sleep(Duration::from_millis(1000)).await;
    let frames = raf_intervals(c, 120).await;
    let s = state(c).await;
    assert_eq!(
        s["calibrating"], true,
        "still calibrating while measured: {s}"
    );
    let mut out = summary(&frames);
    out["render_scale"] = stats(c).await["render_scale"].clone();
    out["canvas_px"] = js(
        c,
        "const v = document.getElementById('view'); return [v.width, v.height]",
    )
    .await;
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "a measurement: scripts/bench-web.sh runs it"]
async fn frame_interval_by_what_the_page_draws() {
    if !should_run("frame probe") {
        return;
    }
    let bridge = Bridge::start("127.0.0.1:0", None);
    let base = format!("http://{}/", bridge.addr);
    let (_driver, c) = browser(&["--disable-gpu"], &artifacts()).await;
    let mut out = json!({});
    let full = format!("{base}?scale=1");
    out["empty_page"] = probe(&c, "about:blank").await;
    out["msaa4"] = probe(&c, &full).await;
    out["msaa1"] = probe(&c, &format!("{full}&msaa=1")).await;
    out["view_off"] = probe(&c, &format!("{base}?view=off")).await;
    out["view_off_calibrating"] = probe_calibrating(&c, &format!("{base}?view=off"), 0).await;
    out["msaa4_calibrating"] = probe_calibrating(&c, &full, 0).await;
    out["msaa1_calibrating"] = probe_calibrating(&c, &format!("{full}&msaa=1"), 0).await;
    // The default page: its view measures itself for a few seconds, then calibrates.
    out["adaptive_calibrating"] = probe_calibrating(&c, &base, 8000).await;
    c.set_window_size(900, 1000).await.unwrap();
    out["small_window_msaa4"] = probe(&c, &full).await;
    out["small_window_msaa1"] = probe(&c, &format!("{full}&msaa=1")).await;
    out["small_window_msaa4_calibrating"] = probe_calibrating(&c, &full, 0).await;
    println!("frame-probe: {}", serde_json::to_string(&out).unwrap());
    c.close().await.unwrap();
}
