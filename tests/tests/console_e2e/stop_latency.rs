//! Issue 20, point 3: STOP's latency in the page, measured where it matters: from the
//! technician's key (Esc) or click on STOP to the `stop` frame handed to the WebSocket,
//! over many presses during live runs, with the 3D view drawing on software GL (a browser
//! without a GPU: WebGL2 on SwiftShader), as the issue's walkthrough met it.
//!
//! The page's own clock times both ends: a capture listener takes the press's event time
//! (`event.timeStamp`, when the browser made the event from the input), a wrapper of
//! `WebSocket.prototype.send` the moment a `stop` frame is sent. Run alone with
//! `HEADCAL_E2E=1 cargo test -p headcal-tests --test console_e2e stop_latency -- --nocapture`
//! (docs/benchmarks.md has the figure).

use headcal_tests::e2e::*;
use serde_json::{Value, json};
use std::time::{Duration, Instant};

/// Presses timed (half Esc, half clicks); the issue asks for at least 50.
const PRESSES: usize = 50;

/// The presses to time: [`PRESSES`], or `HEADCAL_STOP_PRESSES` for a shorter diagnostic run
/// (its figures are not the issue's, which wants at least 50; the report says how many).
fn presses() -> usize {
    std::env::var("HEADCAL_STOP_PRESSES")
        .ok()
        .and_then(|v| v.parse().ok())
        .filter(|&n| n >= 2)
        .unwrap_or(PRESSES)
}
/// The issue's target for the 99th percentile (ms): reported, met or not.
const P99_TARGET_MS: f64 = 100.0;
/// What the test holds on any machine (ms): a STOP that waited for the next frame took
/// 0.6-1.2 s (the issue's walkthrough) on frames that come up to 0.6 s apart here.
const P99_MS: f64 = 250.0;

