//! What the page's controls do: buttons, fields, orbit and zoom, exports.

use super::{Inner, ShellError};
use crate::app::{AppError, Connection, Level, Mode};
use crate::basin::BasinJob;
use crate::dom::{Action, UiEvent};
use crate::live::SessionError;
use crate::robot::OfflineRobot;
use crate::socket::LiveLink;
use headcal_core::Method;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

impl Inner {
    pub(super) fn ui(&mut self, now: f64, e: UiEvent) {
        match e {
            UiEvent::Action(a) => self.action(now, a),
            UiEvent::Unknown(name) => {
                let e = ShellError::UnknownAction(name);
                self.app.say(now, Level::Warn, e.to_string());
            }
            UiEvent::Field {
                name,
                value,
                checked,
            } => self.field(now, &name, &value, checked),
            UiEvent::Orbit { dx, dy } => self.camera.orbit(dx, dy),
            UiEvent::Zoom { delta } => self.camera.zoom(delta),
        }
    }

    fn action(&mut self, now: f64, a: Action) {
        let app = &mut self.app;
        let result: Result<(), ShellError> = match a {
            Action::Stop => {
                // The frame out first; then the run's end (its partial report takes time).
                app.press_stop(now);
                self.send_requests(now);
                self.app.settle_stop(now);
                Ok(())
            }
            Action::ModeOffline | Action::ModeLive => {
                let mode = if a == Action::ModeLive {
                    Mode::Live
                } else {
                    Mode::Offline
                };
                if mode == app.mode {
                    Ok(())
                } else {
                    let switched = app.switch_mode(now, mode).map_err(ShellError::from);
                    if switched.is_ok() {
                        if let Some(mut l) = self.live.take() {
                            l.disconnect(now, &mut self.app);
                        }
                        self.offline = None;
                    }
                    switched
                }
            }
            Action::SimStart => {
                if app.is_busy() {
                    Err(AppError::Busy("finish or abort the run first").into())
                } else {
                    let preset = app.form.preset();
                    app.form
                        .sim_config()
                        .map(|sim| {
                            self.offline = Some(OfflineRobot::new(sim.clone()));
                            app.connect_offline_preset(now, &sim, preset);
                        })
                        .map_err(ShellError::from)
                }
            }
            Action::Connect | Action::Watch => self.connect(now, a == Action::Watch),
            Action::RequestControl => {
                let token = self.dom.input_value("token-in");
                match self.live.as_mut() {
                    Some(l) => l
                        .request_control(now, &token, &mut self.app)
                        .map_err(ShellError::from),
                    None => Err(SessionError::NotConnected.into()),
                }
            }
            Action::Disconnect => {
                if let Some(mut l) = self.live.take() {
                    l.disconnect(now, app);
                }
                if self.offline.take().is_some() {
                    app.set_connection(Connection::Disconnected);
                }
                Ok(())
            }
            Action::DismissInterrupted => {
                app.dismiss_interrupted();
                Ok(())
            }
            Action::Step => app.step(now).map_err(ShellError::from),
            Action::Run => app.run_all(now).map_err(ShellError::from),
            Action::Pause => {
                app.pause(now);
                Ok(())
            }
            Action::Abort => {
                app.abort(now);
                Ok(())
            }
            Action::Verify => app.start_verify(now).map_err(ShellError::from),
            Action::Apply => app.apply_zero(now).map_err(ShellError::from),
            Action::DownloadJson | Action::DownloadConfig | Action::Copy => self.export(now, a),
            Action::BasinStart => {
                let half = self.basin_range_deg.to_radians();
                self.basin = Some(BasinJob::new(
                    app.method(),
                    self.basin_n,
                    half,
                    self.basin_trials,
                    self.basin_seed(),
                ));
                self.basin_running = true;
                Ok(())
            }
            Action::BasinStop => {
                self.basin_running = false;
                Ok(())
            }
        };
        if let Err(e) = result {
            self.app.say(now, Level::Warn, format!("{a}: {e}"));
        }
        self.route(now);
    }

    /// The seed the offline fields give (the basin map's too), or 1 while it is in error.
    fn basin_seed(&self) -> u64 {
        crate::app::fields::seed(&self.app.form.seed).unwrap_or(1)
    }

