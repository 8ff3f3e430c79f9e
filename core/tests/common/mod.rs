//! What several of the core's test files share: a test that gives the page's event loop a
//! turn before it runs, in wasm.
//!
//! wasm-bindgen-test runs a file's synchronous tests back to back in one poll, so in a
//! browser the page is blocked for the whole file; the runner's WebDriver calls give up after
//! 15-20 s (seen on a loaded 2-core machine with only a few seconds of work per test). A
//! [`yielding_test!`] is a plain `#[test]` natively and an async one in wasm that first awaits
//! a `setTimeout(0)`: the page is then blocked one test at a time.

/// Gives the page's event loop a turn (a `setTimeout(0)`).
#[cfg(target_arch = "wasm32")]
pub async fn breathe() {
    let promise = js_sys::Promise::new(&mut |resolve, _reject| {
        let global = js_sys::global();
        let set_timeout: js_sys::Function = js_sys::Reflect::get(&global, &"setTimeout".into())
            .expect("setTimeout")
            .into();
        set_timeout
            .call2(&global, &resolve, &0.into())
            .expect("setTimeout(resolve, 0)");
    });
    wasm_bindgen_futures::JsFuture::from(promise)
        .await
        .expect("a timer resolves");
}

/// A test that lets the page breathe before it runs in wasm; a plain test natively.
macro_rules! yielding_test {
    ($(#[$meta:meta])* fn $name:ident() $body:block) => {
        #[cfg(not(target_arch = "wasm32"))]
        $(#[$meta])*
        #[test]
        fn $name() $body

        #[cfg(target_arch = "wasm32")]
        $(#[$meta])*
        #[wasm_bindgen_test::wasm_bindgen_test]
        async fn $name() {
            $crate::common::breathe().await;
            $body
        }
    };
}
