//! The whole head: the eyes' zero from what the cameras see while the calibrated neck moves
//! (issue 21).
//!
//! - [`chain`]: the iCub's eye chain from icub-main's iKin `iCubEye`, with the joints' axes
//!   for analytic derivatives.
//! - [`camera`]: pinhole intrinsics with the iCub's distortion, projection and its Jacobian.
//! - [`ini`]: the robot's `icubEyes.ini` (intrinsics and the calibration board).
//! - [`image`]: grey images and their filters.
//! - [`render`]: a CPU rasteriser of the board seen by a camera (the simulation's images).
//! - [`detect`]: the board's corners found in a grey image, refined to sub-pixel.
//! - [`model`]: where each corner falls as a function of the unknowns, with derivatives.
//! - [`estimate`]: the maximum-likelihood fit, its bound and what the data cannot separate.
//! - [`procedure`]: the calibration's steps on a robot (sans-IO: move, settle, grab).
//! - [`sim`]: simulated views of a static board.
//! - [`design`]: the poses that shrink the offsets' bound most, and their robot time.
//! - [`experiment`]: the accuracy experiment (`headcal experiment eyes`).
//! - [`end_to_end`]: the same from rendered images through the detector
//!   (`headcal experiment eyes --end-to-end`).
//!
//! Conventions: the root frame and the camera frame are iKin's (the camera's z is its
//! optical axis); the head's angles are the robot's `head` part's joints 0-5 (neck pitch,
//! roll, yaw, eyes tilt, version, vergence), in radians. Offsets follow the crate's rule:
//! true angle = encoder + offset.

pub mod camera;
pub mod chain;
pub mod design;
pub mod detect;
pub mod end_to_end;
pub mod estimate;
pub mod experiment;
pub mod image;
pub mod ini;
pub mod model;
pub mod procedure;
pub mod render;
pub mod sim;
mod start;

pub use camera::Intrinsics;
pub use chain::{Eye, EyeChain, HeadAngles, HeadVersion, Pose};
pub use ini::{BoardSpec, EyesConfig, IniError, parse_eyes_ini};
