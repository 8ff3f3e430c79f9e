//! What the page's controls do: buttons, fields, orbit and zoom, exports.

use super::Inner;
use crate::app::{App, Connection, Level, Mode};
use crate::basin::BasinJob;
use crate::dom::UiEvent;
use crate::robot::OfflineRobot;
use crate::socket::LiveLink;
use headcal_core::sim::SimConfig;
use headcal_core::{Joints, Method};
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

impl Inner {
    pub(super) fn ui(&mut self, now: f64, e: UiEvent) {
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
            "connect" => match crate::live::bridge_url(&self.dom.input_value("url-in")) {
                Ok(url) => {
                    let token = Some(self.dom.input_value("token-in")).filter(|t| !t.is_empty());
                    let mut link = LiveLink::new(url, token);
                    app.mode = Mode::Live;
                    link.connect(now, app);
                    self.live = Some(link);
                    Ok(())
                }
                // Said once by the caller below; the pill shows it too. A link still
                // retrying the old address stops: the technician asked for another one.
                Err(e) => {
                    if let Some(mut l) = self.live.take() {
                        l.disconnect(now, app);
                    }
                    app.connection = Connection::Failed { reason: e.clone() };
                    Err(e)
                }
            },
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
            "dl-json" | "dl-config" | "copy" => self.export(a),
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
            "basin-n" => self.basin_n = value.parse().unwrap_or(self.basin_n),
            "basin-trials" => self.basin_trials = value.parse().unwrap_or(self.basin_trials),
            "basin-range" => self.basin_range_deg = value.parse().unwrap_or(self.basin_range_deg),
            "calib-file" => self.read_calib_file(now),
            _ => app.say(now, Level::Warn, format!("unknown field {name}")),
        }
    }

    fn export(&mut self, what: &str) -> Result<(), String> {
        let report = self.app.report.as_ref().ok_or("no report yet")?;
        let calib = self.calib.view(Some(report), super::frame::RUN_ZERO);
        let snippet = calib.text();
        match what {
            "dl-json" => {
                let json = crate::export::report_json(report, self.app.truth());
                download("headcal-report.json", "application/json", &json)?
            }
            "dl-config" => {
                let (name, text) = calib
                    .download()
                    .ok_or("choose the robot's head-calib.xml first")?;
                download(name, "application/xml", text)?
            }
            _ => {
                let clip = web_sys::window()
                    .ok_or("no window")?
                    .navigator()
                    .clipboard();
                // The write is a promise: say what happened when it settles, not before.
                let promise = clip.write_text(&snippet);
                let notices = self.notices.clone();
                wasm_bindgen_futures::spawn_local(async move {
                    let note = match wasm_bindgen_futures::JsFuture::from(promise).await {
                        Ok(_) => (
                            Level::Info,
                            "iCub export copied to the clipboard".to_string(),
                        ),
                        Err(e) => (
                            Level::Error,
                            format!(
                                "the clipboard refused the iCub export ({}): use the download",
                                crate::dom::js_error(&e)
                            ),
                        ),
                    };
                    notices.borrow_mut().push(note);
                });
            }
        }
        self.app.exported = true;
        Ok(())
    }
}

/// Saves `text` as a file through a temporary link.
fn download(name: &str, mime: &str, text: &str) -> Result<(), String> {
    let err = |e: JsValue| format!("download failed: {}", crate::dom::js_error(&e));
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
    // The browser reads the blob after this returns: free it a minute later, not now.
    let revoke = Closure::once_into_js(move || {
        let _ = web_sys::Url::revoke_object_url(&url);
    });
    if let Some(w) = web_sys::window() {
        let _ =
            w.set_timeout_with_callback_and_timeout_and_arguments_0(revoke.unchecked_ref(), 60_000);
    }
    Ok(())
}
