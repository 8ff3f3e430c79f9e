//! The tokio edge's WebSocket phase: one connection, two tasks over one
//! `tokio_tungstenite::WebSocketStream` split in halves (no lock of ours, no thread).
//!
//! - The reading task feeds every frame to the sans-IO [`headcal_hub::Session`] machine
//!   (hello, token, sizes, the rate limit with `stop` exempt, deadlines) and carries out
//!   what it asks: a place from the admission, messages to the robot thread (a `stop` goes
//!   out the moment its frame is decoded), replies, a close.
//! - The writing task sends the session's replies and the robot thread's messages (its
//!   bounded outbox, [`super::super::hub::Outbox`]). A peer that does not read holds up only this task:
//!   the reading task still gets to the next frame. A write that cannot finish within
//!   [`WRITE_TIMEOUT`] cuts the connection. It also pings the peer every
//!   [`headcal_hub::lease_ping_s`]: a browser answers by itself, even in a hidden tab whose
//!   timers the browser holds back, and the pong keeps the control lease (never a move's
//!   watchdog).

use super::super::Shared;
use super::super::admission::{JoinRefused, Joining, Slot};
use super::super::hub::{Outgoing, ToHub};
use futures_util::{SinkExt, StreamExt};
use headcal_core::protocol::HARD_MAX_MESSAGE_BYTES;
use headcal_hub::session::{Admission, CloseCode as SessionClose, Frame, SessionOutput};
use headcal_hub::{Session as Rules, SessionConfig};
use hyper::upgrade::Upgraded;
use hyper_util::rt::TokioIo;
use std::borrow::Cow;
use std::net::{Shutdown, TcpStream};
use std::sync::Arc;
use std::sync::mpsc::Sender;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use tokio_tungstenite::WebSocketStream;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::protocol::frame::coding::CloseCode;
use tokio_tungstenite::tungstenite::protocol::{CloseFrame, Role as WsRole, WebSocketConfig};

/// Messages the robot thread may queue for one client before it counts as too slow.
pub const OUTBOX_CAPACITY: usize = 4096;
/// How long one write may take before the peer counts as gone (it stopped reading).
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(5);
/// After our close frame, how long the peer has to answer it before the socket is cut.
const CLOSE_LINGER: Duration = Duration::from_millis(500);
/// After the robot thread's close frame, the same.
const HUB_CLOSE_LINGER: Duration = Duration::from_secs(1);
/// The WebSocket's initial read buffer (bytes).
const READ_BUFFER: usize = 8 * 1024;
/// Messages written before one flush, when many are queued.
const BATCH: usize = 64;

