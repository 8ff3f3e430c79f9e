//! The thin web shell (egui's `web.rs` pattern): one `#[wasm_bindgen]` handle, a panic hook
//! that shows the error on the page, and the frame loop that ties app, robot link, renderer
//! and page together. Everything it calls is tested elsewhere; this module only wires:
//! [`frame`] (one frame: events, robot, core, view), [`actions`] (what the page's controls
//! do), [`stats`] (frame timing), [`panic`] (the error banner).

mod actions;
mod calib_file;
mod error;
mod frame;
mod panic;
mod stats;
mod ticker;

pub use panic::{install_panic_hook, show_error};

pub use error::ShellError;

use crate::app::{App, Level, Mode};
use crate::basin::BasinJob;
use crate::calib_export::CalibExport;
use crate::dom::Dom;
use crate::dom::view;
use crate::options::PageOptions;
use crate::quality::RenderScale;
use crate::render::Renderer;
use crate::robot::OfflineRobot;
use crate::scene::Camera;
use crate::socket::LiveLink;
use headcal_core::Joints;
use stats::Stats;
use std::cell::RefCell;
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

pub(crate) fn perf_now() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map_or(0.0, |p| p.now())
}

/// The keep-alive tick's period without a live link (ms).
const TICK_MS_IDLE: f64 = 100.0;

/// Messages from work that finishes later (a clipboard write), shown at the next frame.
type Notices = Rc<RefCell<Vec<(Level, String)>>>;

/// A file the browser finished reading: its name and text, or why it could not.
type CalibRead = Rc<RefCell<Option<(String, Result<String, ShellError>)>>>;

struct Inner {
    app: App,
    dom: Dom,
    options: PageOptions,
    renderer: Option<Renderer>,
    backend: String,
    offline: Option<OfflineRobot>,
    live: Option<LiveLink>,
    camera: Camera,
    shown_encoders: Joints,
    shown_angles: Joints,
    up: Option<[f64; 3]>,
    basin: Option<BasinJob>,
    basin_running: bool,
    basin_n: usize,
    basin_trials: usize,
    basin_range_deg: f64,
    /// Debug lines shown in the log.
    log_details: bool,
    stats: Stats,
    /// The 3D view's resolution: adaptive unless `?scale=` pins it.
    scale: RenderScale,
    last_now: Option<f64>,
    /// The latest page time handed to the app (frames and ticks interleave; time never
    /// goes back).
    clock: f64,
    notices: Notices,
    /// The robot's head-calib.xml as chosen, and the export made from it.
    calib: CalibExport,
    /// A chosen file being read (the browser reads it asynchronously).
    calib_read: CalibRead,
}

/// The frame callback, kept alive here and re-armed by itself every frame.
type FrameLoop = Rc<RefCell<Option<Closure<dyn FnMut(f64)>>>>;

/// The console: `new()`, then `start(root_id)`; `destroy()` stops it.
#[wasm_bindgen]
pub struct Console {
    inner: Rc<RefCell<Option<Inner>>>,
    raf: FrameLoop,
    ticker: Rc<RefCell<Option<ticker::Ticker>>>,
}

impl Default for Console {
    fn default() -> Self {
        Console::new()
    }
}

/// The page's URL parameters (crate::options).
fn page_options() -> PageOptions {
    let location = web_sys::window().map(|w| w.location());
    let params = location
        .as_ref()
        .and_then(|l| l.search().ok())
        .and_then(|s| web_sys::UrlSearchParams::new_with_str(&s).ok());
    let part = |f: fn(&web_sys::Location) -> Result<String, JsValue>| {
        location
            .as_ref()
            .and_then(|l| f(l).ok())
            .unwrap_or_default()
    };
    PageOptions::parse(
        |k| params.as_ref().and_then(|p| p.get(k)),
        &part(web_sys::Location::protocol),
        &part(web_sys::Location::host),
    )
}

#[wasm_bindgen]
impl Console {
    #[wasm_bindgen(constructor)]
    pub fn new() -> Console {
        install_panic_hook();
        Console {
            inner: Rc::default(),
            raf: Rc::default(),
            ticker: Rc::default(),
        }
    }

