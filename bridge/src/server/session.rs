//! One connection: the HTTP request, then (for `/ws`) the WebSocket session. The session
//! enforces what needs no robot: the hello first, the token, frame size, message rate, and
//! JSON that parses. Valid messages go to the robot thread; its answers go into a bounded
//! outbox that the connection's writer thread ([`super::writer`]) sends out.

use super::Shared;
use super::http::{self, HeadError};
use super::hub::{Outgoing, ToHub};
use super::limits::{RateLimiter, token_matches};
use super::writer::{self, Duplex};
use headcal_core::protocol::{
    ClientMessage, ErrorCode, HARD_MAX_MESSAGE_BYTES, PROTOCOL_VERSION, Role, ServerMessage,
};
use std::io::ErrorKind;
use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Sender};
use std::time::{Duration, Instant};
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::protocol::{CloseFrame, Role as WsRole, WebSocketConfig};
use tungstenite::{Message, WebSocket};

/// Messages queued for one client before it counts as too slow.
pub const OUTBOX_CAPACITY: usize = 4096;
/// How often at most a connection tells the robot thread it heard from its client (valid
/// messages reach it anyway; this is for frames that do not).
const HEARD_EVERY: Duration = Duration::from_millis(50);
/// A connection that has not said hello by then is closed (it holds two threads).
const HELLO_TIMEOUT: Duration = Duration::from_secs(10);
/// Hellos with a wrong token before the connection is closed.
const MAX_BAD_HELLOS: u32 = 3;

/// Serves one accepted TCP connection to its end.
pub fn serve_connection(mut stream: TcpStream, shared: &Shared, hub: Sender<ToHub>) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
    let _ = stream.set_write_timeout(Some(Duration::from_secs(5)));
    let _ = stream.set_nodelay(true);
    let req = match http::read_head(&mut stream) {
        Ok(r) => r,
        Err(HeadError::Gone) => return,
        Err(HeadError::Bad(status, text)) => {
            http::respond_error(&mut stream, status, text);
            return http::drain_and_close(&mut stream);
        }
    };
    if !req.is_upgrade() {
        return http::serve_static(&mut stream, &shared.options.web_dir, &req);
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
    if std::io::Write::write_all(&mut stream, answer.as_bytes()).is_err() {
        return;
    }
    let config = WebSocketConfig::default()
        .max_message_size(Some(HARD_MAX_MESSAGE_BYTES))
        .max_frame_size(Some(HARD_MAX_MESSAGE_BYTES));
    let (Ok(write_half), Ok(kill)) = (stream.try_clone(), stream.try_clone()) else {
        return;
    };
    if stream.set_read_timeout(Some(HELLO_TIMEOUT)).is_err() {
        return;
    }
    let (out_tx, out_rx) = mpsc::sync_channel(OUTBOX_CAPACITY);
    let closing = Arc::new(AtomicBool::new(false));
    let writer_closing = closing.clone();
    let spawned = std::thread::Builder::new()
        .name("conn-write".into())
        .spawn(move || writer::run(write_half, out_rx, writer_closing));
    if spawned.is_err() {
        return;
    }
    let duplex = Duplex {
        stream,
        out: out_tx.clone(),
    };
    let ws = WebSocket::from_raw_socket(duplex, WsRole::Server, Some(config));
    let id = shared.new_session_id();
    let mut session = Session {
        id,
        shared,
        hub,
        out: Some(out_tx),
        socket: Some(kill),
        joined: false,
        bad_hellos: 0,
        limiter: RateLimiter::new(shared.options.limits.max_messages_per_s),
        closing,
        started: Instant::now(),
        last_heard_sent: Instant::now(),
    };
    session.run(ws);
}

struct Session<'a> {
    id: u64,
    shared: &'a Shared,
    hub: Sender<ToHub>,
    /// Handed to the robot thread at the hello.
    out: Option<mpsc::SyncSender<Outgoing>>,
    /// Handed to the robot thread at the hello, to cut the connection.
    socket: Option<TcpStream>,
    joined: bool,
    bad_hellos: u32,
    limiter: RateLimiter,
    /// Set by the writer once it has sent a close frame.
    closing: Arc<AtomicBool>,
    started: Instant,
    last_heard_sent: Instant,
}