/// What the reading task hands the writing task.
enum Item {
    Reply(String),
    /// Write out what tungstenite queued by itself (a pong, the answer to a close frame).
    Flush,
    /// The lease's ping (the writing task's own timer).
    Ping,
    Close(CloseCode, Cow<'static, str>),
}

/// Serves connection `id`'s WebSocket phase to its end; `kill` is a handle on its socket
/// (to cut it, and for the robot thread to cut it).
pub async fn serve(
    id: u64,
    upgraded: Upgraded,
    kill: TcpStream,
    shared: Arc<Shared>,
    hub: Sender<ToHub>,
) {
    let started = Instant::now();
    // A small read buffer: tungstenite's default (128 KiB) is most of an idle
    // connection's memory; frames still grow it as they need.
    let config = WebSocketConfig::default()
        .read_buffer_size(READ_BUFFER)
        .max_message_size(Some(HARD_MAX_MESSAGE_BYTES))
        .max_frame_size(Some(HARD_MAX_MESSAGE_BYTES));
    let ws = WebSocketStream::from_raw_socket(TokioIo::new(upgraded), WsRole::Server, Some(config))
        .await;
    let (sink, mut stream) = ws.split();
    let (out_tx, out_rx) = mpsc::channel(OUTBOX_CAPACITY);
    let (item_tx, item_rx) = mpsc::unbounded_channel();
    let writer_kill = kill.try_clone().ok();
    let (shared_token, limits) = (shared.options.token.clone(), shared.options.limits);
    let ping = Duration::from_secs_f64(headcal_hub::lease_ping_s(&limits));
    let writer = tokio::spawn(write_loop(sink, item_rx, out_rx, writer_kill, ping));
    let d = shared.deadlines;
    let mut session = Session {
        id,
        shared,
        hub,
        items: item_tx,
        out: Some(out_tx),
        socket: kill.try_clone().ok(),
        rules: Rules::new(
            SessionConfig {
                token: shared_token,
                limits,
                hello_s: d.hello.as_secs_f64(),
                observer_idle_s: d.observer_idle.as_secs_f64(),
            },
            0.0,
        ),
        started,
        closing: None,
    };
    loop {
        let wake = match (session.closing, session.rules.poll_timeout()) {
            (Some(linger), _) => Some(linger),
            (None, Some((t, _))) => Duration::try_from_secs_f64(t.max(0.0))
                .ok()
                .and_then(|d| started.checked_add(d)),
            (None, None) => None,
        };
        let next = match wake {
            Some(at) => tokio::time::timeout_at(tokio::time::Instant::from_std(at), stream.next())
                .await
                .ok(),
            None => Some(stream.next().await),
        };
        let Some(next) = next else {
            // A deadline: the linger is over, or the session machine closes.
            if session.closing.is_some() {
                break;
            }
            let now = session.now();
            session.rules.handle_timeout(now);
            session.carry_out();
            continue;
        };
        match next {
            Some(Ok(Message::Close(_))) => {
                // tungstenite has queued the answering close frame: out it goes, and done.
                let _ = session.items.send(Item::Flush);
                break;
            }
            Some(Ok(message)) => {
                if session.closing.is_some() {
                    continue;
                }
                if matches!(message, Message::Ping(_)) {
                    let _ = session.items.send(Item::Flush);
                }
                let now = session.now();
                let frame = match &message {
                    Message::Text(t) => Frame::Text(t.as_str()),
                    Message::Binary(_) => Frame::Binary,
                    _ => Frame::Control,
                };
                session.rules.handle_frame(now, frame);
                session.carry_out();
            }
            Some(Err(tokio_tungstenite::tungstenite::Error::Capacity(_))) => {
                session.close(CloseCode::Size, "frame over the hard size limit".into());
            }
            Some(Err(_)) | None => {
                if session.closing.is_none() && session.evicted() {
                    session.close(
                        CloseCode::Again,
                        "the bridge has too many connections waiting for a hello; this one waited longest"
                            .into(),
                    );
                    continue;
                }
                break;
            }
        }
    }
    session.leave();
    drop(session);
    // The writer ends once the reader's channel and the robot thread's outbox are gone;
    // it has at most the write timeout to send what it holds.
    let _ = tokio::time::timeout(WRITE_TIMEOUT, writer).await;
    let _ = kill.shutdown(Shutdown::Both);
}

/// The reading task's state: the session machine and what it needs to carry out.
struct Session {
    id: u64,
    shared: Arc<Shared>,
    hub: Sender<ToHub>,
    items: mpsc::UnboundedSender<Item>,
    /// Handed to the robot thread at the hello.
    out: Option<mpsc::Sender<Outgoing>>,
    /// Handed to the robot thread at the hello, to cut the connection.
    socket: Option<TcpStream>,
    rules: Rules,
    started: Instant,
    /// Our close frame went out: the end, at the latest, of the peer's time to answer.
    closing: Option<Instant>,
}

impl Session {
    fn now(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    fn evicted(&self) -> bool {
        self.shared.door().admission.slot(self.id) == Some(Slot::Evicted)
    }

    fn close(&mut self, code: CloseCode, why: Cow<'static, str>) {
        if self.closing.is_none() {
            let _ = self.items.send(Item::Close(code, why));
            self.closing = Some(Instant::now() + CLOSE_LINGER);
        }
    }

    fn leave(&mut self) {
        if self.rules.joined() {
            let _ = self.hub.send(ToHub::Leave { session: self.id });
        }
    }

    /// Does what the session machine asks, until it asks nothing more.
    fn carry_out(&mut self) {
        while let Some(output) = self.rules.poll_output() {
            match output {
                SessionOutput::Reply(m) => {
                    if let Ok(s) = serde_json::to_string(&m) {
                        let _ = self.items.send(Item::Reply(s));
                    }
                }
                SessionOutput::Heard => {
                    let _ = self.hub.send(ToHub::Heard { session: self.id });
                }
                SessionOutput::Alive => {
                    let _ = self.hub.send(ToHub::Alive { session: self.id });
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
                    self.close(code, reason.into());
                }
            }
        }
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
            out,
            socket,
        });
        if sent.is_err() {
            return Admission::ShuttingDown;
        }
        Admission::Admitted
    }
}

