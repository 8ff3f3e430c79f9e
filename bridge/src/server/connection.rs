//! One accepted TCP connection, to its end: TLS (when the bridge has a certificate), the
//! request head within its deadline, a static file or the WebSocket upgrade, then the
//! WebSocket phase's reading loop.
//!
//! A WebSocket connection has two threads and one `tungstenite::WebSocket` between them,
//! behind a lock ([`Conn`]): this thread reads the socket (blocked in `read`, so it wakes
//! the moment bytes arrive), feeds the bytes in and handles the frames
//! ([`super::session`]); the writer thread ([`super::writer`]) waits on the outbox and sends
//! the robot thread's messages through the same WebSocket. So every frame on the wire,
//! replies and broadcasts, pongs and close frames, comes from one encoder, and nothing
//! follows a close frame. Only the writer thread writes to the socket (and this one, once
//! the session is over), never under the WebSocket's lock: a peer that does not read holds
//! up its own output, never the reading of its next message (a `stop`).

use super::Shared;
use super::admission::Slot;
use super::http::{self, HeadError};
use super::hub::{Outgoing, ToHub};
use super::session::{Closing, Session};
use super::tls;
use super::transport::{HttpStream, TimedSocket};
use super::writer::{self, Conn, SharedWs};
use headcal_core::protocol::HARD_MAX_MESSAGE_BYTES;
use std::borrow::Cow;
use std::io::{ErrorKind, Read};
use std::net::TcpStream;
use std::sync::Arc;
use std::sync::mpsc::{self, Sender, SyncSender};
use std::time::{Duration, Instant};
use tungstenite::WebSocket;
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::protocol::{CloseFrame, Role as WsRole, WebSocketConfig};

/// Messages queued for one client before it counts as too slow.
pub const OUTBOX_CAPACITY: usize = 4096;
/// After our close frame, how long the peer has to answer it before the socket is cut.
const CLOSE_LINGER: Duration = Duration::from_millis(500);

/// Serves connection `id`, accepted at `accepted`, to its end.
pub fn serve(id: u64, sock: TcpStream, accepted: Instant, shared: &Shared, hub: Sender<ToHub>) {
    let _ = sock.set_nodelay(true);
    let timed = TimedSocket::new(sock, accepted + shared.deadlines.head);
    let mut stream = match &shared.tls {
        None => HttpStream::Plain(timed),
        Some(config) => match tls::accept(timed, config) {
            Ok(s) => s,
            Err(tls::AcceptError::NotTls(timed)) => {
                let mut plain = HttpStream::Plain(timed);
                http::respond_error(
                    &mut plain,
                    400,
                    "this bridge speaks HTTPS on this port: open https://… (and wss://… for the WebSocket)",
                );
                return http::drain_and_close(&mut plain);
            }
            Err(tls::AcceptError::Gone) => return,
        },
    };
    let req = match http::read_head(&mut stream) {
        Ok(r) => r,
        Err(HeadError::Gone) if evicted(shared, id) => {
            return http::respond_error(
                &mut stream,
                503,
                "the bridge has too many connections that have not sent their request; this one waited longest",
            );
        }
        Err(HeadError::Gone) => return,
        Err(HeadError::TimedOut) => {
            http::respond_error(
                &mut stream,
                408,
                &format!(
                    "the request head did not come within {:?}",
                    shared.deadlines.head
                ),
            );
            return stream.shutdown_write();
        }
        Err(HeadError::Bad(status, text)) => {
            http::respond_error(&mut stream, status, text);
            return http::drain_and_close(&mut stream);
        }
    };
    if !req.is_upgrade() {
        http::serve_static(&mut stream, &shared.options.web_dir, &req);
        return stream.shutdown_write();
    }
    if req.path != "/ws" {
        return http::respond_error(&mut stream, 404, "the WebSocket endpoint is /ws");
    }
    if !http::origin_allowed(&req, &shared.allowed_origins) {
        return http::respond_error(
            &mut stream,
            403,
            "this Origin may not open the bridge's WebSocket (see --allow-origin)",
        );
    }
    let answer = match http::upgrade_response(&req) {
        Ok(a) => a,
        Err((status, text)) => return http::respond_error(&mut stream, status, text),
    };
    if std::io::Write::write_all(&mut stream, answer.as_bytes()).is_err()
        || std::io::Write::flush(&mut stream).is_err()
    {
        return;
    }
    let upgraded = Instant::now();
    let (Ok(reader), Ok(kill), Ok(out)) = (
        stream.socket().try_clone(),
        stream.socket().try_clone(),
        stream.socket().try_clone(),
    ) else {
        return;
    };
    let Ok(wire) = stream.into_wire(req.rest) else {
        return;
    };
    let config = WebSocketConfig::default()
        .max_message_size(Some(HARD_MAX_MESSAGE_BYTES))
        .max_frame_size(Some(HARD_MAX_MESSAGE_BYTES));
    let conn: SharedWs = Arc::new(Conn::new(
        WebSocket::from_raw_socket(wire, WsRole::Server, Some(config)),
        out,
    ));
    let (out_tx, out_rx) = mpsc::sync_channel(OUTBOX_CAPACITY);
    let writer_conn = conn.clone();
    let spawned = std::thread::Builder::new()
        .name("conn-write".into())
        .spawn(move || writer::run(writer_conn, out_rx));
    if spawned.is_err() {
        return;
    }
    let wake = out_tx.clone();
    let mut session = Session::new(id, shared, hub, out_tx, kill, upgraded);
    read_loop(&mut session, reader, &conn, &wake, shared, id);
    session.leave();
    drop(wake);
    // The last words (a close frame, TLS's close_notify) go out before the FIN.
    conn.lock().get_mut().close_tls();
    let _ = conn.write_out();
    conn.cut();
}

