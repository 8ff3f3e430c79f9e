//! headcal's native side: the robot bridge (`headcal serve`: the console's files and the
//! WebSocket protocol on one port, driving a robot link) and the command-line jobs
//! (`calibrate`, `experiment`, `model`, `replay`, `bench`, `export`). The `headcal` binary
//! is [`Cli::parse`](clap::Parser::parse) then [`run`].
//!
//! The robot links: the simulated head (the core's timed head) and the iCub over YARP
//! ([`headcal_yarp`]); the robot's rules are the hub's ([`headcal_hub`]).

#![warn(missing_docs)]

mod cli;
mod client;
mod client_stream;
mod link;
mod replay;
mod robot;
mod server;

pub use cli::{Cli, run};
