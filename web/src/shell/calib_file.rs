//! Reading the robot's head-calib.xml that the technician chose (the browser reads a file
//! asynchronously: the text arrives in a later frame) and saving the patched one.

use super::{Inner, ShellError};
use crate::app::Level;
use crate::calib_export::CalibFile;
use wasm_bindgen::JsCast;

/// Larger than any calibrator file (robots-configuration's are about 3 kB).
const MAX_BYTES: f64 = 1_000_000.0;

impl Inner {
    /// The file input changed: start reading the chosen file.
    pub(super) fn read_calib_file(&mut self, now: f64) {
        let file = self
            .dom
            .doc
            .get_element_by_id("calib-file")
            .and_then(|e| e.dyn_into::<web_sys::HtmlInputElement>().ok())
            .and_then(|i| i.files())
            .and_then(|f| f.get(0));
        let Some(file) = file else {
            return;
        };
        let name = file.name();
        if file.size() > MAX_BYTES {
            self.app.say(
                now,
                Level::Warn,
                format!("{name} is {:.0} bytes: not a calibrator file", file.size()),
            );
            return;
        }
        let promise = file.text();
        let slot = self.calib_read.clone();
        wasm_bindgen_futures::spawn_local(async move {
            let text = match wasm_bindgen_futures::JsFuture::from(promise).await {
                Ok(v) => v
                    .as_string()
                    .ok_or_else(|| ShellError::FileRead("not text".into())),
                Err(e) => Err(ShellError::FileRead(crate::dom::js_error(&e))),
            };
            *slot.borrow_mut() = Some((name, text));
        });
    }

    /// Takes a file the browser finished reading, if any.
    pub(super) fn take_calib_file(&mut self, now: f64) {
        let Some((name, text)) = self.calib_read.borrow_mut().take() else {
            return;
        };
        match text {
            Ok(text) => {
                self.app.say(
                    now,
                    Level::Info,
                    format!(
                        "{name} read ({} bytes): the export shows its diff",
                        text.len()
                    ),
                );
                self.calib.set_file(CalibFile { name, text });
            }
            Err(e) => self
                .app
                .say(now, Level::Warn, format!("{name} could not be read: {e}")),
        }
    }
}
