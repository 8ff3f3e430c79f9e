//! The whole head: the eyes' zero from what the cameras see while the calibrated neck moves
//! (issue 21).
//!
//! - [`chain`]: the iCub's eye chain from icub-main's iKin `iCubEye`, with the joints' axes
//!   for analytic derivatives.
//!
//! Conventions: the root frame and the camera frame are iKin's (the camera's z is its
//! optical axis); the head's angles are the robot's `head` part's joints 0-5 (neck pitch,
//! roll, yaw, eyes tilt, version, vergence), in radians. Offsets follow the crate's rule:
//! true angle = encoder + offset.

pub mod chain;

pub use chain::{Eye, EyeChain, HeadAngles, HeadVersion, Pose};
