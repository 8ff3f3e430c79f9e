//! Two habits of technicians, clicked through against a real bridge (issue 13, points 2 and
//! 7): STOP pressed in whichever tab is in front (an observer's included), and a page
//! reloaded mid-run.

use crate::e2e::*;
use crate::last_motion;
use std::time::{Duration, Instant};

/// Issue 13, point 2: a second console tab observes; its STOP stops the head of the first
/// tab's run (the bridge takes `stop` from every session, and says so), the second tab shows
/// the bridge's answer, and the first tab's run ends saying it was stopped.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_observers_stop_stops_the_head() {
    if !should_run("observer STOP end-to-end test") {
        return;
    }
    let _one = one_browser_at_a_time().await;
    let bridge = Bridge::start("127.0.0.1:0", None);
    let observer = observe(&bridge.addr);
    let downloads = artifacts().join("downloads-observer");
    std::fs::create_dir_all(&downloads).unwrap();
    let (_driver, c) = browser(&["--disable-gpu"], &downloads).await;
    let page = format!("http://{}/?token={}", bridge.addr, bridge.token);
    c.goto(&page).await.unwrap();
    wait_state(&c, "the console", 30, |s| !s.is_null()).await;
    click(&c, "connect").await;
    wait_state(&c, "the controller", 15, |s| s["connected"] == true).await;
    let first = c.window().await.unwrap();
    let tab = c.new_window(true).await.unwrap();
    c.switch_to_window(tab.handle.clone()).await.unwrap();
    c.goto(&page).await.unwrap();
    wait_state(&c, "the second console", 30, |s| !s.is_null()).await;
    click(&c, "connect").await;
    wait_state(&c, "the observer", 15, |s| {
        s["connection"]
            .as_str()
            .unwrap_or("")
            .contains("observing only")
    })
    .await;
    // The run starts in the first tab.
    c.switch_to_window(first.clone()).await.unwrap();
    confirm(&c).await;
    wait_enabled(&c, "run", 15).await;
    click(&c, "run").await;
    let deadline = Instant::now() + Duration::from_secs(30);
    while !last_motion(&observer).is_some_and(|m| m.0) {
        assert!(Instant::now() < deadline, "the head never moved");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    c.switch_to_window(tab.handle).await.unwrap();
    click(&c, "stop").await;
    let clicked = Instant::now();
    let s = wait_state(&c, "the bridge's answer to the STOP", 5, |s| {
        s["stop_answer"] == "Stopped"
    })
    .await;
    assert!(
        text_of(&c, "stop-note").await.contains("head stopped"),
        "{s}"
    );
    tokio::time::sleep(Duration::from_millis(1200)).await;
    let seen = observer.lock().unwrap().clone();
    let rest = seen
        .motion
        .iter()
        .find(|m| m.0 > clicked && !m.1)
        .map(|m| m.0 - clicked);
    assert!(
        rest.is_some_and(|d| d < Duration::from_millis(1000)),
        "the observer's STOP did not stop the head: {rest:?}"
    );
    c.close_window().await.unwrap();
    c.switch_to_window(first).await.unwrap();
    let s = wait_state(&c, "the first tab's run ended", 5, |s| {
        s["run"] == "finished"
    })
    .await;
    assert!(
        s["end_reason"].as_str().unwrap_or("").contains("stopped"),
        "the controller says why its run ended: {s}"
    );
    c.close().await.unwrap();
}

/// Issue 13, point 7: the page reloaded mid-run; the bridge stops the head, and the
/// reloaded page says a run was interrupted and how to replay its recording.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reload_mid_run_says_the_run_was_interrupted() {
    if !should_run("reload mid-run end-to-end test") {
        return;
    }
    let _one = one_browser_at_a_time().await;
    let data = artifacts().join("reload-data");
    let _ = std::fs::remove_dir_all(&data);
    std::fs::create_dir_all(&data).unwrap();
    let bridge = Bridge::start_recording("127.0.0.1:0", None, Some(&data));
    let observer = observe(&bridge.addr);
    let (_driver, c) = browser(&["--disable-gpu"], &data).await;
    c.goto(&format!("http://{}/?token={}", bridge.addr, bridge.token))
        .await
        .unwrap();
    wait_state(&c, "the console", 30, |s| !s.is_null()).await;
    click(&c, "connect").await;
    wait_state(&c, "the bridge", 15, |s| s["connected"] == true).await;
    confirm(&c).await;
    wait_enabled(&c, "run", 15).await;
    click(&c, "run").await;
    let deadline = Instant::now() + Duration::from_secs(30);
    while !last_motion(&observer).is_some_and(|m| m.0) {
        assert!(Instant::now() < deadline, "the head never moved");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    c.refresh().await.unwrap();
    let reloaded = Instant::now();
    wait_state(&c, "the reloaded console", 30, |s| !s.is_null()).await;
    click(&c, "connect").await;
    let s = wait_state(&c, "the interrupted run shown", 15, |s| {
        !s["interrupted"].is_null()
    })
    .await;
    let said = s["interrupted"].as_str().unwrap();
    assert!(
        said.contains("a run was interrupted") && said.contains("headcal replay session-"),
        "{said}"
    );
    assert!(
        text_of(&c, "interrupted-text")
            .await
            .contains("headcal replay")
    );
    let seen = observer.lock().unwrap().clone();
    assert!(
        seen.motion
            .iter()
            .any(|m| m.0 > reloaded && m.0 < reloaded + Duration::from_secs(3) && !m.1),
        "the bridge stopped the head after the reload"
    );
    shot(&c, "console-interrupted").await;
    c.close().await.unwrap();
}
