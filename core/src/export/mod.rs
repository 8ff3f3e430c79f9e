//! What leaves headcal for a robot's own configuration: text in, text out, no I/O, so the
//! command line and the console (wasm) share it.
//!
//! - [`icub_calib`]: the iCub's calibrator file (`calibrators/head-calib.xml`), whose
//!   `calibrationDelta` moves each joint's zero; patched in place, every other byte kept.
//! - [`unified_diff`]: what changed, as `diff -u` prints it, for a person to check first.

mod diff;
pub mod icub_calib;
mod number;
mod xml_scan;

pub use diff::{CONTEXT, unified_diff};
pub use icub_calib::{CalibPatch, CalibWarning, IcubCalibError, NeckJoints};
