//! Issue 20, point 11: the console at 1366 x 768 and 1920 x 1080 as a technician meets it
//! after a run on the realistic head: STOP stays at the top right with a long note beside
//! it, no text is cut at its box's edge, a disabled Run does not look primary. Screenshots
//! go to tests/artifacts/console-layout-*.png. Run alone with
//! `HEADCAL_E2E=1 cargo test -p headcal-tests --test console_e2e layout -- --nocapture`.

use headcal_tests::e2e::{self, *};
use serde_json::json;

/// What is cut or out of place on the page now, in words (empty: nothing).
const AUDIT: &str = r#"
const bad = [];
const stop = document.getElementById('stop').getBoundingClientRect();
const bar = document.querySelector('.hc-bar').getBoundingClientRect();
if (stop.top > bar.top + 20 || bar.right - stop.right > 40 || stop.right > innerWidth)
  bad.push(`STOP out of place: ${JSON.stringify(stop)} in bar ${JSON.stringify(bar)}`);
// Text cut at its own box: wider content than the box, and the box does not scroll it
// into view (scrollable regions such as the log and Table III are meant to scroll).
for (const el of document.querySelectorAll('#hc-root *')) {
  const cs = getComputedStyle(el);
  if (cs.display === 'none' || !el.textContent.trim()) continue;
  const scrolls = ['auto', 'scroll'].includes(cs.overflowX);
  if (!scrolls && (cs.overflowX === 'hidden' || cs.textOverflow === 'ellipsis') && el.scrollWidth > el.clientWidth + 1)
    bad.push(`cut: #${el.id || el.tagName} ${el.textContent.slice(0, 60)}`);
}
for (const id of ['snippet', 'model-result', 'meta']) {
  const el = document.getElementById(id);
  if (el && el.scrollWidth > el.clientWidth + 1)
    bad.push(`#${id} wider than its box: ${el.scrollWidth} > ${el.clientWidth}`);
}
const panels = [...document.querySelectorAll('.panel')].filter(p => !p.querySelector('#table3') && !p.querySelector('.hc-log'));
for (const p of panels)
  if (p.scrollWidth > p.clientWidth + 1) bad.push(`panel ${p.id || p.querySelector('h2')?.textContent} overflows: ${p.scrollWidth} > ${p.clientWidth}`);
const run = document.getElementById('run');
if (run.disabled && getComputedStyle(run).backgroundColor === getComputedStyle(document.getElementById('sim-start')).backgroundColor && !document.getElementById('sim-start').disabled)
  bad.push('a disabled Run looks like the primary button');
return bad;
"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn layout_at_1366_and_1920_with_a_long_stop_note() {
    if !should_run("console layout end-to-end test") {
        return;
    }
    let _one = one_browser_at_a_time().await;
    let downloads = artifacts().join("downloads-layout");
    std::fs::create_dir_all(&downloads).unwrap();
    let addr = e2e::static_files::serve(root());
    let (_driver, c) = browser(&["--disable-gpu"], &downloads).await;
    c.goto(&format!("http://{addr}/")).await.unwrap();
    wait_state(&c, "the console", 30, |s| !s.is_null()).await;
    first_frame(&c).await;
    // A calibration on the realistic head: the model's panel, Table III, the export.
    set_value(&c, "sim-preset", "bno055").await;
    click(&c, "sim-start").await;
    wait_state(&c, "the simulated head", 15, |s| s["connected"] == true).await;
    confirm(&c).await;
    wait_enabled(&c, "run", 20).await;
    click(&c, "run").await;
    wait_state(&c, "the run", 180, |s| s["run"] == "finished").await;
    // The longest STOP note there is: the head gone, STOP not sent.
    // (Disconnect sits in the live tab's panel: clicked as the page's own script would.)
    js(
        &c,
        "document.getElementById('disconnect').click(); return 0",
    )
    .await;
    wait_state(&c, "disconnected", 10, |s| s["connected"] == false).await;
    click(&c, "stop").await;
    wait_state(&c, "STOP NOT SENT", 10, |s| {
        s["log"][0]
            .as_str()
            .is_some_and(|l| l.contains("STOP NOT SENT"))
    })
    .await;
    let mut seen = serde_json::Map::new();
    for (w, h) in [(1366u32, 768u32), (1920, 1080)] {
        c.set_window_size(w, h).await.unwrap();
        raf_intervals(&c, 2).await;
        let frame = js(
            &c,
            "return [outerWidth - innerWidth, outerHeight - innerHeight]",
        )
        .await;
        let (fw, fh) = (
            frame[0].as_u64().unwrap() as u32,
            frame[1].as_u64().unwrap() as u32,
        );
        c.set_window_size(w + fw, h + fh).await.unwrap();
        js(&c, "window.scrollTo(0, 0); return 0").await;
        raf_intervals(&c, 3).await;
        shot(&c, &format!("console-layout-{w}x{h}")).await;
        let note = text_of(&c, "stop-note").await;
        let bad = js(&c, AUDIT).await;
        println!("layout {w}x{h}: note {note:?}; problems {bad}");
        seen.insert(format!("{w}x{h}"), json!({ "problems": bad, "note": note }));
    }
    std::fs::write(
        artifacts().join("console-layout.json"),
        serde_json::to_string_pretty(&seen).unwrap(),
    )
    .unwrap();
    for (size, v) in &seen {
        assert!(
            v["problems"].as_array().is_some_and(|p| p.is_empty()),
            "{size}: {}",
            v["problems"]
        );
    }
    c.close().await.unwrap();
}
