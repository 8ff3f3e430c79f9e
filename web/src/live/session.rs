//! The live session: everything the page's link to the bridge decides, with no socket and no
//! clock (quinn-proto's shape): which frames go out and in what order, the ids of this page's
//! STOPs and of its `request_control`, what a refusal means, when to reconnect and when to
//! ping. Time is an argument; the socket is the shell's (`socket.rs`, wasm only).
//!
//! Driving it, in this order:
//! - [`LiveSession::connect`] once; every socket event to [`LiveSession::handle_event`];
//!   every request of the app to [`LiveSession::send`]; the technician's Request control to
//!   [`LiveSession::request_control`]; [`LiveSession::handle_timeout`] at every tick (the
//!   keep-alive ping, the reconnect), as often as [`LiveSession::tick_ms`] asks;
//! - after each call, [`LiveSession::poll_output`] until `None`: open a socket, send a frame,
//!   close the socket. A socket that could not be opened goes back through
//!   [`LiveSession::open_failed`], a frame the browser refused through
//!   [`LiveSession::send_failed`].
//!
//! The rules it holds (its tests, `session_tests.rs`, drive it against the hub's own session
//! machine and hub on virtual time):
//! - a STOP is never queued behind other frames: it goes out before anything still queued,
//!   and a move, sample or zero queued before it is dropped (it would run after the stop);
//! - a STOP pressed while the link is down, or sent on a socket that closed before its
//!   answer, is sent again on the next connection, the first request once its hello is
//!   answered (any client may stop);
//! - a STOP is confirmed only by the bridge's `stopped` answering one of this page's own
//!   STOP ids with `stop_confirmed`; a STOP that could not be sent is said loudly;
//! - control is never retaken after a reconnect without a click (the reconnect's hello only
//!   watches, [`Protocol::link_lost`]), nor after the bridge's lease took it.

use super::{Backoff, Protocol, hello_info, parse};
use crate::app::{App, Connection, DEFAULT_WATCHDOG_S, Level, StopAnswer};
use crate::robot::{RobotInput, RobotRequest};
use headcal_core::protocol::{ClientMessage, ErrorCode, Role, ServerMessage};
use std::collections::VecDeque;

/// What the browser's socket reported (the shell queues these in its callbacks).
#[derive(Clone, Debug, PartialEq)]
pub enum SocketEvent {
    /// The socket is open.
    Open,
    /// A text frame from the bridge.
    Message(String),
    /// The socket closed, with the close frame's code and reason (1006: no close frame).
    Closed {
        /// The close code.
        code: u16,
        /// The close reason, maybe empty.
        reason: String,
    },
    /// The socket's error event (a `Closed` follows it).
    Error,
}

/// What the session asks the shell to do.
#[derive(Clone, Debug, PartialEq)]
pub enum LinkOutput {
    /// Open a WebSocket to this URL (the old one, if any, is closed).
    Open(String),
    /// Send this frame on the open socket.
    Send(ClientMessage),
    /// Close the socket.
    Close,
}

/// Why the session could not do what was asked.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SessionError {
    /// Request control without a token (the caller's input).
    #[error("paste the control token first (headcal serve prints it)")]
    NoToken,
    /// No open connection to the bridge.
    #[error("not connected")]
    NotConnected,
}

/// How many recent STOP request ids are remembered, to match their answers.
const STOPS_KEPT: usize = 8;

/// Where the socket is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// No socket (before connect, after a close or a refusal).
    Idle,
    /// Asked to open, not open yet.
    Opening,
    /// Open: frames may go out.
    Open,
}

/// One STOP this page pressed and sent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct SentStop {
    id: u64,
    answered: bool,
}

