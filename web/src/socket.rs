//! The live link: a browser WebSocket to `headcal serve`, with reconnect and backoff.
//!
//! Socket callbacks only queue events; [`LiveLink::poll`] handles them once per frame, so
//! all state changes happen in one place, in order, on the frame loop.

use crate::app::{App, Connection, Level};
use crate::live::{Backoff, Protocol, parse};
use crate::robot::{RobotInput, RobotRequest};
use headcal_core::protocol::{ErrorCode, ServerMessage};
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

struct Socket {
    ws: WebSocket,
    inbox: Rc<RefCell<VecDeque<SocketEvent>>>,
    _handlers: Vec<Closure<dyn FnMut(web_sys::Event)>>,
}

impl Socket {
    fn open(url: &str) -> Result<Socket, String> {
        let ws = WebSocket::new(url)
            .map_err(|e| format!("cannot open {url}: {}", crate::dom::js_error(&e)))?;
        let inbox: Rc<RefCell<VecDeque<SocketEvent>>> = Rc::default();
        let mut handlers = Vec::new();
        let mut on = |name: &str, f: Box<dyn FnMut(web_sys::Event)>| {
            let c = Closure::wrap(f);
            let _ = ws.add_event_listener_with_callback(name, c.as_ref().unchecked_ref());
            handlers.push(c);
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
            _handlers: handlers,
        })
    }

    fn is_open(&self) -> bool {
        self.ws.ready_state() == WebSocket::OPEN
    }
}

impl Drop for Socket {
    fn drop(&mut self) {
        let _ = self.ws.close();
    }
}

/// One bridge, reconnected until the technician disconnects or the bridge refuses us.
pub struct LiveLink {
    pub url: String,
    protocol: Protocol,
    socket: Option<Socket>,
    backoff: Backoff,
    retry_at: Option<f64>,
    /// A refusal that retrying cannot fix (bad token, wrong protocol version).
    fatal: Option<String>,
    was_connected: bool,
    last_ping: f64,
}

impl LiveLink {
    pub fn new(url: String, token: Option<String>) -> Self {
        LiveLink {
            url,
            protocol: Protocol::new(token),
            socket: None,
            backoff: Backoff::default(),
            retry_at: None,
            fatal: None,
            was_connected: false,
            last_ping: 0.0,
        }
    }

    pub fn connect(&mut self, now: f64, app: &mut App) {
        self.retry_at = None;
        self.fatal = None;
        match Socket::open(&self.url) {
            Ok(s) => {
                self.socket = Some(s);
                app.connection = Connection::Connecting {
                    attempt: self.backoff.attempt,
                };
            }
            Err(e) => {
                app.say(now, Level::Error, e.clone());
                app.connection = Connection::Failed { reason: e };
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

    pub fn send(&mut self, now: f64, request: &RobotRequest, app: &mut App) {
        let msg = self.protocol.encode(request);
        let text = serde_json::to_string(&msg).unwrap_or_default();
        match self.socket.as_ref().filter(|s| s.is_open()) {
            Some(s) => {
                if let Err(e) = s.ws.send_with_str(&text) {
                    app.handle(
                        now,
                        RobotInput::Error {
                            message: format!("send failed: {}", crate::dom::js_error(&e)),
                        },
                    );
                }
            }
            None => app.handle(
                now,
                RobotInput::Error {
                    message: format!("not connected: {request:?} was not sent"),
                },
            ),
        }
    }

    pub fn poll(&mut self, now: f64, app: &mut App) {
        let events: Vec<SocketEvent> = match &self.socket {
            Some(s) => s.inbox.borrow_mut().drain(..).collect(),
            None => Vec::new(),
        };
        for e in events {
            match e {
                SocketEvent::Open => {
                    for m in self.protocol.opening() {
                        if let Some(s) = &self.socket {
                            let _ =
                                s.ws.send_with_str(&serde_json::to_string(&m).unwrap_or_default());
                        }
                    }
                }
                SocketEvent::Message(text) => match parse(&text) {
                    Ok(msg) => self.message(now, msg, app),
                    Err(e) => app.say(now, Level::Error, e),
                },
                SocketEvent::Error => {}
                SocketEvent::Closed { code, reason } => {
                    self.socket = None;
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
                    if let Some(f) = self.fatal.clone() {
                        app.connection = Connection::Failed { reason: f };
                    } else {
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
                }
            }
        }
        // The bridge stops a head whose controller is silent for a second: keep talking.
        if self.was_connected && now - self.last_ping > 0.3 {
            self.last_ping = now;
            let ping = self.protocol.ping();
            if let Some(s) = self.socket.as_ref().filter(|s| s.is_open()) {
                let _ =
                    s.ws.send_with_str(&serde_json::to_string(&ping).unwrap_or_default());
            }
        }
        if self.retry_at.is_some_and(|t| now >= t) {
            self.connect(now, app);
        }
    }

    fn message(&mut self, now: f64, msg: ServerMessage, app: &mut App) {
        if let ServerMessage::Error {
            code: ErrorCode::Unauthorized | ErrorCode::UnsupportedVersion,
            message,
            ..
        } = &msg
        {
            self.fatal = Some(format!("refused by the bridge: {message}"));
        }
        if matches!(msg, ServerMessage::Hello { .. }) {
            self.backoff.reset();
            self.was_connected = true;
        }
        if let Some(input) = self.protocol.decode(msg) {
            app.handle(now, input);
        }
    }
}
