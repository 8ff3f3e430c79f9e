//! The thin web shell (egui's `web.rs` pattern): one `#[wasm_bindgen]` handle, a panic hook
//! that shows the error on the page, and the frame loop that ties app, robot link, renderer
//! and page together. Everything it calls is tested elsewhere; this file only wires.

use crate::app::{App, Connection, Level, Mode};
use crate::basin::BasinJob;
use crate::dom::view::{self, ViewInfo};
use crate::dom::{Dom, UiEvent};
use crate::render::{Backend, Renderer};
use crate::robot::{OfflineRobot, RobotInput};
use crate::scene::{Camera, HeadScene};
use crate::socket::LiveLink;
use headcal_core::sim::SimConfig;
use headcal_core::{Joints, Method};
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

static PANICKED: AtomicBool = AtomicBool::new(false);

/// Shows any panic on the page (and in the console): errors are never silent.
pub fn install_panic_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        std::panic::set_hook(Box::new(|info| {
            PANICKED.store(true, Ordering::SeqCst);
            let text = format!("headcal console crashed — reload the page. The robot's bridge stops the head when the console goes silent.\n\n{info}");
            show_error(&text);
        }));
    });
}

/// Puts `text` in a banner over the page (and in the browser console).
pub fn show_error(text: &str) {
    web_sys::console::error_1(&text.into());
    let Some(doc) = web_sys::window().and_then(|w| w.document()) else {
        return;
    };
    let el = doc.get_element_by_id("hc-panic").or_else(|| {
        let e = doc.create_element("div").ok()?;
        e.set_id("hc-panic");
        e.set_attribute("role", "alert").ok()?;
        doc.body()?.append_child(&e).ok()?;
        Some(e)
    });
    if let Some(el) = el {
        el.set_text_content(Some(text));
    }
}

fn perf_now() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map_or(0.0, |p| p.now())
}

/// Frame timing, for `stats()` and docs/benchmarks.md.
#[derive(Default)]
struct Stats {
    first_frame_ms: Option<f64>,
    last_frame: Option<f64>,
    intervals: VecDeque<f64>,
    work: VecDeque<f64>,
    calib_intervals: Vec<f64>,
    calib_work: Vec<f64>,
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

fn p95(v: &[f64]) -> Option<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s.get(((s.len() as f64 * 0.95) as usize).min(s.len().saturating_sub(1)))
        .copied()
}

struct Inner {
    app: App,
    dom: Dom,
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
    truth_in: [String; 3],
    seed: u64,
    stats: Stats,
    last_now: Option<f64>,
}

/// The frame callback, kept alive here and re-armed by itself every frame.
type FrameLoop = Rc<RefCell<Option<Closure<dyn FnMut(f64)>>>>;

/// The console: `new()`, then `start(root_id)`; `destroy()` stops it.
#[wasm_bindgen]
pub struct Console {
    inner: Rc<RefCell<Option<Inner>>>,
    raf: FrameLoop,
}

impl Default for Console {
    fn default() -> Self {
        Console::new()
    }
}

#[wasm_bindgen]
impl Console {
    #[wasm_bindgen(constructor)]
    pub fn new() -> Console {
        install_panic_hook();
        Console {
            inner: Rc::default(),
            raf: Rc::default(),
        }
    }

    /// Builds the page in `root_id` without the frame loop or the 3D view (tests drive
    /// [`Console::frame`] on their own clock).
    pub fn mount(&self, root_id: &str) -> Result<(), JsValue> {
        let dom = Dom::build(root_id)?;
        let params = web_sys::window()
            .and_then(|w| w.location().search().ok())
            .and_then(|s| web_sys::UrlSearchParams::new_with_str(&s).ok());
        let get = |k: &str| {
            params
                .as_ref()
                .and_then(|p| p.get(k))
                .filter(|v| !v.is_empty())
        };
        let token = get("token");
        let location = web_sys::window().map(|w| w.location());
        let url = get("ws").unwrap_or_else(|| {
            let proto = location
                .as_ref()
                .and_then(|l| l.protocol().ok())
                .unwrap_or_default();
            let host = location
                .as_ref()
                .and_then(|l| l.host().ok())
                .unwrap_or_default();
            crate::live::default_url(
                &proto,
                if host.is_empty() {
                    "127.0.0.1:8080"
                } else {
                    &host
                },
            )
        });
        dom.set_input("url-in", &url);
        if let Some(t) = &token {
            dom.set_input("token-in", t);
        }
        let live = token.is_some() || get("mode").as_deref() == Some("live");
        let mut app = App::new(if live { Mode::Live } else { Mode::Offline });
        if let Some(m) = get("method").and_then(|m| m.parse::<Method>().ok()) {
            app.method = m;
        }
        view::fill_methods(&dom, app.method);
        app.say(
            0.0,
            Level::Info,
            if live {
                "live mode: connect to the bridge"
            } else {
                "offline demo: start the simulated head"
            },
        );
        *self.inner.borrow_mut() = Some(Inner {
            app,
            dom,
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
            truth_in: Default::default(),
            seed: 1,
            stats: Stats::default(),
            last_now: None,
        });
        Ok(())
    }

