//! # headcal-web: the browser console
//!
//! A thin wasm-bindgen shell over `headcal-core`, in the manner of egui's web shell: one
//! `#[wasm_bindgen]` handle ([`shell::Console`]: `new`, `start`, `destroy`, `has_panicked`)
//! and a panic hook that puts the error on the page.
//!
//! Split by concern. Plain Rust, built and tested natively too:
//! - [`app`]: the console's state machine (connection, checks, calibration driving);
//! - [`robot`]: the request/input vocabulary and the offline demo's simulated robot;
//! - [`monitor`]: the IMU stillness check; [`workflow`]: the guided steps;
//! - [`live`]: the bridge protocol mapping and reconnect backoff;
//! - [`plots`], [`basin`], [`export`]: SVG charts, the chunked basin map, reports;
//! - [`calib_export`]: the robot's own `head-calib.xml`, patched with the result;
//! - [`scene`]: the plain `HeadScene` the renderer draws, its mesh and the orbit camera.
//!
//! wasm32 only: `shell` (the handle and the frame loop), `dom` (building and updating the
//! page), `render` (wgpu: WebGPU where available, WebGL2 otherwise) and `socket` (the
//! WebSocket client with reconnect).

pub mod action;
pub mod app;
pub mod basin;
pub mod bench;
pub mod calib_export;
pub mod export;
pub mod live;
pub mod monitor;
pub mod options;
pub mod plots;
pub mod quality;
pub mod robot;
pub mod scene;
pub mod workflow;

#[cfg(target_arch = "wasm32")]
pub mod dom;
#[cfg(target_arch = "wasm32")]
pub mod render;
#[cfg(target_arch = "wasm32")]
pub mod shell;
#[cfg(target_arch = "wasm32")]
pub mod socket;
