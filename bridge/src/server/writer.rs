//! The writing thread of a WebSocket connection: it waits on the outbox (so it wakes the
//! moment the robot thread queues a message), encodes what comes through the connection's
//! one `WebSocket` ([`super::connection`]), the same encoder the reading thread's replies
//! go through, and writes the result to the socket outside the WebSocket's lock.
//! tungstenite refuses data after a close frame, so nothing follows one.

use super::connection::SharedWs;
use super::hub::Outgoing;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};
use tungstenite::Message;
use tungstenite::protocol::CloseFrame;
use tungstenite::protocol::frame::coding::CloseCode;

/// Messages encoded under one lock before one write, when many are queued.
const BATCH: usize = 64;
/// After the robot thread's close frame, how long the peer has to answer before the
/// socket is cut.
const CLOSE_LINGER: Duration = Duration::from_secs(1);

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
