//! (wasm shell, in progress)
