//! The WebSocket session's rules, what needs no robot: the hello first (within its
//! deadline), the token, a place among the observers or controllers
//! ([`super::admission`]), an observer's idle timeout, frame size, message rate, and JSON
//! that parses. Valid messages go to the robot thread; its answers come back through the
//! connection's outbox and writer ([`super::writer`]).

use super::Shared;
use super::admission::{JoinRefused, Joining};
use super::connection::send_text;
use super::hub::{Outgoing, ToHub};
use super::limits::{RateLimiter, token_matches};
use super::transport::Wire;
use headcal_core::protocol::{ClientMessage, ErrorCode, PROTOCOL_VERSION, Role, ServerMessage};
use std::borrow::Cow;
use std::net::TcpStream;
use std::sync::mpsc::{self, Sender};
use std::time::{Duration, Instant};
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::{Message, WebSocket};

/// How often at most a connection tells the robot thread it heard from its client (valid
/// messages reach it anyway; this is for frames that do not).
const HEARD_EVERY: Duration = Duration::from_millis(50);
/// Hellos with a wrong token before the connection is closed.
const MAX_BAD_HELLOS: u32 = 3;

/// Where a session stands after the bytes it was given.
#[derive(Debug, PartialEq)]
pub enum Closing {
    /// Going on.
    Open,
    /// Close with this code and reason (a close frame, then the end).
    Close(CloseCode, Cow<'static, str>),
    /// Over: the close handshake is done, or the peer is gone.
    Done,
}

pub struct Session<'a> {
    id: u64,
    shared: &'a Shared,
    hub: Sender<ToHub>,
    /// Handed to the robot thread at the hello.
    out: Option<mpsc::SyncSender<Outgoing>>,
    /// Handed to the robot thread at the hello, to cut the connection.
    socket: Option<TcpStream>,
    /// What the hello made of this client.
    joined: Option<Joining>,
    bad_hellos: u32,
    limiter: RateLimiter,
    upgraded: Instant,
    last_frame: Instant,
    last_heard_sent: Instant,
}

impl<'a> Session<'a> {
    pub fn new(
        id: u64,
        shared: &'a Shared,
        hub: Sender<ToHub>,
        out: mpsc::SyncSender<Outgoing>,
        socket: TcpStream,
        upgraded: Instant,
    ) -> Self {
        Session {
            id,
            shared,
            hub,
            out: Some(out),
            socket: Some(socket),
            joined: None,
            bad_hellos: 0,
            limiter: RateLimiter::new(shared.options.limits.max_messages_per_s),
            upgraded,
            last_frame: upgraded,
            last_heard_sent: upgraded,
        }
    }

    /// When the session must end unless it hears something, and what its close frame says
    /// then: the hello's deadline, an observer's idle timeout; `None` for a controller.
    pub fn deadline(&self) -> Option<(Instant, Cow<'static, str>)> {
        let d = self.shared.deadlines;
        match self.joined {
            None => Some((
                self.upgraded + d.hello,
                format!("no hello within {} s", d.hello.as_secs_f64()).into(),
            )),
            Some(Joining::Observer) => Some((
                self.last_frame + d.observer_idle,
                format!(
                    "an observer silent for {} s is closed: send something (a ping will do) more often",
                    d.observer_idle.as_secs_f64()
                )
                .into(),
            )),
            Some(Joining::Controller) => None,
        }
    }

