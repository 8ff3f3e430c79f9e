//! The robot thread: the thin shell around the sans-IO [`Hub`] (crate `headcal-hub`), which
//! holds every robot rule (the lease, limits, busy, the watchdog, the IMU's health, the
//! zero, what is recorded). This shell owns what the hub does not: the wall clock, the
//! connections' outboxes and sockets, the recording's file, and the robot link's I/O, on
//! a thread of its own (the link's calls may block for seconds on a frozen board: STOP's
//! answer, pings and the watchdog do not wait for them).
//! Connections send it [`ToHub`] messages; it answers through each client's bounded outbox.
//! It ticks every few milliseconds to poll the link, and at the hub's deadlines.

mod clock;
mod link_thread;
mod shell;

use headcal_core::protocol::SessionLimits;
use std::net::TcpStream;
use std::path::PathBuf;
use std::sync::Arc;

pub use shell::{Parting, run};

/// What a connection tells the robot thread.
pub enum ToHub {
    /// A hello was accepted: the client joins, as controller if it asked (token checked) and
    /// control is free.
    Join {
        session: u64,
        client: String,
        want_control: bool,
        out: Outbox,
        /// The connection's socket, to cut it when the client must be dropped.
        socket: TcpStream,
    },
    /// A parsed message after the hello.
    Message {
        session: u64,
        message: headcal_core::protocol::ClientMessage,
    },
    /// A message arrived (feeds the watchdog and the lease, valid or not).
    Heard { session: u64 },
    /// A ping or pong arrived (feeds the lease only).
    Alive { session: u64 },
    /// The link's thread answered a command: its events, at robot time `at`.
    Link {
        at: f64,
        /// The command was a poll.
        poll: bool,
        events: Vec<headcal_hub::LinkEvent>,
    },
    /// The connection ended.
    Leave { session: u64 },
    /// Stop the head and end (Ctrl-C).
    Shutdown,
}

/// What the robot thread sends a connection.
pub enum Outgoing {
    /// A serialised [`headcal_core::protocol::ServerMessage`] (shared between the clients
    /// of a broadcast).
    Text(Arc<str>),
    /// Close the connection with this reason.
    Close(&'static str),
}

/// A connection's bounded outbox, as the robot thread sees it: it only ever `try_send`s
/// (a full outbox is a slow client, never a wait); the connection's writing task reads it.
pub type Outbox = tokio::sync::mpsc::Sender<Outgoing>;

/// The robot thread's settings.
#[derive(Clone, Debug)]
pub struct HubOptions {
    pub data_dir: Option<PathBuf>,
    pub time_scale: f64,
    pub allow_faults: bool,
    pub limits: SessionLimits,
    /// The IMU preset announced in the hello.
    pub imu_preset: Option<headcal_core::presets::ImuPreset>,
}