/// What to do after a frame.
enum Next {
    Go,
    Close(CloseCode, &'static str),
}

impl Session<'_> {
    fn run(&mut self, mut ws: WebSocket<Duplex>) {
        let close = 'session: loop {
            let outcome = match ws.read() {
                Ok(message) => match self.on_frame(&mut ws, message) {
                    Next::Close(code, why) => Some(Some((code, why))),
                    Next::Go => None,
                },
                Err(tungstenite::Error::Io(e))
                    if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) =>
                {
                    if self.closing.load(Ordering::SeqCst) {
                        Some(None)
                    } else if !self.joined && self.started.elapsed() >= HELLO_TIMEOUT {
                        Some(Some((CloseCode::Policy, "no hello in time")))
                    } else {
                        None
                    }
                }
                Err(tungstenite::Error::Capacity(_)) => {
                    Some(Some((CloseCode::Size, "frame over the hard size limit")))
                }
                Err(_) => Some(None),
            };
            if ws.flush().is_err() {
                break 'session None;
            }
            if let Some(close) = outcome {
                break 'session close;
            }
        };
        if self.joined {
            let _ = self.hub.send(ToHub::Leave { session: self.id });
        }
        if let Some((code, why)) = close {
            let _ = ws.close(Some(CloseFrame {
                code,
                reason: why.into(),
            }));
            let _ = ws.flush();
            // Give the peer a moment to answer the close; it may already be gone.
            let _ = ws
                .get_mut()
                .stream
                .set_read_timeout(Some(Duration::from_millis(200)));
            let deadline = Instant::now() + Duration::from_millis(200);
            while Instant::now() < deadline && ws.read().is_ok() {}
        }
        let _ = ws.get_mut().stream.shutdown(std::net::Shutdown::Read);
    }

    fn reply(ws: &mut WebSocket<Duplex>, msg: &ServerMessage) {
        if let Ok(s) = serde_json::to_string(msg) {
            let _ = ws.write(Message::text(s));
        }
    }

    fn error(ws: &mut WebSocket<Duplex>, id: Option<u64>, code: ErrorCode, message: String) {
        Self::reply(ws, &ServerMessage::Error { id, code, message });
    }

    fn on_frame(&mut self, ws: &mut WebSocket<Duplex>, message: Message) -> Next {
        if !self.joined && self.started.elapsed() >= HELLO_TIMEOUT {
            return Next::Close(CloseCode::Policy, "no hello in time");
        }
        if self.joined && self.last_heard_sent.elapsed() >= HEARD_EVERY {
            // Any frame is a sign of life for the watchdog; telling the robot thread at most
            // every HEARD_EVERY keeps a flood of frames from flooding it too.
            self.last_heard_sent = Instant::now();
            let _ = self.hub.send(ToHub::Heard { session: self.id });
        }
        let text = match message {
            Message::Text(t) => t,
            Message::Binary(_) => {
                Self::error(
                    ws,
                    None,
                    ErrorCode::BadMessage,
                    "binary frames are not part of the protocol: send JSON text".into(),
                );
                return Next::Go;
            }
            Message::Close(_) => return Next::Close(CloseCode::Normal, "bye"),
            Message::Ping(_) | Message::Pong(_) | Message::Frame(_) => return Next::Go,
        };
        let limits = &self.shared.options.limits;
        // Size first (a huge frame is not even looked into), then the rate, then the JSON.
        if text.len() > limits.max_message_bytes {
            let r = parse_frame(&text, limits.max_message_bytes).err();
            if let Some(r) = r {
                Self::error(ws, r.id, r.code, r.message);
            }
            return Next::Go;
        }
        if !self.limiter.allow(Instant::now()) {
            Self::error(
                ws,
                request_id(&text),
                ErrorCode::RateLimited,
                format!(
                    "over {} messages per second: message dropped",
                    limits.max_messages_per_s
                ),
            );
            return Next::Go;
        }
        let parsed = match parse_frame(&text, limits.max_message_bytes) {
            Ok(m) => m,
            Err(r) => {
                Self::error(ws, r.id, r.code, r.message);
                return Next::Go;
            }
        };
        match parsed {
            ClientMessage::Hello {
                version,
                client,
                role,
                token,
            } => self.on_hello(ws, version, client, role, token),
            other if !self.joined => {
                Self::error(
                    ws,
                    other.id(),
                    ErrorCode::NoHello,
                    "send a hello first".into(),
                );
                Next::Go
            }
            other => {
                let _ = self.hub.send(ToHub::Message {
                    session: self.id,
                    message: other,
                });
                Next::Go
            }
        }
    }

    fn on_hello(
        &mut self,
        ws: &mut WebSocket<Duplex>,
        version: u32,
        client: String,
        role: Role,
        token: Option<String>,
    ) -> Next {
        if self.joined {
            Self::error(
                ws,
                None,
                ErrorCode::NoHello,
                "hello was already accepted".into(),
            );
            return Next::Go;
        }
        if version != PROTOCOL_VERSION {
            Self::error(
                ws,
                None,
                ErrorCode::UnsupportedVersion,
                format!("this bridge speaks protocol version {PROTOCOL_VERSION}, not {version}"),
            );
            return Next::Go;
        }
        if role == Role::Control && !token_matches(token.as_deref(), &self.shared.options.token) {
            self.bad_hellos += 1;
            Self::error(
                ws,
                None,
                ErrorCode::Unauthorized,
                "control needs the token printed by `headcal serve`".into(),
            );
            if self.bad_hellos >= MAX_BAD_HELLOS {
                return Next::Close(CloseCode::Policy, "too many bad tokens");
            }
            return Next::Go;
        }
        let (Some(out), Some(socket)) = (self.out.take(), self.socket.take()) else {
            return Next::Go;
        };
        let client: String = client.chars().take(100).collect();
        if self
            .hub
            .send(ToHub::Join {
                session: self.id,
                client,
                want_control: role == Role::Control,
                out,
                socket,
            })
            .is_err()
        {
            return Next::Close(CloseCode::Away, "the bridge is shutting down");
        }
        self.joined = true;
        // Observers may stay quiet for hours: no read timeout from now on.
        let _ = ws.get_mut().stream.set_read_timeout(None);
        Next::Go
    }
}

