//! The page: built once from a template, then only ever updated from the [`App`](crate::app::App)
//! (see [`view`]). Input is delegated: one click listener reads `data-action` and one change
//! listener reads `data-field`, so a handful of closures serve every control, and each
//! becomes a [`UiEvent`] the frame loop handles in order.

pub mod results;
pub mod view;

pub use crate::action::Action;

use std::cell::RefCell;
use std::collections::{HashMap, VecDeque};
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use web_sys::{Document, Element, HtmlCanvasElement, HtmlElement, HtmlInputElement};

const STYLE: &str = include_str!("style.css");
const TEMPLATE: &str = include_str!("template.html");

/// What the technician did.
#[derive(Clone, Debug, PartialEq)]
pub enum UiEvent {
    /// A button (its `data-action`).
    Action(Action),
    /// A `data-action` no [`Action`] has: the template's bug, said in the log.
    Unknown(String),
    Field {
        name: String,
        value: String,
        checked: bool,
    },
    Orbit {
        dx: f64,
        dy: f64,
    },
    Zoom {
        delta: f64,
    },
}

pub type Events = Rc<RefCell<VecDeque<UiEvent>>>;

/// Who handles a STOP the moment it is pressed, not at the next frame: the frame loop's
/// frames can come late (a busy GPU process on software GL delays `requestAnimationFrame`
/// by up to a second), a STOP must not wait for one. It handles every queued event in
/// order, the STOP last; `false` when it could not (the page is inside a frame), and the
/// STOP waits in the queue for that frame's end.
pub type StopHook = Rc<RefCell<Option<Box<dyn Fn() -> bool>>>>;

/// Queues a STOP and hands the queue to the hook at once.
fn press_stop(q: &Events, hook: &StopHook) {
    q.borrow_mut().push_back(UiEvent::Action(Action::Stop));
    if let Some(f) = hook.borrow().as_ref() {
        f();
    }
}

pub struct Dom {
    pub doc: Document,
    pub root: Element,
    pub canvas: HtmlCanvasElement,
    pub events: Events,
    /// Set by the running console (`Console::start`): a STOP is handled when pressed.
    pub stop_hook: StopHook,
    /// Last value written per element and property: writes only when something changed,
    /// so the page does not re-layout every frame.
    cache: RefCell<HashMap<String, String>>,
    /// A control that was disabled while it had the focus: the focus moves on at the end of
    /// the render (to a neighbour that is enabled then), never to the page's body.
    lost_focus: RefCell<Option<String>>,
    _listeners: Vec<Closure<dyn FnMut(web_sys::Event)>>,
}

/// Where the focus goes when a control is disabled under it: the first enabled of these.
fn focus_next(id: &str) -> &'static [&'static str] {
    match id {
        "run" | "step" => &["pause", "abort", "stop"],
        "pause" => &["run", "abort", "stop"],
        "abort" => &["run", "step", "stop"],
        "verify" => &["apply", "stop"],
        "apply" => &["dl-json", "stop"],
        "connect" | "watch" => &["disconnect", "stop"],
        "sim-start" => &["ws-clear", "stop"],
        _ => &["stop"],
    }
}

fn document() -> Result<Document, JsValue> {
    web_sys::window()
        .and_then(|w| w.document())
        .ok_or_else(|| JsValue::from_str("no document"))
}

