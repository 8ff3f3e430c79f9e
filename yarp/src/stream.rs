//! Reading a streaming output port (`state:o`, `measures:o`, `/inertial`) over the binary
//! carrier: connect with acks, send the `~r` port command (the port turns the connection
//! around and writes its output to us, `PortCoreInputUnit.cpp`, case `'r'`), then read
//! each message and acknowledge it. A reader thread does the blocking reads; the link
//! drains what it received without blocking.
//!
//! Never the text carrier: a text-mode reader on these ports crashes the robot's writing
//! process (issue 5, observed on YARP 3.12 and 4.0).

use super::bottle::{self, Generation, Value};
use super::carrier::{CMD_REVERSE, Connection, split_command};
use super::error::YarpError;
use super::name::Contact;
use std::collections::VecDeque;
use std::net::TcpStream;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Messages kept while the link is not draining (10 s at 100 Hz). A stream keeps its
/// newest messages: beyond this the oldest are dropped, so a link that drains late reads
/// the head as it is, not as it was (issue 18: the next calibration started from the
/// samples of 10 s before).
pub const QUEUE: usize = 1000;

/// What the reader thread hands over: the newest [`QUEUE`] messages, then how it ended.
#[derive(Default)]
struct Inbox {
    events: VecDeque<StreamEvent>,
    /// Messages dropped (the oldest) because the link did not drain.
    dropped: u64,
    /// The thread has ended (it said why, unless asked to stop).
    ended: bool,
}

type Shared = Arc<Mutex<Inbox>>;

fn lock(inbox: &Mutex<Inbox>) -> std::sync::MutexGuard<'_, Inbox> {
    inbox.lock().unwrap_or_else(|p| p.into_inner())
}

/// Ends the reader thread's inbox, whatever way the thread leaves (a panic included).
struct EndGuard(Shared);

impl Drop for EndGuard {
    fn drop(&mut self) {
        lock(&self.0).ended = true;
    }
}

/// What the reader thread saw.
#[derive(Debug)]
pub enum StreamEvent {
    /// One message, decoded, with when it arrived.
    Data {
        /// When it arrived (this process's clock).
        at: Instant,
        /// The Bottle's items.
        items: Vec<Value>,
    },
    /// The stream ended: the port vanished, fell silent, or sent garbage. Nothing follows.
    Failed(YarpError),
}

/// A streaming port read on its own thread: what it received, drained by the link's poll
/// (each message with when it arrived).
pub struct StreamReader {
    inbox: Shared,
    stop: Arc<AtomicBool>,
    socket: Option<TcpStream>,
    thread: Option<JoinHandle<()>>,
    what: String,
}

impl StreamReader {
    /// Connects to the port at `contact` and starts reading. Fails at once if the port is
    /// not there; a port that stays silent longer than `silence` ends the stream.
    pub fn open(
        contact: &Contact,
        own_name: &str,
        generation: Generation,
        connect_timeout: Duration,
        silence: Duration,
    ) -> Result<StreamReader, YarpError> {
        let addr = contact.socket_addr()?;
        let mut conn = Connection::connect(addr, &contact.name, own_name, connect_timeout)?;
        conn.send_message(&[&CMD_REVERSE], connect_timeout)?;
        conn.read_ack(Instant::now() + connect_timeout)?;
        let socket = conn.try_clone_stream();
        let inbox = Shared::default();
        let stop = Arc::new(AtomicBool::new(false));
        let (stop2, inbox2) = (Arc::clone(&stop), Arc::clone(&inbox));
        let thread = std::thread::Builder::new()
            .name(format!("yarp-read {}", contact.name))
            .spawn(move || {
                let guard = EndGuard(inbox2);
                read_loop(conn, generation, silence, &guard.0, &stop2);
            })
            .map_err(|e| YarpError::Unreachable {
                what: contact.name.clone(),
                reason: format!("cannot start a reader thread: {e}"),
            })?;
        Ok(StreamReader {
            inbox,
            stop,
            socket,
            thread: Some(thread),
            what: contact.name.clone(),
        })
    }

    /// The port's name, for messages.
    pub fn what(&self) -> &str {
        &self.what
    }

    /// What was received since the last call (at most the newest [`QUEUE`] messages),
    /// oldest first.
    pub fn drain(&self) -> Vec<StreamEvent> {
        let mut inbox = lock(&self.inbox);
        let mut out: Vec<StreamEvent> = inbox.events.drain(..).collect();
        let failed = out.iter().any(|e| matches!(e, StreamEvent::Failed(_)));
        if inbox.ended && !failed {
            // The thread ended without saying why (it always says; belt and braces).
            out.push(StreamEvent::Failed(YarpError::Closed(self.what.clone())));
        }
        out
    }

    /// How many messages were dropped, the oldest first, because they were not drained.
    pub fn dropped(&self) -> u64 {
        lock(&self.inbox).dropped
    }
}

/// Queues `event`, dropping the oldest message if the inbox is full (a failure is never
/// dropped: nothing follows it).
fn push(inbox: &Mutex<Inbox>, event: StreamEvent) {
    let mut inbox = lock(inbox);
    if inbox.events.len() >= QUEUE {
        inbox.events.pop_front();
        inbox.dropped += 1;
    }
    inbox.events.push_back(event);
}

impl Drop for StreamReader {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(s) = &self.socket {
            let _ = s.shutdown(std::net::Shutdown::Both);
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn read_loop(
    mut conn: Connection,
    generation: Generation,
    silence: Duration,
    inbox: &Mutex<Inbox>,
    stop: &AtomicBool,
) {
    let what = conn.what().to_string();
    let fail = |e: YarpError| push(inbox, StreamEvent::Failed(e));
    while !stop.load(Ordering::SeqCst) {
        let payload = match conn.read_message(Instant::now() + silence) {
            Ok(p) => p,
            Err(e) => {
                if !stop.load(Ordering::SeqCst) {
                    fail(e);
                }
                return;
            }
        };
        let at = Instant::now();
        if let Err(e) = conn.send_ack(silence) {
            fail(e);
            return;
        }
        let (cmd, body) = match split_command(&payload) {
            Ok(x) => x,
            Err(e) => return fail(YarpError::protocol(&what, e)),
        };
        if cmd.key != b'd' && cmd.key != b'D' {
            continue; // not data (an administrative command): nothing for us
        }
        match bottle::decode(body, generation) {
            Ok(items) => push(inbox, StreamEvent::Data { at, items }),
            Err(e) => return fail(YarpError::protocol(&what, e)),
        }
    }
}
