//! The writing thread of a WebSocket connection: it waits on the outbox (so it wakes the
//! moment the robot thread queues a message) and sends what comes through the connection's
//! one `WebSocket` ([`super::connection`]), the same encoder the reading thread's replies go
//! through. tungstenite refuses data after a close frame, so nothing follows one.

use super::connection::{SharedWs, lock};
use super::hub::Outgoing;
use std::net::Shutdown;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};
use tungstenite::Message;
use tungstenite::protocol::CloseFrame;
use tungstenite::protocol::frame::coding::CloseCode;

/// Messages written under one lock before one flush, when many are queued.
const BATCH: usize = 64;
/// After the robot thread's close frame, how long the peer has to answer before the
/// socket is cut.
const CLOSE_LINGER: Duration = Duration::from_secs(1);

/// Writes the outbox until every sender is gone or a write fails.
pub fn run(ws: SharedWs, outbox: Receiver<Outgoing>) {
    while let Ok(first) = outbox.recv() {
        let mut w = lock(&ws);
        let (mut item, mut n, mut closed) = (Some(first), 0, false);
        let mut failed = false;
        while let Some(it) = item.take() {
            let r = match it {
                Outgoing::Text(t) => w.write(Message::text(&*t)),
                Outgoing::Close(why) => {
                    closed = true;
                    let reason = &why[..why.len().min(120)];
                    w.close(Some(CloseFrame {
                        code: CloseCode::Away,
                        reason: reason.into(),
                    }))
                }
            };
            failed |= matches!(r, Err(tungstenite::Error::Io(_)));
            n += 1;
            if n < BATCH && !failed {
                item = outbox.try_recv().ok();
            }
        }
        if failed || matches!(w.flush(), Err(tungstenite::Error::Io(_))) {
            // The peer is gone or stuck: wake the reading thread so that the session ends.
            let _ = w.get_ref().socket().shutdown(Shutdown::Both);
            return;
        }
        drop(w);
        if closed {
            return linger(&ws, &outbox);
        }
    }
}

/// After our close frame: drops what still comes, and cuts the socket if the session has
/// not ended by itself (the peer answered) in time.
fn linger(ws: &SharedWs, outbox: &Receiver<Outgoing>) {
    let deadline = Instant::now() + CLOSE_LINGER;
    loop {
        match outbox.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
            Ok(_) => {}
            Err(RecvTimeoutError::Disconnected) => return,
            Err(RecvTimeoutError::Timeout) => {
                let _ = lock(ws).get_ref().socket().shutdown(Shutdown::Both);
                return;
            }
        }
    }
}
