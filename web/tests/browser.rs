//! The console in a real browser (`wasm-pack test --headless --chrome web`): the page it
//! builds, its state transitions when driven by clicks on a fake clock, the live link's
//! reaction to an unreachable bridge, and the renderer's pixels on WebGL2 and WebGPU.
#![cfg(target_arch = "wasm32")]

use headcal_core::{HeadModel, Joints};
use headcal_web::render::{Backend, DEFAULT_SAMPLES, Renderer};
use headcal_web::scene::{Camera, HeadScene, head_center_world, palette};
use headcal_web::shell::Console;
use serde_json::Value;
use wasm_bindgen::JsCast;
use wasm_bindgen_test::*;

wasm_bindgen_test_configure!(run_in_browser);

fn doc() -> web_sys::Document {
    web_sys::window().unwrap().document().unwrap()
}

fn click(id: &str) {
    let el: web_sys::HtmlElement = doc()
        .get_element_by_id(id)
        .unwrap_or_else(|| panic!("#{id}"))
        .dyn_into()
        .unwrap();
    el.click();
}

fn tick_box(id: &str) {
    let el: web_sys::HtmlInputElement = doc().get_element_by_id(id).unwrap().dyn_into().unwrap();
    el.set_checked(true);
    // A real change event bubbles to the console's delegated listener.
    let init = web_sys::EventInit::new();
    init.set_bubbles(true);
    el.dispatch_event(&web_sys::Event::new_with_event_init_dict("change", &init).unwrap())
        .unwrap();
}

/// Sets an input's or a select's value and sends the change event the page listens for.
fn set_field(id: &str, value: &str) {
    let el = doc()
        .get_element_by_id(id)
        .unwrap_or_else(|| panic!("#{id}"));
    if let Some(i) = el.dyn_ref::<web_sys::HtmlInputElement>() {
        i.set_value(value);
    } else {
        el.dyn_ref::<web_sys::HtmlSelectElement>()
            .unwrap_or_else(|| panic!("#{id} is an input or a select"))
            .set_value(value);
    }
    let init = web_sys::EventInit::new();
    init.set_bubbles(true);
    el.dispatch_event(&web_sys::Event::new_with_event_init_dict("change", &init).unwrap())
        .unwrap();
}

fn html(id: &str) -> String {
    doc()
        .get_element_by_id(id)
        .unwrap_or_else(|| panic!("#{id}"))
        .inner_html()
}

fn disabled(id: &str) -> bool {
    doc()
        .get_element_by_id(id)
        .unwrap()
        .has_attribute("disabled")
}

fn state(c: &Console) -> Value {
    serde_json::from_str(&c.state()).unwrap()
}

/// Frames at 60 Hz on a fake clock until `until` holds (at most `max_s` of fake time).
fn run_frames(c: &Console, t: &mut f64, max_s: f64, until: impl Fn(&Value) -> bool) -> Value {
    let end = *t + max_s * 1000.0;
    while *t < end {
        *t += 1000.0 / 60.0;
        c.frame(*t);
        let s = state(c);
        if until(&s) {
            return s;
        }
    }
    panic!("not reached within {max_s} s: {}", c.state());
}

fn fresh_root(id: &str) {
    if let Some(old) = doc().get_element_by_id(id) {
        old.remove();
    }
    let d = doc().create_element("div").unwrap();
    d.set_id(id);
    doc().body().unwrap().append_child(&d).unwrap();
}

