//! The writing thread of a WebSocket connection: it waits on the outbox (so it wakes the
//! moment the robot thread queues a message), encodes what comes through the connection's
//! one `WebSocket` ([`Conn`], which [`super::connection`] makes), the same encoder the reading thread's replies
//! go through, and writes the result to the socket outside the WebSocket's lock.
//! tungstenite refuses data after a close frame, so nothing follows one.

use super::hub::Outgoing;
use super::transport::Wire;
use std::io::Write;
use std::net::{Shutdown, TcpStream};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use tungstenite::protocol::CloseFrame;
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::{Message, WebSocket};

/// Messages encoded under one lock before one write, when many are queued.
const BATCH: usize = 64;
/// After the robot thread's close frame, how long the peer has to answer before the
/// socket is cut.
const CLOSE_LINGER: Duration = Duration::from_secs(1);

/// What both threads of a WebSocket connection share.
pub struct Conn {
    ws: Mutex<WebSocket<Wire>>,
    /// The socket's writing side, held while writing.
    out: Mutex<TcpStream>,
}

/// The connection both threads use.
pub type SharedWs = Arc<Conn>;

impl Conn {
    /// The connection over `ws`, whose bytes go out on `out` (the same socket).
    pub fn new(ws: WebSocket<Wire>, out: TcpStream) -> Self {
        Conn {
            ws: Mutex::new(ws),
            out: Mutex::new(out),
        }
    }

    /// Locks the WebSocket; a thread that panicked holding it leaves it usable (the worst
    /// is a half-written frame, and the connection then fails on the peer's side).
    pub fn lock(&self) -> MutexGuard<'_, WebSocket<Wire>> {
        self.ws.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Writes everything the WebSocket has queued for the socket, in order, holding the
    /// WebSocket's lock only to take the bytes (a write blocks at most
    /// [`super::transport::WRITE_TIMEOUT`] on a peer that does not read).
    pub fn write_out(&self) -> std::io::Result<()> {
        let mut sock = self.out.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            let bytes = self.lock().get_mut().take_output();
            if bytes.is_empty() {
                return Ok(());
            }
            sock.write_all(&bytes)?;
        }
    }

    /// Cuts the connection (both directions): the reading thread wakes and ends.
    pub fn cut(&self) {
        let _ = self.lock().get_ref().socket().shutdown(Shutdown::Both);
    }
}

/// Writes the outbox until every sender is gone or a write fails.
pub fn run(conn: SharedWs, outbox: Receiver<Outgoing>) {
    while let Ok(first) = outbox.recv() {
        let mut closed = false;
        {
            let mut w = conn.lock();
            let (mut item, mut n) = (Some(first), 0);
            while let Some(it) = item.take() {
                // Errors here are tungstenite refusing to send after a close frame: the
                // message is dropped, as it must be. Writing itself only queues bytes.
                let _ = match it {
                    Outgoing::Text(t) => w.write(Message::text(&*t)),
                    Outgoing::Close(why) => {
                        closed = true;
                        let reason = &why[..why.len().min(120)];
                        w.close(Some(CloseFrame {
                            code: CloseCode::Away,
                            reason: reason.into(),
                        }))
                    }
                    Outgoing::Flush => Ok(()),
                };
                n += 1;
                if n < BATCH {
                    item = outbox.try_recv().ok();
                }
            }
            let _ = w.flush();
        }
        if conn.write_out().is_err() {
            // The peer is gone or stuck: wake the reading thread so that the session ends.
            conn.cut();
            return;
        }
        if closed {
            return linger(&conn, &outbox);
        }
    }
}

/// After our close frame: writes what the reading thread still queues (nothing but TLS's
/// words, after a close frame), and cuts the socket if the session has not ended by itself
/// (the peer answered) in time.
fn linger(conn: &SharedWs, outbox: &Receiver<Outgoing>) {
    let deadline = Instant::now() + CLOSE_LINGER;
    loop {
        match outbox.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
            Ok(_) => {
                let _ = conn.write_out();
            }
            Err(RecvTimeoutError::Disconnected) => return,
            Err(RecvTimeoutError::Timeout) => return conn.cut(),
        }
    }
}
