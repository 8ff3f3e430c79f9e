//! The iCub over YARP: the head IMU and the neck motors, with the wire protocol in pure
//! Rust (no YARP installed), for both YARP generations in the field (3.x and 4.x).
//!
//! Every connection uses YARP's binary `tcp` carrier, never the text carrier: over text,
//! thrift RPC services hang and a text-mode reader on a streaming port crashes the robot's
//! writing process (observed on YARP 3.12 and 4.0). See `docs/yarp.md` for the ports and
//! calls used and how to point the bridge at a robot.
//!
//! Layers, bottom up:
//! - [`bottle`]: Bottle encode/decode, per [`bottle::Generation`];
//! - [`carrier`]: the binary carrier's handshake, messages and acks (both sides);
//! - [`name`]: the name server's query;
//! - [`rpc`], [`board`] ([`board_v3`] vocab RPC, [`board_v4`] thrift RPC): the control
//!   board;
//! - [`stream`], [`imu`]: streaming ports and the IMU's message layouts;
//! - [`image`]: camera images (`ImageOf<PixelRgb>`) as YARP lays them out;
//! - [`motion`]: when a move is over (the board's flag or the encoders settling), sans-IO;
//! - [`link`]: [`YarpLink`], the robot link, with its safety rules (the bridge drives it
//!   as one of its robot links);
//! - [`peer`]: a YARP robot in-process (name server, control board of either generation,
//!   IMU that follows the head's pose): the test harness, and the `yarp-peer` binary.

#![warn(missing_docs)]

pub mod board;
pub mod board_v3;
pub mod board_v4;
pub mod bottle;
pub mod carrier;
pub mod config;
pub mod error;
pub mod eyes;
pub mod eyes_drive;
pub mod image;
pub mod imu;
pub mod link;
pub mod motion;
pub mod name;
pub mod notice;
pub mod peer;
pub mod rpc;
pub mod session;
pub mod stream;

pub use config::{ConfigError, HeadSpec, YarpConfig};
pub use error::{LinkError, YarpError};
pub use link::YarpLink;

#[cfg(test)]
mod tests;