/// One bridge, reconnected until the technician disconnects or the bridge refuses us (see
/// the module docs).
#[derive(Debug)]
pub struct LiveSession {
    url: String,
    protocol: Protocol,
    phase: Phase,
    backoff: Backoff,
    retry_at: Option<f64>,
    /// The bridge's hello came on this socket.
    was_connected: bool,
    /// The bridge says this page controls the robot.
    controller: bool,
    /// When anything was last sent (page time): the keep-alive pings after a quiet spell.
    last_sent: f64,
    /// Pings are due when nothing was sent for this long (a quarter of the watchdog).
    ping_after: f64,
    /// The bridge's watchdog (seconds), from its hello.
    watchdog_s: f64,
    /// This page's recent STOPs, to match the bridge's answer to each.
    stops: VecDeque<SentStop>,
    /// A STOP pressed on this page that no open socket has carried to an answer yet: it goes
    /// out first on the next connection.
    stop_pending: bool,
    /// The id of a pending `request_control`.
    control_request: Option<u64>,
    out: VecDeque<LinkOutput>,
}

impl LiveSession {
    /// A session that asks for control with `token` (trimmed), or only watches (`watch`).
    pub fn new(url: String, token: Option<String>, watch: bool) -> Self {
        LiveSession {
            url,
            protocol: if watch {
                Protocol::watching()
            } else {
                Protocol::new(token)
            },
            phase: Phase::Idle,
            backoff: Backoff::default(),
            retry_at: None,
            was_connected: false,
            controller: false,
            last_sent: f64::NEG_INFINITY,
            ping_after: DEFAULT_WATCHDOG_S / 4.0,
            watchdog_s: DEFAULT_WATCHDOG_S,
            stops: VecDeque::new(),
            stop_pending: false,
            control_request: None,
            out: VecDeque::new(),
        }
    }

    /// The bridge's address.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// Whether this session only watches (it asks for no control at its hello).
    pub fn watching(&self) -> bool {
        self.protocol.role == Role::Observe
    }

    /// Whether a STOP pressed here waits for the next connection.
    pub fn stop_pending(&self) -> bool {
        self.stop_pending
    }

    /// How often the keep-alive tick should run (ms): twice per ping interval.
    pub fn tick_ms(&self) -> f64 {
        (self.ping_after * 500.0).clamp(20.0, 1000.0)
    }

