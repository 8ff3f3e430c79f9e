//! Reading a streaming output port (`state:o`, `measures:o`, `/inertial`, the cameras) over the binary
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
use super::image::{self, Image};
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

/// Camera images kept while the link is not draining: a frame is 230 kB at 320 x 240, and
/// only the newest matters.
pub const IMAGE_QUEUE: usize = 4;

/// Decodes one data message's body (after the port command), or says why it cannot.
pub type Decoder<T> = fn(&[u8], Generation) -> Result<T, String>;

/// What the reader thread hands over: the newest messages (at most `keep`), then how it
/// ended.
struct Inbox<T> {
    events: VecDeque<StreamEvent<T>>,
    keep: usize,
    /// Messages dropped (the oldest) because the link did not drain.
    dropped: u64,
    /// The thread has ended (it said why, unless asked to stop).
    ended: bool,
}

type Shared<T> = Arc<Mutex<Inbox<T>>>;

fn lock<T>(inbox: &Mutex<Inbox<T>>) -> std::sync::MutexGuard<'_, Inbox<T>> {
    inbox.lock().unwrap_or_else(|p| p.into_inner())
}

/// Ends the reader thread's inbox, whatever way the thread leaves (a panic included).
struct EndGuard<T>(Shared<T>);

impl<T> Drop for EndGuard<T> {
    fn drop(&mut self) {
        lock(&self.0).ended = true;
    }
}

/// What the reader thread saw: messages decoded as `T` (a Bottle's items by default).
#[derive(Debug)]
pub enum StreamEvent<T = Vec<Value>> {
    /// One message, decoded, with when it arrived.
    Data {
        /// When it arrived (this process's clock).
        at: Instant,
        /// The message: the Bottle's items, or an [`Image`].
        items: T,
    },
    /// The stream ended: the port vanished, fell silent, or sent garbage. Nothing follows.
    Failed(YarpError),
}

/// A streaming port read on its own thread: what it received, drained by the link's poll
/// (each message with when it arrived).
pub struct StreamReader<T = Vec<Value>> {
    inbox: Shared<T>,
    stop: Arc<AtomicBool>,
    socket: Option<TcpStream>,
    thread: Option<JoinHandle<()>>,
    what: String,
}

impl StreamReader {
    /// Connects to the Bottle port at `contact` and starts reading, keeping the newest
    /// [`QUEUE`] messages. Fails at once if the port is not there; a port that stays silent
    /// longer than `silence` ends the stream.
    pub fn open(
        contact: &Contact,
        own_name: &str,
        generation: Generation,
        connect_timeout: Duration,
        silence: Duration,
    ) -> Result<StreamReader, YarpError> {
        let decode: Decoder<Vec<Value>> = |b, g| bottle::decode(b, g).map_err(|e| e.to_string());
        Self::open_with(
            contact,
            own_name,
            generation,
            connect_timeout,
            silence,
            decode,
            QUEUE,
        )
    }
}

impl StreamReader<Image> {
    /// Connects to a camera's port (`/icub/cam/left`) and starts reading its images,
    /// keeping the newest [`IMAGE_QUEUE`].
    pub fn open_camera(
        contact: &Contact,
        own_name: &str,
        generation: Generation,
        connect_timeout: Duration,
        silence: Duration,
    ) -> Result<StreamReader<Image>, YarpError> {
        let decode: Decoder<Image> = |b, g| image::decode(b, g).map_err(|e| e.to_string());
        Self::open_with(
            contact,
            own_name,
            generation,
            connect_timeout,
            silence,
            decode,
            IMAGE_QUEUE,
        )
    }
}

impl<T: Send + 'static> StreamReader<T> {
    /// Connects to the port at `contact` and starts reading messages decoded by `decode`,
    /// keeping the newest `keep`.
    pub fn open_with(
        contact: &Contact,
        own_name: &str,
        generation: Generation,
        connect_timeout: Duration,
        silence: Duration,
        decode: Decoder<T>,
        keep: usize,
    ) -> Result<StreamReader<T>, YarpError> {
        let addr = contact.socket_addr()?;
        let mut conn = Connection::connect(addr, &contact.name, own_name, connect_timeout)?;
        conn.send_message(&[&CMD_REVERSE], connect_timeout)?;
        conn.read_ack(Instant::now() + connect_timeout)?;
        let socket = conn.try_clone_stream();
        let inbox: Shared<T> = Arc::new(Mutex::new(Inbox {
            events: VecDeque::new(),
            keep: keep.max(1),
            dropped: 0,
            ended: false,
        }));
        let stop = Arc::new(AtomicBool::new(false));
        let (stop2, inbox2) = (Arc::clone(&stop), Arc::clone(&inbox));
        let thread = std::thread::Builder::new()
            .name(format!("yarp-read {}", contact.name))
            .spawn(move || {
                let guard = EndGuard(inbox2);
                read_loop(conn, generation, decode, silence, &guard.0, &stop2);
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

    /// What was received since the last call (at most the newest messages it keeps),
    /// oldest first.
    pub fn drain(&self) -> Vec<StreamEvent<T>> {
        let mut inbox = lock(&self.inbox);
        let mut out: Vec<StreamEvent<T>> = inbox.events.drain(..).collect();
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
fn push<T>(inbox: &Mutex<Inbox<T>>, event: StreamEvent<T>) {
    let mut inbox = lock(inbox);
    if inbox.events.len() >= inbox.keep {
        inbox.events.pop_front();
        inbox.dropped += 1;
    }
    inbox.events.push_back(event);
}

impl<T> Drop for StreamReader<T> {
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

fn read_loop<T>(
    mut conn: Connection,
    generation: Generation,
    decode: Decoder<T>,
    silence: Duration,
    inbox: &Mutex<Inbox<T>>,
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
        match decode(body, generation) {
            Ok(items) => push(inbox, StreamEvent::Data { at, items }),
            Err(e) => return fail(YarpError::protocol(&what, e)),
        }
    }
}
