//! A WebSocket session's shell: the connection's rules are the sans-IO
//! [`headcal_hub::Session`] machine's (the hello and its deadline, the token, sizes, the
//! message rate with `stop` exempt, an observer's idle timeout); this shell feeds it the
//! frames tungstenite decodes and the time since the upgrade, and carries out what it asks:
//! replies on the WebSocket, a place from the admission ([`super::admission`]), messages
//! to the robot thread, a close. The robot thread's answers come back through the
//! connection's outbox and writer ([`super::writer`]).

use super::Shared;
use super::admission::{JoinRefused, Joining};
use super::hub::{Outgoing, ToHub};
use super::transport::Wire;
use headcal_core::protocol::ServerMessage;
use headcal_hub::session::{Admission, CloseCode as SessionClose, Frame, SessionOutput};
use headcal_hub::{Session as Rules, SessionConfig};
use std::borrow::Cow;
use std::net::TcpStream;
use std::sync::mpsc::{self, Sender};
use std::time::{Duration, Instant};
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::{Message, WebSocket};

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
    rules: Rules,
    /// The session machine's clock: seconds since this instant.
    upgraded: Instant,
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
        let d = shared.deadlines;
        let config = SessionConfig {
            token: shared.options.token.clone(),
            limits: shared.options.limits,
            hello_s: d.hello.as_secs_f64(),
            observer_idle_s: d.observer_idle.as_secs_f64(),
        };
        Session {
            id,
            shared,
            hub,
            out: Some(out),
            socket: Some(socket),
            rules: Rules::new(config, 0.0),
            upgraded,
        }
    }

    fn now(&self) -> f64 {
        self.upgraded.elapsed().as_secs_f64()
    }

    /// When the session must end unless it hears something, and what its close frame says
    /// then (the session machine's deadlines).
    pub fn deadline(&self) -> Option<(Instant, Cow<'static, str>)> {
        let (t, why) = self.rules.poll_timeout()?;
        let at = Duration::try_from_secs_f64(t.max(0.0))
            .ok()
            .and_then(|d| self.upgraded.checked_add(d))?;
        Some((at, why.into()))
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
                    let now = self.now();
                    let frame = match &message {
                        Message::Text(t) => Frame::Text(t.as_str()),
                        Message::Binary(_) => Frame::Binary,
                        _ => Frame::Control,
                    };
                    self.rules.handle_frame(now, frame);
                    let next = self.carry_out(ws);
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
        if self.rules.joined() {
            let _ = self.hub.send(ToHub::Leave { session: self.id });
        }
    }

    /// Does what the session machine asks, until it asks nothing more.
    fn carry_out(&mut self, ws: &mut WebSocket<Wire>) -> Closing {
        let mut closing = Closing::Open;
        while let Some(output) = self.rules.poll_output() {
            match output {
                SessionOutput::Reply(m) => reply(ws, &m),
                SessionOutput::Heard => {
                    let _ = self.hub.send(ToHub::Heard { session: self.id });
                }
                SessionOutput::Hub(message) => {
                    let _ = self.hub.send(ToHub::Message {
                        session: self.id,
                        message,
                    });
                }
                SessionOutput::Join {
                    client,
                    want_control,
                } => {
                    let answer = self.join(client, want_control);
                    let now = self.now();
                    self.rules.admitted(now, answer);
                }
                SessionOutput::Close { code, reason } => {
                    let code = match code {
                        SessionClose::Policy => CloseCode::Policy,
                        SessionClose::Again => CloseCode::Again,
                        SessionClose::Away => CloseCode::Away,
                    };
                    if closing == Closing::Open {
                        closing = Closing::Close(code, reason.into());
                    }
                }
            }
        }
        closing
    }

    /// Asks the admission for a place and, given one, hands the client to the robot
    /// thread.
    fn join(&mut self, client: String, want_control: bool) -> Admission {
        let kind = if want_control {
            Joining::Controller
        } else {
            Joining::Observer
        };
        match self.shared.door().join(self.id, kind) {
            Ok(()) => {}
            Err(refused @ (JoinRefused::Observers(_) | JoinRefused::Controllers(_))) => {
                return Admission::Full(refused.to_string());
            }
            Err(JoinRefused::NotWaiting) => return Admission::Evicted,
        }
        let (Some(out), Some(socket)) = (self.out.take(), self.socket.take()) else {
            return Admission::Evicted;
        };
        let sent = self.hub.send(ToHub::Join {
            session: self.id,
            client,
            want_control,
            out: super::hub::Outbox::Threads(out),
            socket,
        });
        if sent.is_err() {
            // The robot thread is gone: the bridge is shutting down.
            return Admission::ShuttingDown;
        }
        Admission::Admitted
    }
}

fn reply(ws: &mut WebSocket<Wire>, msg: &ServerMessage) {
    if let Ok(s) = serde_json::to_string(msg) {
        // A failure shows at the next read.
        let _ = ws.write(Message::text(s));
    }
}