    /// Handles every complete frame the WebSocket holds now.
    pub fn process(&mut self, ws: &mut WebSocket<Wire>) -> Closing {
        let outcome = loop {
            match ws.read() {
                Ok(Message::Close(_)) => {
                    // tungstenite has queued the answering close frame: send it, and done.
                    let _ = ws.flush();
                    break Closing::Done;
                }
                Ok(message) => {
                    let next = self.on_frame(ws, message);
                    if next != Closing::Open {
                        break next;
                    }
                }
                Err(tungstenite::Error::Io(e)) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    break Closing::Open;
                }
                Err(tungstenite::Error::Capacity(_)) => {
                    break Closing::Close(CloseCode::Size, "frame over the hard size limit".into());
                }
                Err(_) => break Closing::Done,
            }
        };
        if ws.flush().is_err() {
            return Closing::Done;
        }
        outcome
    }

    /// The connection ended: the robot thread forgets it.
    pub fn leave(&mut self) {
        if self.joined.is_some() {
            let _ = self.hub.send(ToHub::Leave { session: self.id });
        }
    }

    fn reply(ws: &mut WebSocket<Wire>, msg: &ServerMessage) {
        if let Ok(s) = serde_json::to_string(msg) {
            send_text(ws, s);
        }
    }

    fn error(ws: &mut WebSocket<Wire>, id: Option<u64>, code: ErrorCode, message: String) {
        Self::reply(ws, &ServerMessage::Error { id, code, message });
    }

    fn on_frame(&mut self, ws: &mut WebSocket<Wire>, message: Message) -> Closing {
        let now = Instant::now();
        if self.joined.is_none() && now >= self.upgraded + self.shared.deadlines.hello {
            return Closing::Close(CloseCode::Policy, "no hello in time".into());
        }
        self.last_frame = now;
        if self.joined.is_some() && now.duration_since(self.last_heard_sent) >= HEARD_EVERY {
            // Any frame is a sign of life for the watchdog; telling the robot thread at most
            // every HEARD_EVERY keeps a flood of frames from flooding it too.
            self.last_heard_sent = now;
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
                return Closing::Open;
            }
            Message::Close(_) | Message::Ping(_) | Message::Pong(_) | Message::Frame(_) => {
                return Closing::Open;
            }
        };
        let limits = &self.shared.options.limits;
        // Size first (a huge frame is not even looked into), then the JSON, then the rate
        // (which a `stop` is exempt from).
        if text.len() > limits.max_message_bytes {
            let r = parse_frame(&text, limits.max_message_bytes).err();
            if let Some(r) = r {
                Self::error(ws, r.id, r.code, r.message);
            }
            return Closing::Open;
        }
        // Parsed before the rate is checked: a `stop` is exempt from it (a STOP is never
        // lost), whatever else the client sent.
        let parsed = parse_frame(&text, limits.max_message_bytes);
        let is_stop = matches!(parsed, Ok(ClientMessage::Stop { .. }));
        if !is_stop && !self.limiter.allow(now) {
            Self::error(
                ws,
                request_id(&text),
                ErrorCode::RateLimited,
                format!(
                    "over {} messages per second: message dropped",
                    limits.max_messages_per_s
                ),
            );
            return Closing::Open;
        }
        let parsed = match parsed {
            Ok(m) => m,
            Err(r) => {
                Self::error(ws, r.id, r.code, r.message);
                return Closing::Open;
            }
        };
        match parsed {
            ClientMessage::Hello {
                version,
                client,
                role,
                token,
            } => self.on_hello(ws, version, client, role, token),
            other if self.joined.is_none() => {
                Self::error(
                    ws,
                    other.id(),
                    ErrorCode::NoHello,
                    "send a hello first".into(),
                );
                Closing::Open
            }
            other => {
                let _ = self.hub.send(ToHub::Message {
                    session: self.id,
                    message: other,
                });
                Closing::Open
            }
        }
    }

    fn on_hello(
        &mut self,
        ws: &mut WebSocket<Wire>,
        version: u32,
        client: String,
        role: Role,
        token: Option<String>,
    ) -> Closing {
        if self.joined.is_some() {
            Self::error(
                ws,
                None,
                ErrorCode::NoHello,
                "hello was already accepted".into(),
            );
            return Closing::Open;
        }
        if version != PROTOCOL_VERSION {
            Self::error(
                ws,
                None,
                ErrorCode::UnsupportedVersion,
                format!("this bridge speaks protocol version {PROTOCOL_VERSION}, not {version}"),
            );
            return Closing::Open;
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
                return Closing::Close(CloseCode::Policy, "too many bad tokens".into());
            }
            return Closing::Open;
        }
        let kind = match role {
            Role::Control => Joining::Controller,
            Role::Observe => Joining::Observer,
        };
        match self.shared.door().join(self.id, kind) {
            Ok(()) => {}
            Err(refused @ (JoinRefused::Observers(_) | JoinRefused::Controllers(_))) => {
                Self::error(
                    ws,
                    None,
                    ErrorCode::TooManyClients,
                    format!("{refused}: try again later"),
                );
                return Closing::Close(CloseCode::Again, "too many clients".into());
            }
            Err(JoinRefused::NotWaiting) => {
                return Closing::Close(
                    CloseCode::Again,
                    "the bridge has too many connections waiting for a hello; this one waited longest"
                        .into(),
                );
            }
        }
        let (Some(out), Some(socket)) = (self.out.take(), self.socket.take()) else {
            return Closing::Open;
        };
        let client: String = client.chars().take(100).collect();
        self.joined = Some(kind);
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
            return Closing::Close(CloseCode::Away, "the bridge is shutting down".into());
        }
        Closing::Open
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