/// Why a text frame was not taken, as the error reply will say.
#[derive(Debug)]
struct Refusal {
    id: Option<u64>,
    code: ErrorCode,
    message: String,
}

/// A text frame as a client message, or the error to answer it with. Never panics, whatever
/// the text (the property test below feeds it arbitrary strings).
fn parse_frame(text: &str, max_bytes: usize) -> Result<ClientMessage, Refusal> {
    if text.len() > max_bytes {
        return Err(Refusal {
            id: None,
            code: ErrorCode::TooLarge,
            message: format!(
                "message of {} bytes is over the limit of {max_bytes} bytes",
                text.len()
            ),
        });
    }
    serde_json::from_str(text).map_err(|e| Refusal {
        id: request_id(text),
        code: ErrorCode::BadMessage,
        message: format!("not a valid message: {e}"),
    })
}

/// The `id` of a message that did not parse as a whole, when it has a readable one.
fn request_id(text: &str) -> Option<u64> {
    serde_json::from_str::<serde_json::Value>(text)
        .ok()?
        .get("id")?
        .as_u64()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn any_text_parses_or_is_refused_with_a_code(text in "\\PC{0,200}") {
            match parse_frame(&text, 64) {
                Ok(m) => prop_assert!(serde_json::to_string(&m).is_ok()),
                Err(r) => prop_assert!(matches!(r.code, ErrorCode::BadMessage | ErrorCode::TooLarge)),
            }
        }

        #[test]
        fn truncated_messages_are_bad_and_keep_their_id_when_readable(cut in 1usize..60, id in 0u64..1000) {
            let full = format!(r#"{{"type":"move","id":{id},"target":{{"tilt":0.1,"swing":0.2,"pan":0.3}}}}"#);
            let cut = cut.min(full.len() - 1);
            let r = parse_frame(&full[..cut], 1 << 16).expect_err("a cut message is not valid");
            prop_assert_eq!(r.code, ErrorCode::BadMessage);
            prop_assert!(r.id.is_none() || r.id == Some(id));
        }

        #[test]
        fn wrong_types_in_known_messages_are_bad(v in prop_oneof![
            Just("null".to_string()), Just("\"x\"".to_string()), Just("[]".to_string()),
            Just("-1".to_string()), Just("1e999".to_string()), Just("1.5".to_string()),
            any::<i64>().prop_filter("negative", |n| *n < 0).prop_map(|n| n.to_string()),
        ]) {
            // None of these is a valid count or id; the non-numbers are no valid angle.
            let mut texts = vec![
                format!(r#"{{"type":"sample","id":1,"count":{v}}}"#),
                format!(r#"{{"type":"ping","id":{v}}}"#),
            ];
            if v.parse::<f64>().is_err() || v == "1e999" {
                texts.push(format!(r#"{{"type":"move","id":1,"target":{{"tilt":{v},"swing":0,"pan":0}}}}"#));
            }
            for t in texts {
                let r = parse_frame(&t, 1 << 16);
                prop_assert!(r.is_err(), "{} parsed", t);
            }
        }
    }

    #[test]
    fn oversized_frames_are_too_large() {
        let r = parse_frame(&"x".repeat(100), 64).unwrap_err();
        assert_eq!(r.code, ErrorCode::TooLarge);
    }
}