#[wasm_bindgen_test]
fn builds_the_console_page() {
    fresh_root("t-dom");
    let c = Console::new();
    c.mount("t-dom").unwrap();
    c.frame(16.0);
    let d = doc();
    assert_eq!(
        d.query_selector_all("#steps li").unwrap().length(),
        8,
        "eight workflow steps"
    );
    assert_eq!(
        d.query_selector_all("#method option").unwrap().length(),
        4,
        "four methods"
    );
    assert_eq!(
        d.query_selector_all("#model option").unwrap().length(),
        5,
        "auto and four model sets"
    );
    for id in [
        "stop",
        "step",
        "run",
        "pause",
        "abort",
        "verify",
        "apply",
        "dl-json",
        "copy",
        "view",
        "conn",
        "basin-start",
    ] {
        assert!(d.get_element_by_id(id).is_some(), "#{id} exists");
    }
    assert!(!disabled("stop"), "STOP is always available");
    assert!(
        disabled("run") && disabled("step"),
        "nothing moves before the checks pass"
    );
    assert!(
        d.get_element_by_id("run")
            .unwrap()
            .get_attribute("title")
            .unwrap()
            .contains("not connected")
    );
    assert_eq!(
        d.get_element_by_id("conn")
            .unwrap()
            .get_attribute("data-state")
            .unwrap(),
        "disconnected"
    );
    c.destroy();
}

#[wasm_bindgen_test]
fn offline_connect_step_then_abort() {
    fresh_root("t-flow");
    let c = Console::new();
    c.mount("t-flow").unwrap();
    let mut t = 0.0;
    click("sim-start");
    let s = run_frames(&c, &mut t, 3.0, |s| s["connected"] == true);
    assert_eq!(s["mode"], "offline");
    // Connected and still, but the workspace is not confirmed: still blocked.
    run_frames(&c, &mut t, 3.0, |_| {
        doc()
            .get_element_by_id("steps")
            .unwrap()
            .inner_html()
            .contains("live and still")
    });
    assert!(disabled("run"));
    tick_box("ws-clear");
    tick_box("limits-ok");
    c.frame(t);
    assert!(!disabled("run") && !disabled("step"));
    click("step");
    let s = run_frames(&c, &mut t, 10.0, |s| s["run"] == "paused");
    assert_eq!(s["iterations"], 1);
    assert!(s["truth"].is_null(), "truth hidden mid-run");
    click("step");
    run_frames(&c, &mut t, 20.0, |s| {
        s["iterations"] == 2 && s["run"] == "paused"
    });
    assert!(
        doc()
            .get_element_by_id("table3")
            .unwrap()
            .inner_html()
            .matches("<tr>")
            .count()
            >= 3
    );
    click("run");
    run_frames(&c, &mut t, 20.0, |s| s["robot_moving"] == true);
    click("abort");
    // The head stops where it is and settles (0.1 s at most), as the bridge's does.
    let aborted = t;
    let s = run_frames(&c, &mut t, 1.0, |s| {
        s["run"] == "finished" && s["robot_moving"] == false
    });
    assert_eq!(s["report"]["verdict"]["status"], "aborted");
    assert!(
        t - aborted <= 150.0,
        "Abort stops the head: at rest after {} ms",
        t - aborted
    );
    c.destroy();
}

#[wasm_bindgen_test]
async fn an_unreachable_bridge_is_shown_and_retried() {
    fresh_root("t-live");
    let c = Console::new();
    c.mount("t-live").unwrap();
    click("mode-live");
    c.frame(0.0);
    let url: web_sys::HtmlInputElement = doc()
        .get_element_by_id("url-in")
        .unwrap()
        .dyn_into()
        .unwrap();
    url.set_value("ws://127.0.0.1:59999/ws");
    let token: web_sys::HtmlInputElement = doc()
        .get_element_by_id("token-in")
        .unwrap()
        .dyn_into()
        .unwrap();
    token.set_value("some-token");
    click("connect");
    c.frame(1.0);
    assert!(
        state(&c)["connection"]
            .as_str()
            .unwrap()
            .contains("connecting")
    );
    let mut reconnecting = false;
    for _ in 0..300 {
        headcal_web::render::sleep_ms(20).await;
        c.frame(web_sys::window().unwrap().performance().unwrap().now());
        let pill = doc().get_element_by_id("conn").unwrap();
        if pill.get_attribute("data-state").as_deref() == Some("reconnecting") {
            assert!(
                pill.text_content().unwrap().contains("unreachable"),
                "{:?}",
                pill.text_content()
            );
            reconnecting = true;
            break;
        }
    }
    assert!(reconnecting, "{}", c.state());
    assert!(disabled("run"));
    click("disconnect");
    c.frame(web_sys::window().unwrap().performance().unwrap().now());
    assert_eq!(
        doc()
            .get_element_by_id("conn")
            .unwrap()
            .get_attribute("data-state")
            .unwrap(),
        "disconnected"
    );
    // An address without its scheme is refused before any socket, and said.
    url.set_value("127.0.0.1:8030");
    click("connect");
    c.frame(web_sys::window().unwrap().performance().unwrap().now());
    let pill = doc().get_element_by_id("conn").unwrap();
    assert_eq!(pill.get_attribute("data-state").unwrap(), "failed");
    let s = state(&c);
    assert!(
        s["log"][0]
            .as_str()
            .unwrap()
            .contains("must start with ws:// or wss://"),
        "{s}"
    );
    c.destroy();
}

