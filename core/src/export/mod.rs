//! What leaves headcal for a robot's own configuration: text in, text out, no I/O, so the
//! command line and the console (wasm) share it.
//!
//! - [`icub_calib`]: the iCub's calibrator file (`calibrators/head-calib.xml`), whose
//!   `calibrationDelta` moves each joint's zero; patched in place, every other byte kept.
//! - [`can_zeros`]: a CAN iCub's board `Zeros` (in the mechanicals file its motor control
//!   includes), the zero on heads whose calibrator does not apply `calibrationDelta`.
//! - [`eye_deltas`]: the eyes' offsets as joints 3-5's `calibrationDelta`, through the
//!   eye motors' coupling (`matrixM2J`) where the delta acts at the motors.
//! - [`unified_diff`]: what changed, as `diff -u` prints it, for a person to check first.

pub mod can_zeros;
mod diff;
pub mod eye_deltas;
pub mod icub_calib;
mod number;
mod rewrite;
mod xml_scan;

pub use can_zeros::{CanZerosError, ZerosPatch, patch_zeros};
pub use diff::{CONTEXT, unified_diff};
pub use icub_calib::{CalibPatch, CalibWarning, IcubCalibError, NeckJoints};