    /// When [`LiveSession::handle_timeout`] has something to do: the next ping or reconnect.
    pub fn poll_timeout(&self) -> Option<f64> {
        let ping = (self.phase == Phase::Open && self.was_connected)
            .then_some(self.last_sent + self.ping_after);
        match (ping, self.retry_at) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// The next thing for the shell to do.
    #[must_use]
    pub fn poll_output(&mut self) -> Option<LinkOutput> {
        self.out.pop_front()
    }

    /// Opens a socket to the bridge.
    pub fn connect(&mut self, _now: f64, app: &mut App) {
        self.retry_at = None;
        self.phase = Phase::Opening;
        self.out.push_back(LinkOutput::Open(self.url.clone()));
        app.set_connection(Connection::Connecting {
            attempt: self.backoff.attempt,
        });
    }

    /// The shell could not open the socket (`reason`: the browser's words): no retry, the
    /// address is wrong.
    pub fn open_failed(&mut self, now: f64, reason: String, app: &mut App) {
        self.phase = Phase::Idle;
        self.retry_at = None;
        let reason = format!("cannot open {}: {reason}", self.url);
        app.say(now, Level::Error, reason.clone());
        app.set_connection(Connection::Failed { reason });
    }

    /// The technician disconnects.
    pub fn disconnect(&mut self, now: f64, app: &mut App) {
        if self.phase != Phase::Idle {
            self.out.push_back(LinkOutput::Close);
        }
        self.phase = Phase::Idle;
        self.retry_at = None;
        if self.was_connected {
            app.handle(
                now,
                RobotInput::Disconnected {
                    reason: "disconnected by the user".into(),
                },
            );
        }
        self.was_connected = false;
        self.controller = false;
        app.set_connection(Connection::Disconnected);
    }

    /// Queues `message` to go out now (after anything queued).
    fn queue(&mut self, now: f64, message: ClientMessage, app: &mut App) {
        self.last_sent = now;
        app.record_sent(now);
        self.out.push_back(LinkOutput::Send(message));
    }

    /// Queues a STOP ahead of every frame still queued but a hello (the bridge reads nothing
    /// before it); a move, sample or zero queued before it is dropped (it would run after
    /// the stop), and the app is told.
    fn queue_stop(&mut self, now: f64, stop: ClientMessage, app: &mut App) {
        let mut dropped = Vec::new();
        self.out.retain(|o| match o {
            LinkOutput::Send(
                m @ (ClientMessage::Move { .. }
                | ClientMessage::Sample { .. }
                | ClientMessage::ApplyZero { .. }),
            ) => {
                dropped.push(m.clone());
                false
            }
            _ => true,
        });
        for m in dropped {
            app.say(
                now,
                Level::Warn,
                format!("not sent (a STOP went first): {}", message_kind(&m)),
            );
        }
        let at = self
            .out
            .iter()
            .position(|o| {
                matches!(
                    o,
                    LinkOutput::Send(m) if !matches!(m, ClientMessage::Hello { .. } | ClientMessage::Stop { .. })
                )
            })
            .unwrap_or(self.out.len());
        self.last_sent = now;
        app.record_sent(now);
        self.out.insert(at, LinkOutput::Send(stop));
    }

    /// Sends a STOP this page pressed, remembering its id for the answer.
    fn send_pressed_stop(&mut self, now: f64, app: &mut App) {
        let msg = self.protocol.encode(&RobotRequest::Stop);
        if let Some(id) = msg.id() {
            self.stops.push_back(SentStop {
                id,
                answered: false,
            });
            if self.stops.len() > STOPS_KEPT {
                self.stops.pop_front();
            }
        }
        self.stop_pending = false;
        self.queue_stop(now, msg, app);
    }

    /// Carries one of the app's requests to the bridge. A STOP the app says was pressed
    /// ([`App::take_pressed_stop`]) is matched with its answer, and kept for the next
    /// connection when the link is down.
    pub fn send(&mut self, now: f64, request: &RobotRequest, app: &mut App) {
        let pressed = *request == RobotRequest::Stop && app.take_pressed_stop();
        if self.phase != Phase::Open {
            if pressed {
                // Said loudly by the app when pressed (it knew the link was down); it goes
                // out first when the link is back.
                self.stop_pending = true;
                app.say(
                    now,
                    Level::Warn,
                    "STOP kept: it goes out first the moment the link to the bridge is back",
                );
            } else {
                app.not_sent(now, request, &crate::app::stop::bridge_unreachable());
            }
            return;
        }
        if pressed {
            return self.send_pressed_stop(now, app);
        }
        let msg = self.protocol.encode(request);
        if matches!(msg, ClientMessage::Stop { .. }) {
            self.queue_stop(now, msg, app);
        } else {
            self.queue(now, msg, app);
        }
    }

    /// The browser refused to send `message` (`reason`: its words). A STOP is said loudly
    /// and kept for the next connection.
    pub fn send_failed(&mut self, now: f64, message: &ClientMessage, reason: &str, app: &mut App) {
        if let ClientMessage::Stop { id } = message {
            if let Some(s) = self.stops.iter_mut().find(|s| s.id == *id) {
                s.answered = true;
                self.stop_pending = true;
            }
            app.not_sent(
                now,
                &RobotRequest::Stop,
                &format!("the browser could not send it ({reason})"),
            );
        } else {
            app.handle(
                now,
                RobotInput::Error {
                    message: format!("send failed: {reason}"),
                },
            );
        }
    }

    /// Asks the bridge for control with `token` (the technician's click: an observer taking
    /// over, or taking control back after a reconnect).
    pub fn request_control(
        &mut self,
        now: f64,
        token: &str,
        app: &mut App,
    ) -> Result<(), SessionError> {
        if token.trim().is_empty() {
            return Err(SessionError::NoToken);
        }
        if !self.was_connected || self.phase != Phase::Open {
            return Err(SessionError::NotConnected);
        }
        let msg = self.protocol.request_control(token);
        self.control_request = msg.id();
        self.protocol.token = Some(token.trim().to_string());
        self.queue(now, msg, app);
        app.say(now, Level::Info, "control requested");
        Ok(())
    }

    /// Time passes: the keep-alive ping after a quiet spell, the reconnect when it is due.
    pub fn handle_timeout(&mut self, now: f64, app: &mut App) {
        // The bridge stops a head whose controller is silent for `watchdog_s`: keep talking
        // (every send counts, a ping after a quiet spell).
        if self.phase == Phase::Open
            && self.was_connected
            && now - self.last_sent >= self.ping_after
        {
            let ping = self.protocol.ping();
            self.queue(now, ping, app);
        }
        if self.retry_at.is_some_and(|t| now >= t) {
            self.connect(now, app);
        }
    }

    /// What the socket reported. Events of a socket the session has let go (closed,
    /// refused) are ignored.
    pub fn handle_event(&mut self, now: f64, event: SocketEvent, app: &mut App) {
        match event {
            SocketEvent::Open if self.phase == Phase::Opening => {
                self.phase = Phase::Open;
                for m in self.protocol.opening() {
                    self.queue(now, m, app);
                }
                app.set_connection(Connection::Greeting {
                    attempt: self.backoff.attempt,
                });
            }
            SocketEvent::Message(text) if self.phase == Phase::Open => match parse(&text) {
                Ok(msg) => self.message(now, msg, app),
                Err(e) => app.say(now, Level::Error, e.to_string()),
            },
            SocketEvent::Closed { code, reason } if self.phase != Phase::Idle => {
                self.closed(now, code, reason, app)
            }
            _ => {}
        }
    }

    fn closed(&mut self, now: f64, code: u16, reason: String, app: &mut App) {
        self.phase = Phase::Idle;
        // Taking control is the technician's act, every time: the reconnect only watches.
        self.protocol.link_lost();
        self.controller = false;
        // A STOP with no answer may not have reached the bridge: it goes again, first.
        for s in self.stops.iter_mut().filter(|s| !s.answered) {
            s.answered = true;
            self.stop_pending = true;
        }
        let why = if reason.is_empty() {
            format!("closed (code {code})")
        } else {
            format!("{reason} (code {code})")
        };
        if self.was_connected {
            app.handle(
                now,
                RobotInput::Disconnected {
                    reason: why.clone(),
                },
            );
        }
        self.was_connected = false;
        let attempt = self.backoff.attempt;
        let at = now + self.backoff.next_delay();
        self.retry_at = Some(at);
        let reason = if code == 1006 {
            "bridge unreachable".to_string()
        } else {
            why
        };
        app.set_connection(Connection::Reconnecting {
            attempt,
            retry_at: at,
            reason,
        });
    }

    /// A refusal that retrying cannot fix: the socket is closed now and the reason shown.
    fn refuse(&mut self, now: f64, reason: String, app: &mut App) {
        self.out.push_back(LinkOutput::Close);
        self.phase = Phase::Idle;
        self.retry_at = None;
        self.was_connected = false;
        self.controller = false;
        app.say(now, Level::Error, reason.clone());
        app.set_connection(Connection::Failed { reason });
    }

    /// Marks this page's STOP `id` answered; whether it was one.
    fn answer_stop(&mut self, id: Option<u64>) -> bool {
        match self.stops.iter_mut().find(|s| Some(s.id) == id) {
            Some(s) => {
                s.answered = true;
                true
            }
            None => false,
        }
    }

    fn message(&mut self, now: f64, msg: ServerMessage, app: &mut App) {
        if let ServerMessage::Error {
            id, code, message, ..
        } = &msg
        {
            if !self.was_connected
                && matches!(
                    code,
                    ErrorCode::Unauthorized | ErrorCode::UnsupportedVersion
                )
            {
                let reason = match (code, &self.protocol.token) {
                    (ErrorCode::Unauthorized, None) => format!(
                        "the bridge needs the control token ({message}): paste the one `headcal serve` printed, or press Watch only"
                    ),
                    (ErrorCode::Unauthorized, Some(_)) => format!(
                        "the bridge refused this token ({message}): check it against the one `headcal serve` printed, or press Watch only"
                    ),
                    _ => format!("refused by the bridge: {message}"),
                };
                return self.refuse(now, reason, app);
            }
            if *code == ErrorCode::ControlTaken && id.is_none() {
                // The hello's own note: control is someone else's. News, not a fault.
                return app.say(
                    now,
                    Level::Warn,
                    "another console controls the robot: this page observes (Request control once it is free)",
                );
            }
            if self.answer_stop(*id) {
                return app.on_stop_answer(now, StopAnswer::Refused(message.clone()));
            }
            if id.is_some() && *id == self.control_request {
                self.control_request = None;
                return app.say(now, Level::Error, format!("control refused: {message}"));
            }
        }
        if let ServerMessage::Stopped {
            id: Some(i),
            reason,
            stop_confirmed,
            ..
        } = &msg
        {
            if self.answer_stop(Some(*i)) {
                let answer = if *stop_confirmed {
                    StopAnswer::Stopped
                } else {
                    StopAnswer::Unconfirmed(reason.clone())
                };
                app.on_stop_answer(now, answer);
            }
        }
        match &msg {
            ServerMessage::Role {
                id: None,
                role: Role::Observe,
            } if self.controller => {
                // The bridge's lease ended: it heard nothing from this page for that long.
                self.controller = false;
                self.protocol.role = Role::Observe;
                return app.on_control_lost(now, self.lease_words(now));
            }
            ServerMessage::Role { role, .. } => {
                // Granted (or given back). A reconnect still only watches.
                self.protocol.role = *role;
                self.controller = *role == Role::Control;
            }
            ServerMessage::Hello { role, .. } => self.controller = *role == Role::Control,
            _ => {}
        }
        let hello = hello_info(&msg);
        if hello.is_some() {
            self.backoff.reset();
            self.was_connected = true;
        }
        if let Some(input) = self.protocol.decode(msg) {
            app.handle(now, input);
        }
        if let Some(h) = hello {
            if h.watchdog_s.is_finite() && h.watchdog_s > 0.0 {
                self.watchdog_s = h.watchdog_s;
            }
            self.ping_after = (h.watchdog_s / 4.0).clamp(0.02, 2.0);
            app.on_hello(now, h);
            if self.stop_pending {
                // The first request the bridge reads on this connection (it reads nothing
                // before its hello is answered).
                self.send_pressed_stop(now, app);
                app.say(
                    now,
                    Level::Warn,
                    "STOP pressed while the link was down: sent now, first on the new connection",
                );
            }
        }
    }

    /// Why the bridge took control from this page, in words.
    fn lease_words(&self, now: f64) -> String {
        let lease = headcal_hub::LEASE_WATCHDOGS * self.watchdog_s;
        let silent = now - self.last_sent;
        let gap = if silent.is_finite() && silent >= lease {
            format!("this page sent nothing for {silent:.0} s")
        } else {
            format!("the bridge heard nothing from this page for {lease:.0} s")
        };
        format!(
            "control lost: {gap} (a hidden tab's timers are held back by the browser), so the \
             bridge's lease of {lease:.0} s ended and it stopped the head if it moved. This \
             page only observes now: nothing moves until you press Request control"
        )
    }
}

/// What a request is, in a word, for the log.
fn message_kind(m: &ClientMessage) -> &'static str {
    match m {
        ClientMessage::Move { .. } => "move",
        ClientMessage::Sample { .. } => "sample",
        ClientMessage::ApplyZero { .. } => "apply_zero",
        _ => "request",
    }
}