/// Issue 13, point 12: without a token, Connect says so at once and opens no socket.
#[wasm_bindgen_test]
fn a_missing_token_is_refused_at_once() {
    fresh_root("t-token");
    let c = Console::new();
    c.mount("t-token").unwrap();
    click("mode-live");
    c.frame(0.0);
    click("connect");
    c.frame(16.0);
    let s = state(&c);
    assert!(
        s["connection"]
            .as_str()
            .unwrap()
            .contains("no control token"),
        "{s}"
    );
    assert!(!disabled("connect"), "Connect is offered again");
    assert!(!disabled("watch"), "and Watch only");
    c.destroy();
}

/// Issue 13, points 13 and 17: typing in the bridge's fields logs nothing; Esc is STOP;
/// the mode tabs are tabs.
#[wasm_bindgen_test]
fn typing_is_quiet_esc_is_stop_and_tabs_are_tabs() {
    fresh_root("t-keys");
    let c = Console::new();
    c.mount("t-keys").unwrap();
    c.frame(0.0);
    let before = state(&c)["log_total"].as_u64().unwrap();
    let token = doc().get_element_by_id("token-in").unwrap();
    let init = web_sys::EventInit::new();
    init.set_bubbles(true);
    for _ in 0..20 {
        token
            .dispatch_event(&web_sys::Event::new_with_event_init_dict("input", &init).unwrap())
            .unwrap();
    }
    c.frame(16.0);
    assert_eq!(
        state(&c)["log_total"].as_u64().unwrap(),
        before,
        "{}",
        c.state()
    );
    let key = web_sys::KeyboardEventInit::new();
    key.set_key("Escape");
    key.set_bubbles(true);
    token
        .dispatch_event(
            &web_sys::KeyboardEvent::new_with_keyboard_event_init_dict("keydown", &key).unwrap(),
        )
        .unwrap();
    c.frame(32.0);
    // No robot yet (the offline demo before its simulated head): Esc acted, and says it
    // reached nothing (issue 20, point 2).
    let log = doc()
        .get_element_by_id("log")
        .unwrap()
        .text_content()
        .unwrap();
    assert!(log.contains("STOP NOT SENT"), "{log}");
    for id in ["mode-offline", "mode-live"] {
        let tab = doc().get_element_by_id(id).unwrap();
        assert_eq!(tab.get_attribute("role").as_deref(), Some("tab"));
    }
    assert_eq!(
        doc()
            .get_element_by_id("mode-offline")
            .unwrap()
            .get_attribute("aria-selected")
            .as_deref(),
        Some("true")
    );
    c.destroy();
}