/// Records presses of STOP and the `stop` frames sent, on the page's clock.
const INSTRUMENT: &str = r#"
if (!window.__stopTiming) {
  const t = { presses: [], sends: [], frameGapMax: 0, frameGapsOver250: 0, frames: 0,
              events: [], longTasks: [] };
  window.__stopTiming = t;
  // The frames' gaps: a STOP that waited for the next frame waited this long.
  let last = performance.now();
  const frame = ts => {
    const gap = ts - last; last = ts; t.frames++;
    if (gap > t.frameGapMax) t.frameGapMax = gap;
    if (gap > 250) t.frameGapsOver250++;
    requestAnimationFrame(frame);
  };
  requestAnimationFrame(frame);
  // What delays a press (the Event Timing API): the wait for the main thread before its
  // handler ran (input delay) against the handler's own time; and every long task.
  try {
    new PerformanceObserver(list => {
      for (const e of list.getEntries()) {
        if (e.name === 'keydown' || e.name === 'click' || e.name === 'pointerdown')
          t.events.push({ name: e.name, start: e.startTime, delay: e.processingStart - e.startTime,
                          handler: e.processingEnd - e.processingStart, duration: e.duration });
      }
    }).observe({ type: 'event', durationThreshold: 16, buffered: true });
    new PerformanceObserver(list => {
      for (const e of list.getEntries()) t.longTasks.push({ start: e.startTime, duration: e.duration });
    }).observe({ type: 'longtask', buffered: true });
  } catch (e) { t.observerError = String(e); }
  document.addEventListener('keydown', e => {
    if (e.key === 'Escape') t.presses.push(e.timeStamp);
  }, true);
  document.addEventListener('click', e => {
    if (e.target && e.target.closest && e.target.closest('#stop')) t.presses.push(e.timeStamp);
  }, true);
  const send = WebSocket.prototype.send;
  WebSocket.prototype.send = function (data) {
    if (typeof data === 'string' && data.includes('"type":"stop"')) t.sends.push(performance.now());
    return send.call(this, data);
  };
}
return 0;
"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stop_latency_from_press_to_the_wire_during_runs() {
    if !should_run("STOP latency end-to-end test") {
        return;
    }
    let _one = one_browser_at_a_time().await;
    let downloads = artifacts().join("downloads-stop");
    std::fs::create_dir_all(&downloads).unwrap();
    let bridge = Bridge::start("127.0.0.1:0", None);
    let observer = observe(&bridge.addr);
    let (_driver, c) = browser(&["--disable-gpu"], &downloads).await;
    c.goto(&format!("http://{}/?token={}", bridge.addr, bridge.token))
        .await
        .unwrap();
    wait_state(&c, "the live console", 30, |s| s["mode"] == "live").await;
    let (_, backend) = first_frame(&c).await;
    assert_eq!(backend, "WebGL2", "software GL: WebGL2 on SwiftShader");
    click(&c, "connect").await;
    wait_state(&c, "control", 30, |s| s["connected"] == true).await;
    // Issue 20, point 11: what a screen reader meets first.
    let a11y = js(
        &c,
        "return { h1: document.querySelectorAll('h1').length,
                  stop: document.getElementById('stop').getAttribute('aria-label'),
                  current: [...document.querySelectorAll('#steps li[aria-current=step] .sr')].map(e => e.textContent),
                  done: [...document.querySelectorAll('#steps li.done .sr')].map(e => e.textContent) }",
    )
    .await;
    assert_eq!(a11y["h1"], 1, "{a11y}");
    assert_eq!(a11y["stop"], "STOP (Esc)", "{a11y}");
    assert_eq!(a11y["current"], json!(["current step: "]), "{a11y}");
    assert!(
        a11y["done"]
            .as_array()
            .is_some_and(|d| !d.is_empty() && d.iter().all(|t| t == "done: ")),
        "{a11y}"
    );
    js(&c, INSTRUMENT).await;
    let mut latencies = Vec::new();
    let mut parts = Vec::new();
    for i in 0..presses() {
        let how = if i % 2 == 0 { "Escape" } else { "stop" };
        confirm(&c).await;
        wait_enabled(&c, "run", 30).await;
        click(&c, "run").await;
        // During the run: once the head moves, after a varying part of the move.
        let deadline = Instant::now() + Duration::from_secs(30);
        while !crate::last_motion(&observer).is_some_and(|m| m.0) {
            assert!(Instant::now() < deadline, "press {i}: the head never moved");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        tokio::time::sleep(Duration::from_millis(37 * (i as u64 % 7))).await;
        if how == "Escape" {
            c.active_element()
                .await
                .unwrap()
                .send_keys("\u{e00c}")
                .await
                .unwrap();
        } else {
            click(&c, "stop").await;
        }
        wait_state(&c, &format!("the run to end after {how}"), 10, |s| {
            s["run"] == "finished"
        })
        .await;
        let t = js(&c, "return window.__stopTiming").await;
        let (presses, sends) = (floats(&t["presses"]), floats(&t["sends"]));
        assert_eq!(presses.len(), i + 1, "press {i} ({how}) not seen: {t}");
        let pressed = presses[i];
        let sent = sends
            .iter()
            .copied()
            .find(|&s| s >= pressed)
            .unwrap_or_else(|| panic!("press {i} ({how}): no stop frame sent after it: {t}"));
        // The Event Timing entry of this press, when it took 16 ms or more.
        let timing = t["events"]
            .as_array()
            .into_iter()
            .flatten()
            .find(|e| {
                e["start"]
                    .as_f64()
                    .is_some_and(|s| (s - pressed).abs() < 1.0)
            })
            .cloned();
        let delay = timing.as_ref().and_then(|e| e["delay"].as_f64());
        let handler = timing.as_ref().and_then(|e| e["handler"].as_f64());
        latencies.push((how, sent - pressed));
        parts.push(json!({ "how": how, "ms": sent - pressed, "input_delay_ms": delay, "handler_ms": handler }));
        // Let the page see the head at rest before the next run.
        tokio::time::sleep(Duration::from_millis(300)).await;
    }
    let mut ms: Vec<f64> = latencies.iter().map(|l| l.1).collect();
    ms.sort_by(f64::total_cmp);
    let pct = |p: f64| ms[((p * ms.len() as f64).ceil() as usize).clamp(1, ms.len()) - 1];
    let by = |how: &str| -> Vec<f64> {
        latencies
            .iter()
            .filter(|l| l.0 == how)
            .map(|l| l.1)
            .collect()
    };
    let t_end = js(&c, "return window.__stopTiming").await;
    let max_of = |key: &str| {
        parts
            .iter()
            .filter_map(|p| p[key].as_f64())
            .fold(0.0f64, f64::max)
    };
    let long: Vec<f64> = t_end["longTasks"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|e| e["duration"].as_f64())
        .collect();
    let uptime = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let report = json!({
        "presses": ms.len(),
        "backend": backend,
        "p50_ms": pct(0.50),
        "p95_ms": pct(0.95),
        "p99_ms": pct(0.99),
        "max_ms": ms[ms.len() - 1],
        "esc_ms": by("Escape"),
        "click_ms": by("stop"),
        "frame_gap_max_ms": t_end["frameGapMax"],
        "frame_gaps_over_250_ms": t_end["frameGapsOver250"],
        "frames_seen": t_end["frames"],
        "frames": stats(&c).await,
        "input_delay_ms_max": max_of("input_delay_ms"),
        "handler_ms_max": max_of("handler_ms"),
        "long_tasks": long.len(),
        "long_task_ms_max": long.iter().copied().fold(0.0f64, f64::max),
        "observer_error": t_end["observerError"],
        "presses_timed": parts,
        "loadavg": uptime.trim(),
    });
    println!(
        "stop-latency: p99 {:.1} ms, the {P99_TARGET_MS} ms target {}: {report}",
        pct(0.99),
        if pct(0.99) <= P99_TARGET_MS {
            "met"
        } else {
            "NOT met"
        }
    );
    std::fs::write(
        artifacts().join("stop-latency.json"),
        serde_json::to_string_pretty(&report).unwrap(),
    )
    .unwrap();
    assert!(
        pct(0.99) <= P99_MS,
        "STOP's p99 from press to the wire is {} ms (> {P99_MS} ms): {report}",
        pct(0.99)
    );
    c.close().await.unwrap();
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default()
}
