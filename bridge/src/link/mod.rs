//! Robot links: one trait over the IMU and the neck motors, with a simulated backend and real
//! robots behind it. A link is polled from one robot thread; it never blocks for long.

use headcal_core::protocol::RobotDescription;
use headcal_core::{Joints, Observation};

/// A link failure. Each says what happened on the robot side. `Disconnected` and `Timeout`
/// messages say it whole (the bridge reports them as "robot link lost: ...", so they carry
/// no prefix of their own).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinkError {
    /// The robot (or a port of it) is gone: connection refused, reset or closed.
    #[error("{0}")]
    Disconnected(String),
    /// The robot did not answer, or did not finish a move, in time.
    #[error("{0}")]
    Timeout(String),
    /// The robot refused a command (fault, wrong control mode, out of range).
    #[error("robot refused the command: {0}")]
    Refused(String),
    /// The robot sent something this link does not understand.
    #[error("robot protocol error: {0}")]
    Protocol(String),
}

/// The IMU and the three neck motors of one robot.
///
/// Joint values are encoder displacements in radians, in chain order (tilt, swing, pan),
/// whatever the robot's own units and joint numbering.
pub trait HeadLink: Send {
    /// What the robot is: chain, limits, speed limits, IMU kind and rate.
    fn description(&self) -> RobotDescription;
    /// Advances the link to `now` (seconds on the bridge's clock): the simulator integrates
    /// its trajectories and samples its IMU; a real link drains what its sockets received.
    fn poll(&mut self, now: f64) -> Result<(), LinkError>;
    /// IMU samples received since the last call, oldest first, each with its time and the
    /// encoders read with it.
    fn take_imu(&mut self) -> Vec<(f64, Observation)>;
    /// The latest encoder reading.
    fn encoders(&self) -> Joints;
    /// Starts a move to `target` at no more than `speed` (rad/s per joint). Returns at once.
    fn start_move(&mut self, target: Joints, speed: Joints) -> Result<(), LinkError>;
    /// Whether a move is still in progress (settling included).
    fn is_moving(&self) -> bool;
    /// Stops all motion now.
    fn stop(&mut self) -> Result<(), LinkError>;
}

pub mod sim;
pub mod yarp;
