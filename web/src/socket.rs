//! The live link: a browser WebSocket to `headcal serve`, with reconnect and backoff.
//!
//! Socket callbacks only queue events; [`LiveLink::poll`] handles them (on every frame and
//! every keep-alive tick), so all state changes happen in one place, in order.

use crate::app::{App, Connection, Level, StopAnswer};
use crate::live::{Backoff, Protocol, hello_info, parse};
use crate::robot::{RobotInput, RobotRequest};
use headcal_core::protocol::{ClientMessage, ErrorCode, Role, ServerMessage};
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use web_sys::{CloseEvent, MessageEvent, WebSocket};

#[derive(Clone, Debug, PartialEq)]
pub enum SocketEvent {
    Open,
    Message(String),
    Closed { code: u16, reason: String },
    Error,
}

type Handler = Closure<dyn FnMut(web_sys::Event)>;

/// Why the link to the bridge could not do what was asked.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SocketError {
    /// The browser refused to open the WebSocket (a malformed URL, a blocked port).
    #[error("cannot open {url}: {reason}")]
    Open {
        /// The address.
        url: String,
        /// The browser's reason.
        reason: String,
    },
    /// Request control without a token.
    #[error("paste the control token first (headcal serve prints it)")]
    NoToken,
    /// No open connection to the bridge.
    #[error("not connected")]
    NotConnected,
}

struct Socket {
    ws: WebSocket,
    inbox: Rc<RefCell<VecDeque<SocketEvent>>>,
    handlers: Vec<(&'static str, Handler)>,
}

impl Socket {
    fn open(url: &str) -> Result<Socket, SocketError> {
        let ws = WebSocket::new(url).map_err(|e| SocketError::Open {
            url: url.into(),
            reason: crate::dom::js_error(&e),
        })?;
        let inbox: Rc<RefCell<VecDeque<SocketEvent>>> = Rc::default();
        let mut handlers = Vec::new();
        let mut on = |name: &'static str, f: Box<dyn FnMut(web_sys::Event)>| {
            let c = Closure::wrap(f);
            let _ = ws.add_event_listener_with_callback(name, c.as_ref().unchecked_ref());
            handlers.push((name, c));
        };
        let q = inbox.clone();
        on(
            "open",
            Box::new(move |_| q.borrow_mut().push_back(SocketEvent::Open)),
        );
        let q = inbox.clone();
        on(
            "message",
            Box::new(move |e| {
                if let Some(text) = e
                    .dyn_ref::<MessageEvent>()
                    .and_then(|m| m.data().as_string())
                {
                    q.borrow_mut().push_back(SocketEvent::Message(text));
                }
            }),
        );
        let q = inbox.clone();
        on(
            "close",
            Box::new(move |e| {
                let (code, reason) = e
                    .dyn_ref::<CloseEvent>()
                    .map_or((0, String::new()), |c| (c.code(), c.reason()));
                q.borrow_mut()
                    .push_back(SocketEvent::Closed { code, reason });
            }),
        );
        let q = inbox.clone();
        on(
            "error",
            Box::new(move |_| q.borrow_mut().push_back(SocketEvent::Error)),
        );
        Ok(Socket {
            ws,
            inbox,
            handlers,
        })
    }

    fn is_open(&self) -> bool {
        self.ws.ready_state() == WebSocket::OPEN
    }

    fn send(&self, message: &ClientMessage) -> Result<(), JsValue> {
        self.ws
            .send_with_str(&serde_json::to_string(message).unwrap_or_default())
    }
}

impl Drop for Socket {
    /// The listeners go before the socket is closed: its `close` and `error` events come
    /// later, and must not reach closures freed here ("closure invoked after being
    /// dropped").
    fn drop(&mut self) {
        for (name, handler) in &self.handlers {
            let _ = self
                .ws
                .remove_event_listener_with_callback(name, handler.as_ref().unchecked_ref());
        }
        let _ = self.ws.close();
    }
}

/// How many recent STOP request ids are remembered, to match their answers.
const STOPS_KEPT: usize = 8;

/// One bridge, reconnected until the technician disconnects or the bridge refuses us.
pub struct LiveLink {
    pub url: String,
    protocol: Protocol,
    socket: Option<Socket>,
    backoff: Backoff,
    retry_at: Option<f64>,
    was_connected: bool,
    /// When anything was last sent (page time): the keep-alive pings after a quiet spell.
    last_sent: f64,
    /// Pings are due when nothing was sent for this long (a quarter of the watchdog).
    ping_after: f64,
    /// The ids of this page's recent STOPs, to show the bridge's answer to each.
    stop_ids: VecDeque<u64>,
    /// The id of a pending `request_control`.
    control_request: Option<u64>,
}

impl LiveLink {
    /// A link that asks for control with `token` (trimmed), or only watches (`watch`).
    pub fn new(url: String, token: Option<String>, watch: bool) -> Self {
        LiveLink {
            url,
            protocol: if watch {
                Protocol::watching()
            } else {
                Protocol::new(token)
            },
            socket: None,
            backoff: Backoff::default(),
            retry_at: None,
            was_connected: false,
            last_sent: f64::NEG_INFINITY,
            ping_after: crate::app::DEFAULT_WATCHDOG_S / 4.0,
            stop_ids: VecDeque::new(),
            control_request: None,
        }
    }

    /// Whether this link only watches.
    pub fn watching(&self) -> bool {
        self.protocol.role == Role::Observe
    }