impl Dom {
    /// Builds the console inside the element with id `root_id` (created if missing).
    pub fn build(root_id: &str) -> Result<Dom, JsValue> {
        let doc = document()?;
        let root = match doc.get_element_by_id(root_id) {
            Some(r) => r,
            None => {
                let r = doc.create_element("div")?;
                r.set_id(root_id);
                doc.body().ok_or("no body")?.append_child(&r)?;
                r
            }
        };
        if doc.get_element_by_id("hc-style").is_none() {
            let style = doc.create_element("style")?;
            style.set_id("hc-style");
            style.set_text_content(Some(STYLE));
            doc.query_selector("head")?
                .ok_or("no head")?
                .append_child(&style)?;
        }
        root.set_inner_html(TEMPLATE);
        root.class_list().add_1("hc-root")?;
        let canvas: HtmlCanvasElement = doc
            .get_element_by_id("view")
            .ok_or("no canvas")?
            .dyn_into()?;
        let events: Events = Rc::default();
        let stop_hook: StopHook = Rc::default();
        let mut listeners = Vec::new();

        let (q, hook) = (events.clone(), stop_hook.clone());
        let on_click = Closure::<dyn FnMut(_)>::new(move |e: web_sys::Event| {
            let Some(t) = e.target().and_then(|t| t.dyn_into::<Element>().ok()) else {
                return;
            };
            if let Ok(Some(b)) = t.closest("[data-action]") {
                let disabled = b.has_attribute("disabled");
                match (b.get_attribute("data-action").map(|a| a.parse()), disabled) {
                    (Some(Ok(Action::Stop)), false) => press_stop(&q, &hook),
                    (Some(Ok(a)), false) => q.borrow_mut().push_back(UiEvent::Action(a)),
                    (Some(Err(e)), false) => q.borrow_mut().push_back(UiEvent::Unknown(e.0)),
                    _ => {}
                }
            }
        });
        root.add_event_listener_with_callback("click", on_click.as_ref().unchecked_ref())?;
        listeners.push(on_click);

        // Esc is STOP, wherever the focus is (a field included).
        let (q, hook) = (events.clone(), stop_hook.clone());
        let on_key = Closure::<dyn FnMut(_)>::new(move |e: web_sys::Event| {
            if let Some(k) = e.dyn_ref::<web_sys::KeyboardEvent>() {
                if k.key() == "Escape" {
                    press_stop(&q, &hook);
                }
            }
        });
        doc.add_event_listener_with_callback("keydown", on_key.as_ref().unchecked_ref())?;
        listeners.push(on_key);

        for kind in ["change", "input"] {
            let q = events.clone();
            let on_change = Closure::<dyn FnMut(_)>::new(move |e: web_sys::Event| {
                let Some(t) = e.target().and_then(|t| t.dyn_into::<Element>().ok()) else {
                    return;
                };
                let Some(name) = t.get_attribute("data-field") else {
                    return;
                };
                let (value, checked) = if let Some(i) = t.dyn_ref::<HtmlInputElement>() {
                    (i.value(), i.checked())
                } else if let Some(s) = t.dyn_ref::<web_sys::HtmlSelectElement>() {
                    (s.value(), false)
                } else {
                    return;
                };
                q.borrow_mut().push_back(UiEvent::Field {
                    name,
                    value,
                    checked,
                });
            });
            root.add_event_listener_with_callback(kind, on_change.as_ref().unchecked_ref())?;
            listeners.push(on_change);
        }

        // Orbit with a drag, zoom with the wheel.
        let drag: Rc<RefCell<Option<(f64, f64)>>> = Rc::default();
        let (d, q) = (drag.clone(), events.clone());
        let down = Closure::<dyn FnMut(_)>::new(move |e: web_sys::Event| {
            if let Some(p) = e.dyn_ref::<web_sys::PointerEvent>() {
                *d.borrow_mut() = Some((p.client_x() as f64, p.client_y() as f64));
            }
            let _ = &q;
        });
        canvas.add_event_listener_with_callback("pointerdown", down.as_ref().unchecked_ref())?;
        listeners.push(down);
        let (d, q) = (drag.clone(), events.clone());
        let moved = Closure::<dyn FnMut(_)>::new(move |e: web_sys::Event| {
            let Some(p) = e.dyn_ref::<web_sys::PointerEvent>() else {
                return;
            };
            let mut g = d.borrow_mut();
            if let Some((x, y)) = *g {
                let (nx, ny) = (p.client_x() as f64, p.client_y() as f64);
                q.borrow_mut().push_back(UiEvent::Orbit {
                    dx: nx - x,
                    dy: ny - y,
                });
                *g = Some((nx, ny));
            }
        });
        doc.add_event_listener_with_callback("pointermove", moved.as_ref().unchecked_ref())?;
        listeners.push(moved);
        let d = drag.clone();
        let up = Closure::<dyn FnMut(_)>::new(move |_e: web_sys::Event| *d.borrow_mut() = None);
        doc.add_event_listener_with_callback("pointerup", up.as_ref().unchecked_ref())?;
        listeners.push(up);
        let q = events.clone();
        let wheel = Closure::<dyn FnMut(_)>::new(move |e: web_sys::Event| {
            if let Some(w) = e.dyn_ref::<web_sys::WheelEvent>() {
                e.prevent_default();
                q.borrow_mut()
                    .push_back(UiEvent::Zoom { delta: w.delta_y() });
            }
        });
        let opts = web_sys::AddEventListenerOptions::new();
        opts.set_passive(false);
        canvas.add_event_listener_with_callback_and_add_event_listener_options(
            "wheel",
            wheel.as_ref().unchecked_ref(),
            &opts,
        )?;
        listeners.push(wheel);

        Ok(Dom {
            doc,
            root,
            canvas,
            events,
            stop_hook,
            cache: RefCell::default(),
            lost_focus: RefCell::default(),
            _listeners: listeners,
        })
    }

    pub fn el(&self, id: &str) -> Option<Element> {
        self.doc.get_element_by_id(id)
    }

    pub(crate) fn changed(&self, key: String, value: &str) -> bool {
        let mut c = self.cache.borrow_mut();
        if c.get(&key).is_some_and(|v| v == value) {
            return false;
        }
        c.insert(key, value.to_string());
        true
    }

    pub fn set_text(&self, id: &str, text: &str) {
        if self.changed(format!("{id}#text"), text) {
            if let Some(e) = self.el(id) {
                e.set_text_content(Some(text));
            }
        }
    }

    pub fn set_html(&self, id: &str, html: &str) {
        if self.changed(format!("{id}#html"), html) {
            if let Some(e) = self.el(id) {
                e.set_inner_html(html);
            }
        }
    }