#[wasm_bindgen_test]
fn refusals_are_logged_not_silent() {
    fresh_root("t-err");
    let c = Console::new();
    c.mount("t-err").unwrap();
    click("verify");
    c.frame(16.0);
    // A disabled button does nothing; the title says why.
    assert!(
        doc()
            .get_element_by_id("verify")
            .unwrap()
            .get_attribute("title")
            .unwrap()
            .contains("run a calibration first")
    );
    click("stop");
    c.frame(32.0);
    let log = doc()
        .get_element_by_id("log")
        .unwrap()
        .text_content()
        .unwrap();
    // Nothing carries it: said in red beside the button, not only in the log.
    assert!(log.contains("STOP NOT SENT"), "{log}");
    let note = doc().get_element_by_id("stop-note").unwrap();
    assert!(
        note.text_content()
            .unwrap()
            .contains("use the robot's e-stop"),
        "{:?}",
        note.text_content()
    );
    assert!(note.class_name().contains("bad"), "{}", note.class_name());
    assert!(!Console::has_panicked());
    c.destroy();
}

const W: u32 = 256;
const H: u32 = 192;

async fn render_head(backend: Backend, samples: u32) -> (String, Vec<u8>, (f64, f64)) {
    let canvas: web_sys::HtmlCanvasElement =
        doc().create_element("canvas").unwrap().dyn_into().unwrap();
    canvas.set_width(W);
    canvas.set_height(H);
    doc().body().unwrap().append_child(&canvas).unwrap();
    let mut r = Renderer::new(canvas.clone(), backend, false, samples)
        .await
        .expect("a renderer");
    let pose = Joints::new(0.35, -0.25, 0.6);
    let scene = HeadScene {
        up_in_sensor: Some([0.1, 0.2, 0.97]),
        ..HeadScene::at(pose)
    };
    let cam = Camera::default();
    let px = r
        .render_to_pixels(&scene, &cam, W, H)
        .await
        .expect("pixels");
    canvas.remove();
    let at = cam
        .project(head_center_world(&HeadModel::icub(), pose), W, H)
        .unwrap();
    (r.backend_name.clone(), px, at)
}

fn pixel(px: &[u8], x: f64, y: f64) -> [f64; 3] {
    let i = ((y as u32).min(H - 1) * W + (x as u32).min(W - 1)) as usize * 4;
    [
        px[i] as f64 / 255.0,
        px[i + 1] as f64 / 255.0,
        px[i + 2] as f64 / 255.0,
    ]
}

fn check_pixels(px: &[u8], at: (f64, f64)) {
    assert_eq!(px.len(), (W * H * 4) as usize);
    // The head's centre shows the head's orange (shaded, so compare hue, not value).
    let c = pixel(px, at.0, at.1);
    assert!(
        c[0] > 0.35 && c[0] > c[1] * 1.2 && c[1] > c[2] * 1.5,
        "head colour at {at:?}: {c:?}"
    );
    // The corners are background.
    let bg = palette::BACKGROUND;
    for (x, y) in [(1.0, 1.0), (W as f64 - 2.0, 1.0)] {
        let p = pixel(px, x, y);
        for k in 0..3 {
            assert!(
                (p[k] - bg[k]).abs() < 0.03,
                "background at ({x},{y}): {p:?}"
            );
        }
    }
    // Background elsewhere: most of the frame is background, the head a good part of it.
    let total = (W * H) as usize;
    let head = (0..total)
        .filter(|i| {
            let (r, g, b) = (px[i * 4] as f64, px[i * 4 + 1] as f64, px[i * 4 + 2] as f64);
            r > 90.0 && r > g * 1.2 && g > b * 1.5
        })
        .count();
    assert!(
        head > total / 100 && head < total / 3,
        "head pixels: {head} of {total}"
    );
}

#[wasm_bindgen_test]
async fn renders_the_head_on_webgl2() {
    let (backend, px, at) = render_head(Backend::WebGl2, DEFAULT_SAMPLES).await;
    assert_eq!(backend, "WebGL2");
    check_pixels(&px, at);
}