/// Has the writer thread send what the reading thread queued (its replies, pongs, a close
/// frame). A full outbox needs no wake-up: the writer is busy and writes all there is.
fn wake_writer(conn: &Conn, wake: &SyncSender<Outgoing>) {
    if conn.lock().get_ref().has_output() {
        let _ = wake.try_send(Outgoing::Flush);
    }
}

fn evicted(shared: &Shared, id: u64) -> bool {
    shared.door().admission.slot(id) == Some(Slot::Evicted)
}

/// Reads the socket and hands what comes to the session until the connection ends.
fn read_loop(
    session: &mut Session,
    mut reader: TcpStream,
    conn: &Conn,
    wake: &SyncSender<Outgoing>,
    shared: &Shared,
    id: u64,
) {
    let mut buf = vec![0u8; 16 * 1024];
    // The peer may have sent frames with its request head.
    let mut outcome = session.process(&mut conn.lock());
    let mut linger_until: Option<Instant> = None;
    loop {
        wake_writer(conn, wake);
        match outcome {
            Closing::Open => {}
            Closing::Done => return,
            Closing::Close(code, why) => {
                let mut w = conn.lock();
                let _ = w.close(Some(CloseFrame {
                    code,
                    reason: why.as_ref().into(),
                }));
                let _ = w.flush();
                drop(w);
                wake_writer(conn, wake);
                linger_until.get_or_insert(Instant::now() + CLOSE_LINGER);
            }
        }
        let deadline = match (linger_until, session.deadline()) {
            (Some(l), _) => Some(l),
            (None, Some((d, _))) => Some(d),
            (None, None) => None,
        };
        let timeout = deadline.map(|d| d.saturating_duration_since(Instant::now()));
        if timeout == Some(Duration::ZERO) {
            if linger_until.is_some() {
                return;
            }
            let why = session
                .deadline()
                .map_or(Cow::Borrowed("timed out"), |(_, w)| w);
            outcome = Closing::Close(CloseCode::Policy, why);
            continue;
        }
        if reader.set_read_timeout(timeout).is_err() {
            return;
        }
        outcome = match reader.read(&mut buf) {
            Ok(0) => {
                if linger_until.is_none() && evicted(shared, id) {
                    // Our socket's reading side was shut to wake us: say why, then go.
                    Closing::Close(
                        CloseCode::Again,
                        "the bridge has too many connections waiting for a hello; this one waited longest"
                            .into(),
                    )
                } else {
                    let mut w = conn.lock();
                    w.get_mut().end();
                    match session.process(&mut w) {
                        Closing::Open => Closing::Done,
                        other => other,
                    }
                }
            }
            Ok(n) => {
                let mut w = conn.lock();
                match w.get_mut().feed(&buf[..n]) {
                    Ok(()) => session.process(&mut w),
                    Err(_) => Closing::Done,
                }
            }
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                Closing::Open
            }
            Err(_) => Closing::Done,
        };
        if linger_until.is_some() && matches!(outcome, Closing::Close(..)) {
            // Already closing: a second close frame must not go out.
            outcome = Closing::Open;
        }
    }
}