    pub fn set_attr(&self, id: &str, name: &str, value: &str) {
        if self.changed(format!("{id}@{name}"), value) {
            if let Some(e) = self.el(id) {
                let _ = e.set_attribute(name, value);
            }
        }
    }

    pub fn set_class(&self, id: &str, class: &str) {
        self.set_attr(id, "class", class);
    }

    /// Disables a control; a `title` says why, so a greyed button is never a mystery.
    pub fn enable(&self, id: &str, why_not: Option<&str>) {
        let key = format!("{id}#disabled");
        let v = why_not.unwrap_or("");
        if self.changed(key, &format!("{}{v}", why_not.is_some())) {
            if let Some(e) = self.el(id) {
                if let Some(w) = why_not {
                    let focused = self.doc.active_element().is_some_and(|a| a.id() == id);
                    if focused {
                        *self.lost_focus.borrow_mut() = Some(id.to_string());
                    }
                    let _ = e.set_attribute("disabled", "");
                    let _ = e.set_attribute("title", w);
                } else {
                    let _ = e.remove_attribute("disabled");
                    let _ = e.remove_attribute("title");
                }
            }
        }
    }

    /// Moves the focus off a control disabled under it, to its first enabled neighbour.
    pub fn restore_focus(&self) {
        let Some(lost) = self.lost_focus.borrow_mut().take() else {
            return;
        };
        let body_has_it = self
            .doc
            .active_element()
            .is_none_or(|a| a.tag_name().eq_ignore_ascii_case("body") || a.id() == lost);
        if !body_has_it {
            return;
        }
        for id in focus_next(&lost) {
            if let Some(e) = self.el(id).and_then(|e| e.dyn_into::<HtmlElement>().ok()) {
                if !e.has_attribute("disabled") && e.offset_parent().is_some() {
                    let _ = e.focus();
                    return;
                }
            }
        }
    }

    /// A checkbox shows the app's value (the app may untick it: a new connection).
    pub fn set_checked(&self, id: &str, checked: bool) {
        if let Some(i) = self
            .el(id)
            .and_then(|e| e.dyn_into::<HtmlInputElement>().ok())
        {
            if i.checked() != checked {
                i.set_checked(checked);
            }
        }
    }

    /// Marks a field as invalid (its message is in the element it describes itself by).
    pub fn set_invalid(&self, id: &str, invalid: bool) {
        self.set_attr(id, "aria-invalid", if invalid { "true" } else { "false" });
    }

    pub fn show(&self, id: &str, shown: bool) {
        if self.changed(format!("{id}#shown"), if shown { "1" } else { "0" }) {
            if let Some(e) = self.el(id).and_then(|e| e.dyn_into::<HtmlElement>().ok()) {
                let _ = e
                    .style()
                    .set_property("display", if shown { "" } else { "none" });
            }
        }
    }

    pub fn input_value(&self, id: &str) -> String {
        self.el(id)
            .and_then(|e| e.dyn_into::<HtmlInputElement>().ok())
            .map(|i| i.value())
            .unwrap_or_default()
    }

    pub fn set_input(&self, id: &str, value: &str) {
        if let Some(i) = self
            .el(id)
            .and_then(|e| e.dyn_into::<HtmlInputElement>().ok())
        {
            i.set_value(value);
        }
    }

    /// An element's content width in CSS pixels (0 when it is missing or not laid out):
    /// the charts are drawn at this width.
    pub fn width(&self, id: &str) -> f64 {
        self.el(id).map_or(0.0, |e| f64::from(e.client_width()))
    }

    /// The canvas's size in device pixels: CSS size times the device-pixel ratio.
    pub fn canvas_pixels(&self) -> (u32, u32) {
        let dpr = web_sys::window()
            .map_or(1.0, |w| w.device_pixel_ratio())
            .clamp(1.0, 3.0);
        let w = (self.canvas.client_width() as f64 * dpr).round().max(1.0) as u32;
        let h = (self.canvas.client_height() as f64 * dpr).round().max(1.0) as u32;
        (w.min(4096), h.min(4096))
    }

    pub fn drain_events(&self) -> Vec<UiEvent> {
        self.events.borrow_mut().drain(..).collect()
    }
}

/// Escapes text for `inner_html`.
pub fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A JavaScript error as a technician should read it: `NotAllowedError: denied` for an
/// `Error` or `DOMException`, the text of a thrown string, and the raw value otherwise.
pub fn js_error(e: &JsValue) -> String {
    if let Some(s) = e.as_string() {
        return s;
    }
    let field = |k: &str| {
        js_sys::Reflect::get(e, &JsValue::from_str(k))
            .ok()
            .and_then(|v| v.as_string())
            .filter(|s| !s.is_empty())
    };
    match (field("name"), field("message")) {
        (Some(n), Some(m)) => format!("{n}: {m}"),
        (Some(n), None) => n,
        (None, Some(m)) => m,
        (None, None) => format!("{e:?}"),
    }
}