    /// How often the keep-alive ticker should run (ms): twice per ping interval.
    pub fn tick_ms(&self) -> f64 {
        (self.ping_after * 500.0).clamp(20.0, 1000.0)
    }

    pub fn connect(&mut self, now: f64, app: &mut App) {
        self.retry_at = None;
        match Socket::open(&self.url) {
            Ok(s) => {
                self.socket = Some(s);
                app.connection = Connection::Connecting {
                    attempt: self.backoff.attempt,
                };
            }
            Err(e) => {
                let reason = e.to_string();
                app.say(now, Level::Error, reason.clone());
                app.connection = Connection::Failed { reason };
            }
        }
    }

    pub fn disconnect(&mut self, now: f64, app: &mut App) {
        self.socket = None;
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
        app.connection = Connection::Disconnected;
    }

    fn send_message(&mut self, now: f64, message: &ClientMessage, app: &mut App) -> bool {
        match self.socket.as_ref().filter(|s| s.is_open()) {
            Some(s) => match s.send(message) {
                Ok(()) => {
                    self.last_sent = now;
                    app.last_sent = Some(now);
                    true
                }
                Err(e) => {
                    app.handle(
                        now,
                        RobotInput::Error {
                            message: format!("send failed: {}", crate::dom::js_error(&e)),
                        },
                    );
                    false
                }
            },
            None => false,
        }
    }

    pub fn send(&mut self, now: f64, request: &RobotRequest, app: &mut App) {
        let msg = self.protocol.encode(request);
        if let (RobotRequest::Stop, Some(id), true) = (request, msg.id(), app.stops_pressed > 0) {
            app.stops_pressed -= 1;
            self.stop_ids.push_back(id);
            if self.stop_ids.len() > STOPS_KEPT {
                self.stop_ids.pop_front();
            }
        }
        if self.socket.as_ref().is_some_and(|s| s.is_open()) {
            self.send_message(now, &msg, app);
        } else {
            app.not_sent(now, request, &crate::app::stop::bridge_unreachable());
        }
    }

    /// Asks the bridge for control with `token` (an observer taking over).
    pub fn request_control(
        &mut self,
        now: f64,
        token: &str,
        app: &mut App,
    ) -> Result<(), SocketError> {
        if token.trim().is_empty() {
            return Err(SocketError::NoToken);
        }
        if !self.was_connected {
            return Err(SocketError::NotConnected);
        }
        let msg = self.protocol.request_control(token);
        self.control_request = msg.id();
        self.protocol.token = Some(token.trim().to_string());
        if self.send_message(now, &msg, app) {
            app.say(now, Level::Info, "control requested");
            Ok(())
        } else {
            Err(SocketError::NotConnected)
        }
    }

    pub fn poll(&mut self, now: f64, app: &mut App) {
        let events: Vec<SocketEvent> = match &self.socket {
            Some(s) => s.inbox.borrow_mut().drain(..).collect(),
            None => Vec::new(),
        };
        for e in events {
            if self.socket.is_none() {
                break; // closed by a refusal below: what is left belongs to that socket
            }
            match e {
                SocketEvent::Open => {
                    for m in self.protocol.opening() {
                        self.send_message(now, &m, app);
                    }
                    app.connection = Connection::Greeting {
                        attempt: self.backoff.attempt,
                    };
                }
                SocketEvent::Message(text) => match parse(&text) {
                    Ok(msg) => self.message(now, msg, app),
                    Err(e) => app.say(now, Level::Error, e.to_string()),
                },
                SocketEvent::Error => {}
                SocketEvent::Closed { code, reason } => self.closed(now, code, reason, app),
            }
        }
        // The bridge stops a head whose controller is silent for `watchdog_s`: keep talking
        // (every send counts, a ping after a quiet spell).
        if self.was_connected && now - self.last_sent >= self.ping_after {
            let ping = self.protocol.ping();
            self.send_message(now, &ping, app);
        }
        if self.retry_at.is_some_and(|t| now >= t) {
            self.connect(now, app);
        }
    }

    fn closed(&mut self, now: f64, code: u16, reason: String, app: &mut App) {
        self.socket = None;
        // Taking control is the technician's act, every time: the reconnect only watches.
        self.protocol.link_lost();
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
        app.connection = Connection::Reconnecting {
            attempt,
            retry_at: at,
            reason,
        };
    }

    /// A refusal that retrying cannot fix: the socket is closed now and the reason shown.
    fn refuse(&mut self, now: f64, reason: String, app: &mut App) {
        self.socket = None;
        self.retry_at = None;
        self.was_connected = false;
        app.say(now, Level::Error, reason.clone());
        app.connection = Connection::Failed { reason };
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
            if id.is_some_and(|i| self.stop_ids.contains(&i)) {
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
            if self.stop_ids.contains(i) {
                let answer = if *stop_confirmed {
                    StopAnswer::Stopped
                } else {
                    StopAnswer::Unconfirmed(reason.clone())
                };
                app.on_stop_answer(now, answer);
            }
        }
        if let ServerMessage::Role {
            role: Role::Control,
            ..
        } = &msg
        {
            // Granted. A reconnect still only watches ([`Protocol::link_lost`]).
            self.protocol.role = Role::Control;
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
            self.ping_after = (h.watchdog_s / 4.0).clamp(0.02, 2.0);
            app.on_hello(now, h);
        }
    }
}
