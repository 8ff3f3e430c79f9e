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
use std::sync::mpsc::SyncSender;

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
    /// Some frame arrived (feeds the watchdog, valid or not).
    Heard { session: u64 },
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
    /// Write out what the connection's own reading thread queued on its WebSocket (replies,
    /// pongs, close frames). Only the connection sends this to itself.
    Flush,
}

/// A connection's bounded outbox, as the robot thread sees it: it only ever `try_send`s
/// (a full outbox is a slow client, never a wait), whichever edge reads the other end.
pub enum Outbox {
    /// The thread-per-connection edge's writer thread reads it.
    Threads(SyncSender<Outgoing>),
    /// The tokio edge's connection task reads it.
    Tokio(tokio::sync::mpsc::Sender<Outgoing>),
}

impl Outbox {
    /// Queues `m` if there is room; `false` when the outbox is full or its reader is gone.
    pub fn try_send(&self, m: Outgoing) -> bool {
        match self {
            Outbox::Threads(tx) => tx.try_send(m).is_ok(),
            Outbox::Tokio(tx) => tx.try_send(m).is_ok(),
        }
    }
}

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