    /// Builds the page, starts the 3D view and the frame loop.
    pub fn start(&self, root_id: &str) -> Result<(), JsValue> {
        self.mount(root_id)?;
        let canvas = {
            let guard = self.inner.borrow();
            let inner = guard.as_ref().ok_or("not mounted")?;
            let (w, h) = inner.dom.canvas_pixels();
            inner.dom.canvas.set_width(w);
            inner.dom.canvas.set_height(h);
            inner.dom.canvas.clone()
        };
        let slot = self.inner.clone();
        wasm_bindgen_futures::spawn_local(async move {
            let r = Renderer::new(canvas, Backend::Auto, true).await;
            if let Some(inner) = slot.borrow_mut().as_mut() {
                match r {
                    Ok(r) => {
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
        let inner = self.inner.clone();
        let raf = self.raf.clone();
        *self.raf.borrow_mut() = Some(Closure::new(move |t: f64| {
            if PANICKED.load(Ordering::SeqCst) {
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

    /// Stops the loop, closes the link and empties the page.
    pub fn destroy(&self) {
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
        PANICKED.load(Ordering::SeqCst)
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
            "connection": a.connection.label(),
            "connected": a.connection.is_connected(),
            "run": format!("{:?}", a.run).to_lowercase(),
            "iterations": a.iterations.len(),
            "calibrating": a.is_calibrating(),
            "report": a.report,
            "truth": a.truth(),
            "encoders": a.encoders,
            "robot_moving": i.offline.as_ref().is_some_and(|r| r.is_moving()),
            "backend": i.backend,
            "log": a.log.iter().rev().take(10).map(|l| l.text.clone()).collect::<Vec<_>>(),
        })
        .to_string()
    }

    /// Frame timing so far, as JSON (docs/benchmarks.md).
    pub fn stats(&self) -> String {
        let g = self.inner.borrow();
        let Some(i) = g.as_ref() else {
            return "null".into();
        };
        let s = &i.stats;
        let iv: Vec<f64> = s.intervals.iter().copied().collect();
        serde_json::json!({
            "backend": i.backend,
            "first_frame_ms": s.first_frame_ms,
            "frames": iv.len(),
            "frame_interval_ms_mean": mean(iv.iter().copied()),
            "frame_interval_ms_p95": p95(&iv),
            "frame_work_ms_mean": mean(s.work.iter().copied()),
            "calibration_frames": s.calib_intervals.len(),
            "calibration_frame_interval_ms_mean": mean(s.calib_intervals.iter().copied()),
            "calibration_frame_interval_ms_p95": p95(&s.calib_intervals),
            "calibration_frame_work_ms_mean": mean(s.calib_work.iter().copied()),
            "calibration_frame_work_ms_p95": p95(&s.calib_work),
        })
        .to_string()
    }

    /// Runs `n` simulated calibrations in wasm; returns `[milliseconds, iterations]`
    /// (the core's step time in wasm, against the native figure of the same workload).
    pub fn bench_core(n: usize) -> Vec<f64> {
        let t0 = perf_now();
        let its = crate::bench::calibrations(n);
        vec![perf_now() - t0, its as f64]
    }
}

impl Inner {
    fn frame(&mut self, now_ms: f64) {
        let t0 = perf_now();
        let now = now_ms / 1000.0;
        for e in self.dom.drain_events() {
            self.ui(now, e);
        }
        self.route(now);
        self.app.tick(now);
        self.route(now);
        if self.basin_running {
            if let Some(job) = self.basin.as_mut() {
                let start = perf_now();
                job.run_while(|| perf_now() - start < 6.0);
                self.basin_running = !job.is_done();
            }
        }
        self.update_view(now);
        let info = ViewInfo {
            backend: &self.backend,
            basin: self.basin.as_ref(),
            basin_running: self.basin_running,
            shown_angles: self.shown_angles,
        };
        view::render(&self.dom, &self.app, now, &info);
        let work = perf_now() - t0;
        let s = &mut self.stats;
        if let Some(last) = s.last_frame {
            let dt = now_ms - last;
            s.intervals.push_back(dt);
            s.work.push_back(work);
            while s.intervals.len() > 600 {
                s.intervals.pop_front();
                s.work.pop_front();
            }
            if self.app.is_calibrating() {
                s.calib_intervals.push(dt);
                s.calib_work.push(work);
            }
        }
        s.last_frame = Some(now_ms);
    }

    /// Carries requests to the robot and its reports back.
    fn route(&mut self, now: f64) {
        match (self.app.mode, self.offline.as_mut(), self.live.as_mut()) {
            (Mode::Offline, Some(robot), _) => {
                while let Some(r) = self.app.poll_request() {
                    robot.handle(now, r);
                }
                for i in robot.tick(now) {
                    self.app.handle(now, i);
                }
            }
            (Mode::Live, _, Some(link)) => {
                link.poll(now, &mut self.app);
                while let Some(r) = self.app.poll_request() {
                    link.send(now, &r, &mut self.app);
                }
            }
            _ => {
                while let Some(r) = self.app.poll_request() {
                    self.app.handle(
                        now,
                        RobotInput::Error {
                            message: format!("no robot connected: {r:?} not sent"),
                        },
                    );
                }
            }
        }
    }

    fn update_view(&mut self, now: f64) {
        let dt = self.last_now.map_or(0.0, |t| (now - t).clamp(0.0, 0.25));
        self.last_now = Some(now);
        // The encoder stream comes at 20-30 Hz: ease towards it so the head glides.
        let target = match &self.offline {
            Some(r) if self.app.mode == Mode::Offline => r.encoders(now),
            _ => self.app.encoders,
        };
        let k = if self.app.mode == Mode::Offline {
            1.0
        } else {
            1.0 - (-dt * 14.0).exp()
        };
        self.shown_encoders = self.shown_encoders + (target - self.shown_encoders) * k;
        self.shown_angles = self.shown_encoders + self.app.view_offset();
        if let Some(obs) = &self.app.imu.last {
            let u = obs.imu.up();
            let a = 1.0 - (-dt * 6.0).exp();
            let prev = self.up.unwrap_or([u.x, u.y, u.z]);
            self.up = Some([
                prev[0] + (u.x - prev[0]) * a,
                prev[1] + (u.y - prev[1]) * a,
                prev[2] + (u.z - prev[2]) * a,
            ]);
        }
        let Some(r) = self.renderer.as_mut() else {
            return;
        };
        let (w, h) = self.dom.canvas_pixels();
        if self.dom.canvas.width() != w || self.dom.canvas.height() != h {
            self.dom.canvas.set_width(w);
            self.dom.canvas.set_height(h);
        }
        r.resize(w, h);
        let scene = HeadScene {
            head: self.app.config.head,
            angles: self.shown_angles,
            up_in_sensor: self.up,
            ghost: true,
        };
        match r.render(&scene, &self.camera) {
            Ok(()) => {
                if self.stats.first_frame_ms.is_none() {
                    self.stats.first_frame_ms = Some(perf_now());
                }
            }
            Err(e) => {
                self.app.say(now, Level::Error, format!("3D view: {e}"));
                self.renderer = None;
                self.backend = "failed".into();
            }
        }
    }

    fn ui(&mut self, now: f64, e: UiEvent) {
        match e {
            UiEvent::Action(a) => self.action(now, &a),
            UiEvent::Field {
                name,
                value,
                checked,
            } => self.field(now, &name, &value, checked),
            UiEvent::Orbit { dx, dy } => self.camera.orbit(dx, dy),
            UiEvent::Zoom { delta } => self.camera.zoom(delta),
        }
    }

    fn action(&mut self, now: f64, a: &str) {
        let app = &mut self.app;
        let refuse_busy = |app: &mut App| {
            let busy = app.is_busy();
            if busy {
                app.say(now, Level::Warn, "finish or abort the run first");
            }
            busy
        };
        let result = match a {
            "stop" => {
                app.stop_now(now);
                Ok(())
            }
            "mode-offline" | "mode-live" => {
                if !refuse_busy(app) {
                    let mode = if a == "mode-live" {
                        Mode::Live
                    } else {
                        Mode::Offline
                    };
                    if mode != app.mode {
                        if let Some(mut l) = self.live.take() {
                            l.disconnect(now, app);
                        }
                        self.offline = None;
                        app.mode = mode;
                        app.connection = Connection::Disconnected;
                        app.imu.clear();
                    }
                }
                Ok(())
            }
            "sim-start" => {
                if !refuse_busy(app) {
                    let mut sim = SimConfig::random(self.seed, 30f64.to_radians());
                    let mut o = sim.offsets.to_array();
                    for (k, s) in self.truth_in.iter().enumerate() {
                        if let Ok(v) = s.trim().parse::<f64>() {
                            o[k] = v.to_radians();
                        }
                    }
                    sim.offsets = Joints::from_array(o);
                    self.offline = Some(OfflineRobot::new(sim.clone()));
                    app.connect_offline(now, &sim);
                }
                Ok(())
            }
            "connect" => {
                let url = self.dom.input_value("url-in");
                let token = Some(self.dom.input_value("token-in")).filter(|t| !t.is_empty());
                let mut link = LiveLink::new(url, token);
                app.mode = Mode::Live;
                link.connect(now, app);
                self.live = Some(link);
                Ok(())
            }
            "disconnect" => {
                if let Some(mut l) = self.live.take() {
                    l.disconnect(now, app);
                }
                if self.offline.take().is_some() {
                    app.connection = Connection::Disconnected;
                }
                Ok(())
            }
            "step" => app.step(now),
            "run" => app.run_all(now),
            "pause" => {
                app.pause();
                Ok(())
            }
            "abort" => {
                app.abort(now);
                Ok(())
            }
            "verify" => app.start_verify(now),
            "apply" => app.apply_zero(now),
            "dl-json" | "dl-config" | "copy" => self.export(now, a),
            "basin-start" => {
                let half = self.basin_range_deg.to_radians();
                self.basin = Some(BasinJob::new(
                    app.method,
                    self.basin_n,
                    half,
                    self.basin_trials,
                    self.seed,
                ));
                self.basin_running = true;
                Ok(())
            }
            "basin-stop" => {
                self.basin_running = false;
                Ok(())
            }
            other => Err(format!("unknown action {other}")),
        };
        if let Err(e) = result {
            self.app.say(now, Level::Warn, format!("{a}: {e}"));
        }
        self.route(now);
    }

    fn field(&mut self, now: f64, name: &str, value: &str, checked: bool) {
        let app = &mut self.app;
        match name {
            "truth-tilt" => self.truth_in[0] = value.into(),
            "truth-swing" => self.truth_in[1] = value.into(),
            "truth-pan" => self.truth_in[2] = value.into(),
            "seed" => self.seed = value.parse().unwrap_or(self.seed),
            "workspace" => app.workspace_clear = checked,
            "limits" => app.limits_confirmed = checked,
            "method" => {
                if let Ok(m) = value.parse::<Method>() {
                    app.method = m;
                }
            }
            "samples" => {
                if let Ok(n) = value.parse::<usize>() {
                    // The bridge takes at most 100 samples per request.
                    app.config.samples_per_pose = n.clamp(1, 100);
                }
            }
            "basin-n" => self.basin_n = value.parse().unwrap_or(9),
            "basin-trials" => self.basin_trials = value.parse().unwrap_or(4),
            "basin-range" => self.basin_range_deg = value.parse().unwrap_or(45.0),
            _ => app.say(now, Level::Warn, format!("unknown field {name}")),
        }
    }

    fn export(&mut self, now: f64, what: &str) -> Result<(), String> {
        let report = self.app.report.as_ref().ok_or("no report yet")?;
        let json = crate::export::report_json(report, self.app.truth());
        let snippet = crate::export::config_snippet(report);
        match what {
            "dl-json" => download("headcal-report.json", "application/json", &json)?,
            "dl-config" => download("headcal-neck.ini", "text/plain", &snippet)?,
            _ => {
                let clip = web_sys::window()
                    .ok_or("no window")?
                    .navigator()
                    .clipboard();
                let _ = clip.write_text(&snippet);
                self.app.say(
                    now,
                    Level::Info,
                    "configuration snippet copied to the clipboard",
                );
            }
        }
        self.app.exported = true;
        Ok(())
    }
}

/// Saves `text` as a file through a temporary link.
fn download(name: &str, mime: &str, text: &str) -> Result<(), String> {
    let err = |e: JsValue| format!("download failed: {e:?}");
    let parts = js_sys::Array::of1(&JsValue::from_str(text));
    let opts = web_sys::BlobPropertyBag::new();
    opts.set_type(mime);
    let blob = web_sys::Blob::new_with_str_sequence_and_options(&parts, &opts).map_err(err)?;
    let url = web_sys::Url::create_object_url_with_blob(&blob).map_err(err)?;
    let doc = web_sys::window()
        .and_then(|w| w.document())
        .ok_or("no document")?;
    let a: web_sys::HtmlAnchorElement = doc
        .create_element("a")
        .map_err(err)?
        .dyn_into()
        .map_err(|_| "not an anchor")?;
    a.set_href(&url);
    a.set_download(name);
    a.click();
    let _ = web_sys::Url::revoke_object_url(&url);
    Ok(())
}
