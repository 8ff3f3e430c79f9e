//! Errors are never silent: a panic puts a banner on the page (and in the browser console)
//! and stops the frame loop.

use std::sync::atomic::{AtomicBool, Ordering};

static PANICKED: AtomicBool = AtomicBool::new(false);

pub fn has_panicked() -> bool {
    PANICKED.load(Ordering::SeqCst)
}

/// Shows any panic on the page (and in the console).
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