/// `?msaa=1`: the pass draws straight into the frame, with no multisampled target.
#[wasm_bindgen_test]
async fn renders_the_head_on_webgl2_without_multisampling() {
    let (backend, px, at) = render_head(Backend::WebGl2, 1).await;
    assert_eq!(backend, "WebGL2");
    check_pixels(&px, at);
}

#[wasm_bindgen_test]
async fn renders_the_head_on_webgpu() {
    let (backend, px, at) = render_head(Backend::WebGpu, DEFAULT_SAMPLES).await;
    assert_eq!(backend, "WebGPU");
    check_pixels(&px, at);
}

#[wasm_bindgen_test]
async fn start_draws_frames_and_follows_the_canvas_size() {
    fresh_root("t-start");
    let root: web_sys::HtmlElement = doc()
        .get_element_by_id("t-start")
        .unwrap()
        .dyn_into()
        .unwrap();
    root.style().set_property("width", "900px").unwrap();
    let c = Console::new();
    c.start("t-start").unwrap();
    let canvas: web_sys::HtmlCanvasElement =
        doc().get_element_by_id("view").unwrap().dyn_into().unwrap();
    let dpr = web_sys::window().unwrap().device_pixel_ratio();
    // The backing store is the CSS size x DPR x the view's resolution scale (1 unless
    // rasterising is slow here: crate::quality).
    let expect = |canvas: &web_sys::HtmlCanvasElement, c: &Console| {
        let stats: Value = serde_json::from_str(&c.stats()).unwrap();
        let scale = stats["render_scale"].as_f64().unwrap();
        ((canvas.client_width() as f64 * dpr).round() * scale).round() as u32
    };
    let mut drawn = false;
    for _ in 0..500 {
        headcal_web::render::sleep_ms(20).await;
        let stats: Value = serde_json::from_str(&c.stats()).unwrap();
        if stats["first_frame_ms"].is_number() {
            drawn = true;
            break;
        }
    }
    assert!(drawn, "the frame loop drew a first frame: {}", c.stats());
    assert_eq!(
        canvas.width(),
        expect(&canvas, &c),
        "canvas backing store = CSS size x DPR x scale"
    );
    let before = canvas.width();
    root.style().set_property("width", "640px").unwrap();
    for _ in 0..50 {
        headcal_web::render::sleep_ms(20).await;
        if canvas.width() != before {
            break;
        }
    }
    assert_ne!(canvas.width(), before, "the canvas follows a resize");
    assert_eq!(canvas.width(), expect(&canvas, &c));
    let s = state(&c);
    assert!(s["backend"] == "WebGL2" || s["backend"] == "WebGPU", "{s}");
    c.destroy();
}

#[wasm_bindgen_test]
fn errors_show_in_a_banner_on_the_page() {
    // What the panic hook calls: a test cannot panic without ending the module.
    headcal_web::shell::show_error("boom: a test error");
    let el = doc().get_element_by_id("hc-panic").expect("a banner");
    assert_eq!(el.get_attribute("role").as_deref(), Some("alert"));
    assert!(el.text_content().unwrap().contains("boom"));
    el.remove();
}

/// Errors from the browser read as their name and message, never as a `JsValue(...)` dump.
#[wasm_bindgen_test]
fn browser_errors_read_as_name_and_message() {
    use headcal_web::dom::js_error;
    use wasm_bindgen::JsValue;
    let ctor = js_sys::Reflect::get(&js_sys::global(), &"DOMException".into()).unwrap();
    let dom_exception = js_sys::Reflect::construct(
        ctor.unchecked_ref::<js_sys::Function>(),
        &js_sys::Array::of2(&"denied".into(), &"NotAllowedError".into()),
    )
    .unwrap();
    assert_eq!(js_error(&dom_exception), "NotAllowedError: denied");
    assert_eq!(
        js_error(&js_sys::TypeError::new("bad URL").into()),
        "TypeError: bad URL"
    );
    assert_eq!(js_error(&JsValue::from_str("plain")), "plain");
    let number = js_error(&JsValue::from_f64(3.0));
    assert!(number.contains('3'), "{number}");
    // A URL no WebSocket can open, as the Connect button may meet it.
    let e = web_sys::WebSocket::new("ftp://example.invalid/").unwrap_err();
    let said = js_error(&e);
    assert!(said.starts_with("SyntaxError: "), "{said}");
}