type Sink = futures_util::stream::SplitSink<WebSocketStream<TokioIo<Upgraded>>, Message>;

/// Writes the session's replies and the robot thread's messages, in batches, until both
/// are gone, a close frame went out, or a write fails or times out (then the socket is
/// cut: the reading task wakes and ends).
async fn write_loop(
    mut sink: Sink,
    mut items: mpsc::UnboundedReceiver<Item>,
    mut hub: mpsc::Receiver<Outgoing>,
    kill: Option<TcpStream>,
    ping_every: Duration,
) {
    let cut = |kill: &Option<TcpStream>| {
        if let Some(k) = kill {
            let _ = k.shutdown(Shutdown::Both);
        }
    };
    let (mut items_open, mut hub_open) = (true, true);
    let mut ping = tokio::time::interval_at(tokio::time::Instant::now() + ping_every, ping_every);
    ping.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    while items_open || hub_open {
        let first = tokio::select! {
            biased;
            i = items.recv(), if items_open => match i {
                Some(i) => Some(Err(i)),
                None => { items_open = false; None }
            },
            o = hub.recv(), if hub_open => match o {
                Some(o) => Some(Ok(o)),
                None => { hub_open = false; None }
            },
            _ = ping.tick() => Some(Err(Item::Ping)),
        };
        let Some(mut next) = first else { continue };
        let mut closed = None;
        for n in 1.. {
            let message = match next {
                Err(Item::Reply(s)) => Some(Message::text(s)),
                Err(Item::Flush) => None,
                Err(Item::Ping) => Some(Message::Ping(Default::default())),
                Err(Item::Close(code, why)) => {
                    closed = Some(CLOSE_LINGER);
                    Some(close_frame(code, &why))
                }
                Ok(Outgoing::Text(t)) => Some(Message::text(&*t)),
                Ok(Outgoing::Close(why)) => {
                    closed = Some(HUB_CLOSE_LINGER);
                    Some(close_frame(CloseCode::Away, why))
                }
            };
            if let Some(message) = message {
                match tokio::time::timeout(WRITE_TIMEOUT, sink.feed(message)).await {
                    Ok(Ok(())) => {}
                    // A peer that does not read: cut at once.
                    Err(_) => return cut(&kill),
                    // tungstenite refuses data after a close frame: what it holds (the
                    // answer to the peer's close) goes out first.
                    Ok(Err(_)) => {
                        let _ = tokio::time::timeout(WRITE_TIMEOUT, sink.flush()).await;
                        return cut(&kill);
                    }
                }
            }
            if closed.is_some() || n >= BATCH {
                break;
            }
            next = match items.try_recv() {
                Ok(i) => Err(i),
                Err(_) => match hub.try_recv() {
                    Ok(o) => Ok(o),
                    Err(_) => break,
                },
            };
        }
        match tokio::time::timeout(WRITE_TIMEOUT, sink.flush()).await {
            Ok(Ok(())) => {}
            Err(_) => return cut(&kill),
            // The split sink reports the error of the message it held (data after the
            // peer's close frame, which tungstenite refuses) before it flushes: flush again,
            // so that what tungstenite holds (the answer to that close) goes out.
            Ok(Err(_)) => {
                let _ = tokio::time::timeout(WRITE_TIMEOUT, sink.flush()).await;
                return cut(&kill);
            }
        }
        if let Some(linger) = closed {
            // Nothing follows a close frame; the peer has `linger` to answer it (the
            // reading task ends when it does, and drops its sender).
            let _ =
                tokio::time::timeout(linger, async { while items.recv().await.is_some() {} }).await;
            return cut(&kill);
        }
    }
}

fn close_frame(code: CloseCode, why: &str) -> Message {
    let mut end = why.len().min(120);
    while !why.is_char_boundary(end) {
        end -= 1;
    }
    Message::Close(Some(CloseFrame {
        code,
        reason: why[..end].to_string().into(),
    }))
}
