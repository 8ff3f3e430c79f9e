//! The keep-alive and progress tick, independent of frames. `requestAnimationFrame` stops
//! in a background tab and the page's own timers are throttled there (to once a second,
//! later once a minute), which let the bridge's one-second watchdog stop the head. A
//! dedicated worker's timer keeps its pace: it posts a message every period, and the page
//! handles it like a frame without drawing. Where no worker can be made (a strict content
//! security policy), a page `setInterval` stands in.

use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

/// The worker: a timer that posts `0` every period (ms), the period set by each message.
const WORKER_JS: &str = "let id = null; onmessage = (e) => { clearInterval(id); id = setInterval(() => postMessage(0), e.data); };";

pub struct Ticker {
    worker: Option<web_sys::Worker>,
    interval: Option<i32>,
    url: Option<String>,
    period_ms: f64,
    callback: Closure<dyn FnMut(JsValue)>,
}

impl Ticker {
    /// Calls `on_tick` every `period_ms`, from a worker if one can be made.
    pub fn start(period_ms: f64, on_tick: impl FnMut() + 'static) -> Ticker {
        let mut on_tick = on_tick;
        let callback = Closure::<dyn FnMut(JsValue)>::new(move |_| on_tick());
        let mut t = Ticker {
            worker: None,
            interval: None,
            url: None,
            period_ms,
            callback,
        };
        if t.start_worker().is_err() {
            t.start_interval();
        }
        t
    }

    /// Whether the ticks come from a worker (else from the page's throttled timers).
    pub fn uses_worker(&self) -> bool {
        self.worker.is_some()
    }

    pub fn period_ms(&self) -> f64 {
        self.period_ms
    }

    fn start_worker(&mut self) -> Result<(), JsValue> {
        let parts = js_sys::Array::of1(&JsValue::from_str(WORKER_JS));
        let opts = web_sys::BlobPropertyBag::new();
        opts.set_type("text/javascript");
        let blob = web_sys::Blob::new_with_str_sequence_and_options(&parts, &opts)?;
        let url = web_sys::Url::create_object_url_with_blob(&blob)?;
        let worker = web_sys::Worker::new(&url)?;
        worker.set_onmessage(Some(self.callback.as_ref().unchecked_ref()));
        worker.post_message(&JsValue::from_f64(self.period_ms))?;
        self.worker = Some(worker);
        self.url = Some(url);
        Ok(())
    }

    fn start_interval(&mut self) {
        self.interval = web_sys::window().and_then(|w| {
            w.set_interval_with_callback_and_timeout_and_arguments_0(
                self.callback.as_ref().unchecked_ref(),
                self.period_ms.round() as i32,
            )
            .ok()
        });
    }

    /// A new period (ms), from the next tick on.
    pub fn set_period(&mut self, period_ms: f64) {
        if (period_ms - self.period_ms).abs() < 0.5 {
            return;
        }
        self.period_ms = period_ms;
        if let Some(w) = &self.worker {
            let _ = w.post_message(&JsValue::from_f64(period_ms));
        } else {
            self.stop_interval();
            self.start_interval();
        }
    }

    fn stop_interval(&mut self) {
        if let (Some(id), Some(w)) = (self.interval.take(), web_sys::window()) {
            w.clear_interval_with_handle(id);
        }
    }
}

impl Drop for Ticker {
    /// Nothing may call the callback once it is freed: the worker loses its handler and
    /// ends, the interval is cleared.
    fn drop(&mut self) {
        if let Some(w) = self.worker.take() {
            w.set_onmessage(None);
            w.terminate();
        }
        if let Some(url) = self.url.take() {
            let _ = web_sys::Url::revoke_object_url(&url);
        }
        self.stop_interval();
    }
}