/// Issue 10: a realistic head (the BNO055 preset) in the offline demo: each pose's
/// robot-seconds and bound during the run, then the extended parameters with their sigmas
/// and the identifiability verdict in the results panel.
#[wasm_bindgen_test]
fn a_preset_head_shows_each_poses_cost_and_the_extended_result() {
    fresh_root("t-model");
    let c = Console::new();
    c.mount("t-model").unwrap();
    let mut t = 0.0;
    set_field("target-in", "0");
    c.frame(t);
    assert!(
        html("target-err").contains("target:"),
        "{}",
        html("target-err")
    );
    set_field("target-in", "");
    set_field("sim-preset", "bno055");
    set_field("samples-in", "50");
    click("sim-start");
    run_frames(&c, &mut t, 3.0, |s| s["connected"] == true);
    run_frames(&c, &mut t, 3.0, |_| {
        html("steps").contains("live and still")
    });
    tick_box("ws-clear");
    tick_box("limits-ok");
    c.frame(t);
    click("run");
    run_frames(&c, &mut t, 30.0, |_| {
        doc()
            .get_element_by_id("pose-progress")
            .and_then(|e| e.text_content())
            .is_some_and(|p| {
                // The first poses cannot separate the extended model's 11 parameters.
                p.starts_with("pose 1 ")
                    && p.contains("robot-s")
                    && p.contains("uncertainty not yet meaningful")
            })
    });
    let s = run_frames(&c, &mut t, 60.0, |s| s["run"] == "finished");
    assert_eq!(s["report"]["verdict"]["status"], "converged", "{s}");
    let model = html("model-result");
    for part in [
        "model offsets+mount+bias+scale",
        "mount x",
        "bias z",
        "scale z",
        "± ",
        // Plain words first (issue 20, point 7), the figures after them.
        "told apart with these poses",
        "(rank 11 of 11, condition",
        "mount z is not estimated",
        "only its sum with pan offset is seen",
        "chest assumed level",
    ] {
        assert!(model.contains(part), "{part:?} in {model}");
    }
    assert!(html("table3").contains("robot s"));
    c.destroy();
}

/// Issue 20, point 3: in the running console a STOP (Esc or its button) is handled in its
/// own event, before any frame: a late frame never delays it.
#[wasm_bindgen_test]
async fn a_stop_is_handled_when_pressed_not_at_the_next_frame() {
    fresh_root("t-now");
    let c = Console::new();
    c.start("t-now").unwrap();
    click("sim-start");
    let mut started = false;
    for _ in 0..200 {
        headcal_web::render::sleep_ms(20).await;
        if state(&c)["connected"] == true {
            started = true;
            break;
        }
    }
    assert!(started, "{}", c.state());
    for (i, how) in ["key", "click"].into_iter().enumerate() {
        let before = state(&c)["log_total"].as_u64().unwrap();
        if how == "key" {
            let key = web_sys::KeyboardEventInit::new();
            key.set_key("Escape");
            key.set_bubbles(true);
            doc()
                .body()
                .unwrap()
                .dispatch_event(
                    &web_sys::KeyboardEvent::new_with_keyboard_event_init_dict("keydown", &key)
                        .unwrap(),
                )
                .unwrap();
        } else {
            click("stop");
        }
        // No frame ran between the press and this line (all of it is one task).
        let s = state(&c);
        assert!(
            s["log_total"].as_u64().unwrap() > before
                && s["log"][0].as_str().unwrap().contains("STOP sent"),
            "press {i} ({how}) was not handled at once: {s}"
        );
    }
    c.destroy();
}
