//! During a live run (issue 13): the workflow holds its step, a withdrawn confirmation
//! pauses the run and stops the head, and a background tab does not end it.

use crate::e2e::*;
use crate::last_motion;
use fantoccini::Client;
use serde_json::{Value, json};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Issue 13, point 10: while the head moves, the workflow stays on "Run the calibration"
/// (step 5), steps 1 to 4 done.
pub async fn workflow_keeps_its_step(c: &Client, observer: &Mutex<Seen>) {
    let mut checked_moving = 0;
    let deadline = Instant::now() + Duration::from_secs(60);
    while checked_moving < 5 {
        assert!(Instant::now() < deadline, "the head never moved");
        if last_motion(observer).is_some_and(|m| m.0) {
            let steps = js(
                c,
                "return [...document.querySelectorAll('#steps li')].map(li => li.className)",
            )
            .await;
            let s = state(c).await;
            if s["run"] == "finished" {
                break;
            }
            assert_eq!(
                steps,
                json!([
                    "done", "done", "done", "done", "current", "pending", "pending", "pending"
                ]),
                "{s}"
            );
            checked_moving += 1;
        }
        tokio::time::sleep(Duration::from_millis(60)).await;
    }
    assert!(
        checked_moving > 0,
        "the workflow was seen while the head moved"
    );
}

/// Waits until the observer sees the head moving.
async fn head_moving(observer: &Mutex<Seen>, what: &str) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while !last_motion(observer).is_some_and(|m| m.0) {
        assert!(Instant::now() < deadline, "the head never moved {what}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// When the head was first seen at rest after `since`, and whether it moved again after.
fn rest_after(observer: &Mutex<Seen>, since: Instant) -> (Option<Duration>, bool) {
    let seen = observer.lock().unwrap().clone();
    let after: Vec<_> = seen.motion.iter().filter(|m| m.0 > since).collect();
    let rest = after.iter().find(|m| !m.1).map(|m| m.0 - since);
    let moved_later = rest.is_some_and(|r| {
        after
            .iter()
            .any(|m| m.0 > since + r + Duration::from_millis(300) && m.1)
    });
    (rest, moved_later)
}

/// Issue 13, points 3 and 11: unticking "workspace clear" mid-run stops the head and pauses
/// the run, which says PAUSED and never "stalled"; ticked again, Run goes on to the end.
pub async fn withdrawn_mid_run(c: &Client, observer: &Mutex<Seen>, report: &mut Value) {
    confirm(c).await;
    wait_enabled(c, "run", 15).await;
    click(c, "run").await;
    head_moving(observer, "before the confirmation was withdrawn").await;
    click(c, "ws-clear").await;
    let t0 = Instant::now();
    let s = wait_state(c, "the run paused", 5, |s| s["run"] == "paused").await;
    assert!(
        s["pause_reason"].as_str().unwrap().contains("workspace"),
        "{s}"
    );
    // Paused for 3 s: the head at rest within a second and not moving again, no stall.
    let quiet = t0 + Duration::from_secs(3);
    while Instant::now() < quiet {
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let (rest, moved) = rest_after(observer, t0);
    assert!(
        rest.is_some_and(|d| d < Duration::from_millis(1000)),
        "the head kept moving after the confirmation was withdrawn: {rest:?}"
    );
    assert!(!moved, "the head moved while paused");
    report["withdraw_to_stopped_ms"] = json!(rest.unwrap().as_millis());
    let verdict = text_of(c, "verdict").await;
    let class = js(c, "return document.getElementById('verdict').className").await;
    assert!(
        verdict.contains("PAUSED") && class.as_str().unwrap().contains("paused"),
        "{verdict} / {class}"
    );
    let log = text_of(c, "log").await;
    assert!(!log.contains("stalled"), "paused is not stalled: {log}");
    shot(c, "console-paused").await;
    assert!(!enabled(c, "run").await, "Run waits for the confirmation");
    click(c, "ws-clear").await;
    wait_enabled(c, "run", 15).await;
    click(c, "run").await;
    let s = wait_state(c, "the resumed run to finish", 120, |s| {
        s["run"] == "finished"
    })
    .await;
    assert_eq!(s["report"]["verdict"]["status"], "converged", "{s}");
}

/// Issue 13, point 6: mid-run, a second console tab comes to the front for 10 s (its page
/// connects, and observes): the first tab is hidden, draws no frames, and its run goes on
/// (the head keeps moving, no watchdog) to the end.
pub async fn background_tab_mid_run(
    c: &Client,
    bridge: &Bridge,
    observer: &Mutex<Seen>,
    report: &mut Value,
) {
    confirm(c).await;
    wait_enabled(c, "run", 15).await;
    js(
        c,
        "window.__hidden = 0; window.__frames = 0;
         document.addEventListener('visibilitychange', () => { if (document.hidden) __hidden++; });
         const f = () => { __frames++; requestAnimationFrame(f); }; requestAnimationFrame(f);
         return 0",
    )
    .await;
    click(c, "run").await;
    head_moving(observer, "before the tab went to the background").await;
    let first = c.window().await.unwrap();
    let before = state(c).await["iterations"].as_u64().unwrap();
    let frames_before = js(c, "return __frames").await.as_u64().unwrap();
    let tab = c.new_window(true).await.unwrap();
    c.switch_to_window(tab.handle).await.unwrap();
    c.goto(&format!("http://{}/?token={}", bridge.addr, bridge.token))
        .await
        .unwrap();
    wait_state(c, "the second console", 30, |s| !s.is_null()).await;
    click(c, "connect").await;
    let s = wait_state(c, "the second console connected", 15, |s| {
        s["connected"] == true
    })
    .await;
    assert!(
        s["connection"].as_str().unwrap().contains("observing only"),
        "the second tab observes: {s}"
    );
    shot(c, "console-second-tab").await;
    let t0 = Instant::now();
    let moves_at = |since: Instant| {
        let seen = observer.lock().unwrap();
        seen.motion
            .windows(2)
            .filter(|w| w[1].0 > since && w[1].1 && !w[0].1)
            .count()
    };
    while t0.elapsed() < Duration::from_secs(10) {
        let watchdog = observer
            .lock()
            .unwrap()
            .status
            .iter()
            .any(|s| s.0 > t0 && s.1 == "watchdog");
        assert!(
            !watchdog,
            "the bridge's watchdog fired while the tab was in the background"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let moves = moves_at(t0);
    c.close_window().await.unwrap();
    c.switch_to_window(first).await.unwrap();
    let hidden = js(c, "return __hidden").await.as_u64().unwrap();
    let frames = js(c, "return __frames").await.as_u64().unwrap() - frames_before;
    assert!(hidden >= 1, "the first tab was hidden behind the second");
    let s = wait_state(c, "the run after the background spell", 120, |s| {
        s["run"] == "finished"
    })
    .await;
    assert_eq!(s["report"]["verdict"]["status"], "converged", "{s}");
    let after = s["iterations"].as_u64().unwrap();
    assert!(
        moves >= 1,
        "the run went on while in the background: {moves} moves started in 10 s"
    );
    report["background_tab"] = json!({
        "hidden_events": hidden, "frames_drawn_during_10_s": frames,
        "moves_started_in_background": moves, "iterations_before": before, "iterations_after": after,
        "ticker": js(c, "return window.headcal.ticker()").await,
    });
}
