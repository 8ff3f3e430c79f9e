//! What headcal's test suites share across crates, as a library rather than files included
//! by `#[path]` (a dev-dependency only; nothing here ships):
//! - [`serve`]: the real `headcal serve` on an ephemeral port and a raw WebSocket client;
//! - [`cli`]: a command run to its end, and the JSON object it printed;
//! - [`banner`]: the lines `headcal serve` prints when it is up;
//! - [`workspace_bin`]: a binary of this workspace built fresh, for tests outside the
//!   crate that owns it;
//! - [`icub`]: where the official iCub models are, and a plain forward kinematics of a
//!   URDF that shares nothing with `headcal_core::urdf`.

#![warn(missing_docs)]

pub mod banner;
mod build;
pub mod cli;
pub mod icub;
pub mod serve;

pub use build::{workspace_bin, workspace_root};
