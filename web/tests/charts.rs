//! The Convergence charts in a real browser (`wasm-pack test --headless --chrome web`): drawn
//! at their container's width, so one SVG unit is one CSS pixel and the 12 px labels render
//! at 12 px (issue 13, point 15: at 1400x900 they were 288 px wide with 11 px labels shown at
//! about 7 px); all three joints plotted, the bound as a band; redrawn when the width changes.
#![cfg(target_arch = "wasm32")]

use headcal_web::shell::Console;
use serde_json::Value;
use wasm_bindgen::JsCast;
use wasm_bindgen_test::*;

wasm_bindgen_test_configure!(run_in_browser);

fn doc() -> web_sys::Document {
    web_sys::window().unwrap().document().unwrap()
}

fn el(id: &str) -> web_sys::Element {
    doc()
        .get_element_by_id(id)
        .unwrap_or_else(|| panic!("#{id}"))
}

fn click(id: &str) {
    el(id).dyn_into::<web_sys::HtmlElement>().unwrap().click();
}

fn tick_box(id: &str) {
    let i: web_sys::HtmlInputElement = el(id).dyn_into().unwrap();
    i.set_checked(true);
    let init = web_sys::EventInit::new();
    init.set_bubbles(true);
    i.dispatch_event(&web_sys::Event::new_with_event_init_dict("change", &init).unwrap())
        .unwrap();
}

fn run_frames(c: &Console, t: &mut f64, max_s: f64, until: impl Fn(&Value) -> bool) {
    let end = *t + max_s * 1000.0;
    while *t < end {
        *t += 1000.0 / 60.0;
        c.frame(*t);
        if until(&serde_json::from_str(&c.state()).unwrap()) {
            return;
        }
    }
    panic!("not reached within {max_s} s: {}", c.state());
}

/// The chart in a container: (its width attribute, its rendered width, the rendered height
/// of a tick label's box, that label's computed font size).
fn measure(id: &str) -> (f64, f64, f64, String) {
    let svg = el(id)
        .query_selector("svg.chart")
        .unwrap()
        .unwrap_or_else(|| panic!("#{id} has no chart"));
    let attr: f64 = svg.get_attribute("width").unwrap().parse().unwrap();
    let shown = svg.get_bounding_client_rect().width();
    let tick = svg
        .query_selector("text.tick")
        .unwrap()
        .expect("a tick label");
    let font = web_sys::window()
        .unwrap()
        .get_computed_style(&tick)
        .unwrap()
        .unwrap()
        .get_property_value("font-size")
        .unwrap();
    (attr, shown, tick.get_bounding_client_rect().height(), font)
}

#[wasm_bindgen_test]
fn charts_are_drawn_at_their_shown_width_with_all_joints_and_the_band() {
    let root = doc().create_element("div").unwrap();
    root.set_id("t-charts");
    root.set_attribute("style", "width:1400px").unwrap();
    doc().body().unwrap().append_child(&root).unwrap();
    let c = Console::new();
    c.mount("t-charts").unwrap();
    let mut t = 0.0;
    click("sim-start");
    run_frames(&c, &mut t, 3.0, |s| s["connected"] == true);
    // The IMU stillness check passes first (as in browser.rs).
    run_frames(&c, &mut t, 3.0, |_| {
        el("steps").inner_html().contains("live and still")
    });
    tick_box("ws-clear");
    tick_box("limits-ok");
    c.frame(t);
    click("step");
    run_frames(&c, &mut t, 10.0, |s| s["run"] == "paused");
    click("step");
    run_frames(&c, &mut t, 20.0, |s| {
        s["iterations"] == 2 && s["run"] == "paused"
    });

    for id in ["chart-joints", "chart-settling", "chart-residual"] {
        let (attr, shown, tick_h, font) = measure(id);
        assert!(
            (attr - shown).abs() <= 1.0,
            "#{id}: drawn {attr} px wide, shown {shown} px"
        );
        assert_eq!(font, "12px", "#{id}");
        // A 12 px label's box is about 14 px high when nothing scales it.
        assert!(
            (12.0..=17.0).contains(&tick_h),
            "#{id}: label {tick_h} px high"
        );
    }
    let joints = el("chart-joints");
    let names: Vec<String> = (0..joints.query_selector_all("g.series").unwrap().length())
        .filter_map(|i| joints.query_selector_all("g.series").unwrap().get(i))
        .filter_map(|n| n.dyn_into::<web_sys::Element>().ok())
        .filter_map(|e| e.get_attribute("data-name"))
        .collect();
    assert_eq!(
        names,
        [
            "tilt",
            "swing",
            "pan",
            "tilt zero",
            "swing zero",
            "pan zero"
        ]
    );
    let settling = el("chart-settling").inner_html();
    assert_eq!(settling.matches("class=\"band\"").count(), 3, "{settling}");

    // Narrower: the next frame draws the charts again at the new width.
    let before = measure("chart-joints").0;
    root.set_attribute("style", "width:900px").unwrap();
    c.frame(t + 16.0);
    let (attr, shown, _, _) = measure("chart-joints");
    assert!(
        attr < before,
        "still {attr} px after narrowing from {before}"
    );
    assert!((attr - shown).abs() <= 1.0, "drawn {attr}, shown {shown}");
    c.destroy();
    root.remove();
}