    /// Connect (with the token) or Watch only (without), to the address typed.
    fn connect(&mut self, now: f64, watch: bool) -> Result<(), ShellError> {
        let example = self.options.example_url.clone();
        let checked = crate::live::bridge_url(&self.dom.input_value("url-in"), &example)
            .map_err(ShellError::from);
        let token = self.dom.input_value("token-in").trim().to_string();
        let checked = checked.and_then(|u| {
            if !watch && token.is_empty() {
                Err(ShellError::NoToken)
            } else {
                Ok(u)
            }
        });
        match checked {
            Ok((url, note)) => {
                if let Some(n) = note {
                    self.app.say(now, Level::Info, n);
                    self.dom.set_input("url-in", &url);
                }
                if let Some(mut l) = self.live.take() {
                    l.disconnect(now, &mut self.app);
                }
                self.app.switch_mode(now, Mode::Live)?;
                self.offline = None;
                let mut link = LiveLink::new(url, Some(token).filter(|t| !t.is_empty()), watch);
                link.connect(now, &mut self.app);
                self.live = Some(link);
                Ok(())
            }
            // Said once by the caller; the pill shows it too. A link still retrying the
            // old address stops: the technician asked for another one.
            Err(e) => {
                if let Some(mut l) = self.live.take() {
                    l.disconnect(now, &mut self.app);
                }
                self.app.set_connection(Connection::Failed {
                    reason: e.to_string(),
                });
                Err(e)
            }
        }
    }

    fn field(&mut self, now: f64, name: &str, value: &str, checked: bool) {
        let app = &mut self.app;
        if app.set_field(name, value) {
            return;
        }
        match name {
            "workspace" => app.set_workspace_clear(now, checked),
            "limits" => app.set_limits_confirmed(now, checked),
            "method" => {
                if let Ok(m) = value.parse::<Method>() {
                    app.set_method(m);
                }
            }
            "log-details" => self.log_details = checked,
            "basin-n" => self.basin_n = value.parse().unwrap_or(self.basin_n),
            "basin-trials" => self.basin_trials = value.parse().unwrap_or(self.basin_trials),
            "basin-range" => self.basin_range_deg = value.parse().unwrap_or(self.basin_range_deg),
            "calib-file" => self.read_calib_file(now),
            // Read when Connect is pressed.
            "url" | "token" => {}
            _ => app.say(now, Level::Debug, format!("unknown field {name}")),
        }
    }

    fn export(&mut self, now: f64, what: Action) -> Result<(), ShellError> {
        let bridge = self.live.as_ref().map(|l| l.url().to_string());
        let zero = super::frame::run_zero(&self.app);
        let ctx = crate::export::ExportContext::of(&self.app, now, bridge.as_deref())
            .ok_or(ShellError::NoReport)?;
        let calib = self.calib.view(Some(ctx.report), zero);
        // What the export panel shows: whether it was applied, then the robot's file.
        let snippet = crate::export::with_applied_note(&ctx, calib.text());
        match what {
            Action::DownloadJson => {
                let json = crate::export::report_json(&ctx);
                download("headcal-report.json", "application/json", &json)?
            }
            Action::DownloadConfig => {
                let (name, text) = calib.download().ok_or(ShellError::NoCalibFile)?;
                download(name, "application/xml", text)?
            }
            _ => {
                let clip = web_sys::window()
                    .ok_or(ShellError::NoPage("window"))?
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
        self.app.mark_exported();
        Ok(())
    }
}

/// Saves `text` as a file through a temporary link.
fn download(name: &str, mime: &str, text: &str) -> Result<(), ShellError> {
    let err = |e: JsValue| ShellError::Download(crate::dom::js_error(&e));
    let parts = js_sys::Array::of1(&JsValue::from_str(text));
    let opts = web_sys::BlobPropertyBag::new();
    opts.set_type(mime);
    let blob = web_sys::Blob::new_with_str_sequence_and_options(&parts, &opts).map_err(err)?;
    let url = web_sys::Url::create_object_url_with_blob(&blob).map_err(err)?;
    let doc = web_sys::window()
        .and_then(|w| w.document())
        .ok_or(ShellError::NoPage("document"))?;
    let a: web_sys::HtmlAnchorElement = doc
        .create_element("a")
        .map_err(err)?
        .dyn_into()
        .map_err(|_| ShellError::Download("not an anchor".into()))?;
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