    /// Builds the page in `root_id` without the frame loop or the 3D view (tests drive
    /// [`Console::frame`] on their own clock).
    pub fn mount(&self, root_id: &str) -> Result<(), JsValue> {
        let dom = Dom::build(root_id)?;
        let options = page_options();
        dom.set_input("url-in", &options.ws_url);
        dom.set_attr("url-in", "placeholder", &options.example_url);
        if let Some(t) = &options.token {
            dom.set_input("token-in", t);
        }
        let mut app = App::new(if options.live {
            Mode::Live
        } else {
            Mode::Offline
        });
        if let Some(m) = options.method {
            app.set_method(m);
        }
        // The wall clock for exports: Unix seconds at page time 0.
        app.set_unix_at_zero(js_sys::Date::now() / 1000.0 - perf_now() / 1000.0);
        view::fill_methods(&dom, app.method());
        view::fill_models(&dom, &app.form.model);
        app.say(
            0.0,
            Level::Info,
            if options.live {
                "live mode: connect to the bridge"
            } else {
                "offline demo: start the simulated head"
            },
        );
        for w in &options.warnings {
            app.say(0.0, Level::Warn, format!("URL parameter ignored: {w}"));
        }
        let scale = RenderScale::new(options.scale);
        *self.inner.borrow_mut() = Some(Inner {
            app,
            dom,
            options,
            renderer: None,
            backend: "starting…".into(),
            offline: None,
            live: None,
            camera: Camera::default(),
            shown_encoders: Joints::ZERO,
            shown_angles: Joints::ZERO,
            up: None,
            basin: None,
            basin_running: false,
            basin_n: 9,
            basin_trials: 4,
            basin_range_deg: 60.0,
            log_details: false,
            stats: Stats::default(),
            scale,
            last_now: None,
            clock: 0.0,
            notices: Notices::default(),
            calib: CalibExport::default(),
            calib_read: CalibRead::default(),
        });
        Ok(())
    }

    /// Builds the page, starts the 3D view, the frame loop and the keep-alive ticker.
    pub fn start(&self, root_id: &str) -> Result<(), JsValue> {
        self.mount(root_id)?;
        self.start_view()?;
        self.start_ticker();
        self.hook_stop();
        let inner = self.inner.clone();
        let raf = self.raf.clone();
        *self.raf.borrow_mut() = Some(Closure::new(move |t: f64| {
            if panic::has_panicked() {
                return;
            }
            let alive = match inner.borrow_mut().as_mut() {
                Some(i) => {
                    i.frame(t);
                    true
                }
                None => false,
            };
            if alive {
                if let Some(cb) = raf.borrow().as_ref() {
                    let _ = web_sys::window()
                        .map(|w| w.request_animation_frame(cb.as_ref().unchecked_ref()));
                }
            }
        }));
        if let Some(cb) = self.raf.borrow().as_ref() {
            web_sys::window()
                .ok_or("no window")?
                .request_animation_frame(cb.as_ref().unchecked_ref())?;
        }
        Ok(())
    }

    /// One frame at `now_ms` (page clock): the loop calls this; tests call it directly.
    pub fn frame(&self, now_ms: f64) {
        if let Some(i) = self.inner.borrow_mut().as_mut() {
            i.frame(now_ms);
        }
    }

    /// One keep-alive tick at `now_ms`: the robot link and the calibration, no drawing
    /// (the ticker calls this; tests call it directly).
    pub fn tick(&self, now_ms: f64) {
        if let Some(i) = self.inner.borrow_mut().as_mut() {
            i.keep_alive(now_ms);
        }
    }

    /// Where the keep-alive ticks come from and how often, as JSON (`worker` or `interval`).
    pub fn ticker(&self) -> String {
        match self.ticker.borrow().as_ref() {
            Some(t) => serde_json::json!({
                "source": if t.uses_worker() { "worker" } else { "interval" },
                "period_ms": t.period_ms(),
            })
            .to_string(),
            None => "null".into(),
        }
    }

    /// Stops the loop, closes the link and empties the page.
    pub fn destroy(&self) {
        self.ticker.borrow_mut().take();
        if let Some(mut i) = self.inner.borrow_mut().take() {
            if let Some(mut l) = i.live.take() {
                l.disconnect(0.0, &mut i.app);
            }
            i.dom.root.set_inner_html("");
        }
        // The frame callback is left alone: the browser may still hold one pending call,
        // which finds no console and stops re-arming (dropping it here would make that call
        // hit a freed closure).
    }

    pub fn has_panicked() -> bool {
        panic::has_panicked()
    }

