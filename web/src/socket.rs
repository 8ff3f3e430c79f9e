//! The live link's shell: a browser WebSocket carrying out what the sans-IO
//! [`LiveSession`] asks (open, send, close), and feeding it what the socket reports. Socket
//! callbacks only queue events; [`LiveLink::poll`] hands them to the session (on every frame
//! and every keep-alive tick), so every decision happens there, in order.

use crate::app::App;
use crate::live::{LinkOutput, LiveSession, SessionError, SocketEvent};
use crate::robot::RobotRequest;
use headcal_core::protocol::ClientMessage;
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;
use web_sys::{CloseEvent, MessageEvent, WebSocket};

type Handler = Closure<dyn FnMut(web_sys::Event)>;

struct Socket {
    ws: WebSocket,
    inbox: Rc<RefCell<VecDeque<SocketEvent>>>,
    handlers: Vec<(&'static str, Handler)>,
}

impl Socket {
    fn open(url: &str) -> Result<Socket, String> {
        let ws = WebSocket::new(url).map_err(|e| crate::dom::js_error(&e))?;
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

    fn send(&self, message: &ClientMessage) -> Result<(), String> {
        // A closing socket takes a frame without an error and drops it: not for us.
        if self.ws.ready_state() != WebSocket::OPEN {
            return Err(format!(
                "the socket is closing or closed (state {})",
                self.ws.ready_state()
            ));
        }
        let text = serde_json::to_string(message).map_err(|e| e.to_string())?;
        self.ws
            .send_with_str(&text)
            .map_err(|e| crate::dom::js_error(&e))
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

/// One bridge: the session's decisions, carried out on a browser WebSocket.
pub struct LiveLink {
    session: LiveSession,
    socket: Option<Socket>,
}

impl LiveLink {
    /// A link that asks for control with `token` (trimmed), or only watches (`watch`).
    pub fn new(url: String, token: Option<String>, watch: bool) -> Self {
        LiveLink {
            session: LiveSession::new(url, token, watch),
            socket: None,
        }
    }

    /// The bridge's address.
    pub fn url(&self) -> &str {
        self.session.url()
    }

    /// Whether this link only watches.
    pub fn watching(&self) -> bool {
        self.session.watching()
    }

    /// How often the keep-alive ticker should run (ms).
    pub fn tick_ms(&self) -> f64 {
        self.session.tick_ms()
    }

    pub fn connect(&mut self, now: f64, app: &mut App) {
        self.session.connect(now, app);
        self.carry_out(now, app);
    }

    pub fn disconnect(&mut self, now: f64, app: &mut App) {
        self.session.disconnect(now, app);
        self.carry_out(now, app);
    }

    pub fn send(&mut self, now: f64, request: &RobotRequest, app: &mut App) {
        self.session.send(now, request, app);
        self.carry_out(now, app);
    }

    /// Asks the bridge for control with `token` (an observer taking over).
    pub fn request_control(
        &mut self,
        now: f64,
        token: &str,
        app: &mut App,
    ) -> Result<(), SessionError> {
        let asked = self.session.request_control(now, token, app);
        self.carry_out(now, app);
        asked
    }

    /// The socket's news, then the session's timers (ping, reconnect).
    pub fn poll(&mut self, now: f64, app: &mut App) {
        let events: Vec<SocketEvent> = match &self.socket {
            Some(s) => s.inbox.borrow_mut().drain(..).collect(),
            None => Vec::new(),
        };
        for e in events {
            if self.socket.is_none() {
                break; // closed by the session: what is left belongs to that socket
            }
            self.session.handle_event(now, e, app);
            self.carry_out(now, app);
        }
        self.session.handle_timeout(now, app);
        self.carry_out(now, app);
    }

    /// Does what the session asks, until it asks nothing more.
    fn carry_out(&mut self, now: f64, app: &mut App) {
        while let Some(output) = self.session.poll_output() {
            match output {
                LinkOutput::Open(url) => {
                    self.socket = None;
                    match Socket::open(&url) {
                        Ok(s) => self.socket = Some(s),
                        Err(reason) => self.session.open_failed(now, reason, app),
                    }
                }
                LinkOutput::Send(message) => {
                    let sent = match &self.socket {
                        Some(s) => s.send(&message),
                        None => Err("no socket".into()),
                    };
                    if let Err(reason) = sent {
                        self.session.send_failed(now, &message, &reason, app);
                    }
                }
                LinkOutput::Close => self.socket = None,
            }
        }
    }
}