    /// The state a test or a script may check, as JSON.
    pub fn state(&self) -> String {
        let g = self.inner.borrow();
        let Some(i) = g.as_ref() else {
            return "null".into();
        };
        let a = &i.app;
        serde_json::json!({
            "mode": format!("{:?}", a.mode).to_lowercase(),
            "connection": a.connection().label(),
            "connected": a.connection().is_connected(),
            "run": format!("{:?}", a.run).to_lowercase(),
            "iterations": a.iterations.len(),
            "calibrating": a.is_calibrating(),
            "report": a.report,
            "truth": a.truth(),
            "encoders": a.encoders,
            "zero_applied": a.applied.as_ref().map(|z| z.offsets),
            "session": a.session(),
            "workspace_clear": a.workspace_clear,
            "limits_confirmed": a.limits_confirmed,
            "pause_reason": a.pause_reason,
            "end_reason": a.end_reason,
            "status_line": crate::app::summary::status_line(a, i.clock).1,
            "interrupted": a.interrupted().map(crate::app::summary::interrupted_text),
            "stop_answer": a.stop_answer.as_ref().map(|s| format!("{s:?}")),
            "last_sent": a.last_sent(),
            "clock": i.clock,
            "robot_moving": i.offline.as_ref().is_some_and(|r| r.is_moving()),
            "backend": i.backend,
            "log": a.log.iter().rev().take(10).map(|l| l.text.clone()).collect::<Vec<_>>(),
            "log_total": a.said,
        })
        .to_string()
    }

    /// Frame timing so far, as JSON (docs/benchmarks.md).
    pub fn stats(&self) -> String {
        let g = self.inner.borrow();
        g.as_ref().map_or("null".into(), |i| {
            let mut v = i.stats.to_json(&i.backend);
            v["samples"] = i.options.samples.into();
            v["render_scale"] = i.scale.scale().into();
            v.to_string()
        })
    }

    /// Runs `n` simulated calibrations in wasm; returns `[milliseconds, iterations]`
    /// (the core's step time in wasm, against the native figure of the same workload).
    pub fn bench_core(n: usize) -> Vec<f64> {
        let t0 = perf_now();
        let its = crate::bench::calibrations(n);
        vec![perf_now() - t0, its as f64]
    }
}

impl Console {
    /// A STOP (its button or Esc) is handled in its event, not at the next frame: frames
    /// can come a second late on a busy software GL (issue 20, point 3).
    fn hook_stop(&self) {
        let inner = Rc::downgrade(&self.inner);
        let hook: Box<dyn Fn() -> bool> = Box::new(move || {
            let Some(inner) = inner.upgrade() else {
                return false;
            };
            // Inside a frame (an event dispatched from the page's own code) the frame
            // handles the queue before it ends.
            let Ok(mut g) = inner.try_borrow_mut() else {
                return false;
            };
            g.as_mut().is_some_and(|i| {
                i.pressed(perf_now());
                true
            })
        });
        if let Some(i) = self.inner.borrow().as_ref() {
            *i.dom.stop_hook.borrow_mut() = Some(hook);
        }
    }

    /// Starts the ticker that keeps the bridge's watchdog fed and the calibration going when
    /// no frames come (a background tab), at the pace the live link asks for.
    fn start_ticker(&self) {
        let inner = self.inner.clone();
        let ticker = self.ticker.clone();
        let t = ticker::Ticker::start(TICK_MS_IDLE, move || {
            if panic::has_panicked() {
                return;
            }
            let wanted = match inner.try_borrow_mut() {
                Ok(mut g) => match g.as_mut() {
                    Some(i) => {
                        i.keep_alive(perf_now());
                        i.tick_ms()
                    }
                    None => return,
                },
                Err(_) => return,
            };
            if let Ok(mut t) = ticker.try_borrow_mut() {
                if let Some(t) = t.as_mut() {
                    t.set_period(wanted);
                }
            }
        });
        *self.ticker.borrow_mut() = Some(t);
    }

    /// Starts the 3D view (asynchronously: the adapter and device are promises), as the
    /// URL asked: `?view=off` leaves it out, `?backend=` and `?msaa=` choose how it draws.
    fn start_view(&self) -> Result<(), JsValue> {
        let (canvas, backend, samples) = {
            let mut guard = self.inner.borrow_mut();
            let inner = guard.as_mut().ok_or("not mounted")?;
            if !inner.options.view {
                inner.backend = "off (?view=off)".into();
                return Ok(());
            }
            let (w, h) = inner.dom.canvas_pixels();
            inner.dom.canvas.set_width(w);
            inner.dom.canvas.set_height(h);
            (
                inner.dom.canvas.clone(),
                inner.options.backend,
                inner.options.samples,
            )
        };
        let slot = self.inner.clone();
        wasm_bindgen_futures::spawn_local(async move {
            let r = Renderer::new(canvas, backend, true, samples).await;
            if let Some(inner) = slot.borrow_mut().as_mut() {
                match r {
                    Ok(r) => {
                        crate::render::mark("headcal:renderer");
                        inner.backend = r.backend_name.clone();
                        inner.renderer = Some(r);
                    }
                    Err(e) => {
                        inner.backend = "unavailable".into();
                        inner
                            .app
                            .say(0.0, Level::Error, format!("3D view unavailable: {e}"));
                    }
                }
            }
        });
        Ok(())
    }
}
