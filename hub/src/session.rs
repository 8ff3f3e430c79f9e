//! One connection's rules, as a sans-IO machine beside the [`crate::Hub`]: the hello first
//! (within its deadline, at the protocol's version), the control token (checked here and
//! only here: at the hello and at `request_control`), frame sizes and JSON that parses, the
//! message rate with `stop` exempt, an observer's idle timeout, and how often the hub hears
//! of frames that carry nothing for it.
//!
//! Time is the caller's (seconds, any origin, never going back); nothing here reads a clock
//! or touches a socket. A shell feeds it what arrives ([`Session::handle_frame`]) and the
//! time ([`Session::handle_timeout`] at [`Session::poll_timeout`]), says what the admission
//! decided of a hello ([`Session::admitted`]), and carries out what it asks
//! ([`Session::poll_output`]).

use headcal_core::protocol::SessionLimits;
use headcal_core::protocol::{ClientMessage, ErrorCode, PROTOCOL_VERSION, Role, ServerMessage};
use std::collections::VecDeque;

/// Compares a presented token with the real one in time independent of where they differ.
pub fn token_matches(presented: Option<&str>, token: &str) -> bool {
    let Some(p) = presented else { return false };
    let (a, b) = (p.as_bytes(), token.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// How often at most (seconds) the hub is told of frames that reach it not as messages
/// (valid messages feed its watchdog anyway).
pub const HEARD_EVERY_S: f64 = 0.05;
/// Hellos with a wrong token before the connection is closed.
pub const MAX_BAD_HELLOS: u32 = 3;
/// The longest client name kept (characters).
pub const MAX_CLIENT_NAME: usize = 100;

/// A connection's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionConfig {
    /// The control token.
    pub token: String,
    /// Sizes and the message rate.
    pub limits: SessionLimits,
    /// From the WebSocket upgrade to an accepted hello (seconds).
    pub hello_s: f64,
    /// An observer that sends nothing for this long is closed (seconds).
    pub observer_idle_s: f64,
}

/// A WebSocket frame as it matters here.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Frame<'a> {
    /// A text frame: a protocol message, or not.
    Text(&'a str),
    /// A binary frame: not part of the protocol.
    Binary,
    /// A ping or a pong: a sign of life, nothing more.
    Control,
}

/// How the shell must close the connection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CloseCode {
    /// The client broke a rule (1008).
    Policy,
    /// Try again later (1013).
    Again,
    /// The server is going away (1001).
    Away,
}

/// What the session asks of its shell.
#[derive(Clone, Debug, PartialEq)]
#[expect(
    clippy::large_enum_variant,
    reason = "outputs are polled and dropped one at a time, as the protocol's own messages"
)]
pub enum SessionOutput {
    /// Send this to the client (this connection only).
    Reply(ServerMessage),
    /// The hello is accepted by this session's rules: ask the admission for a place (as a
    /// controller when `want_control`, whose token was checked), and answer with
    /// [`Session::admitted`]. Once admitted, the hub is told: [`crate::Hub::join`].
    Join {
        /// The client's name, cut to [`MAX_CLIENT_NAME`] characters.
        client: String,
        /// It asked for control, with the right token.
        want_control: bool,
    },
    /// A message for the hub ([`crate::Hub::handle`]); a `stop` is never held back.
    Hub(ClientMessage),
    /// A message arrived: feed the hub's watchdog and the control lease
    /// ([`crate::Hub::heard`]).
    Heard,
    /// A ping or pong arrived (the connection is alive): feed the control lease only
    /// ([`crate::Hub::alive`]).
    Alive,
    /// Close the connection (a close frame with this code and reason, then the end).
    Close {
        /// The close code.
        code: CloseCode,
        /// Why, for the close frame.
        reason: String,
    },
}

/// Why the admission refused a hello ([`Session::admitted`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Admission {
    /// A place was given.
    Admitted,
    /// No place of this kind is free: the words say which limit.
    Full(String),
    /// This connection's place was given to a newer one while it waited.
    Evicted,
    /// The server is shutting down.
    ShuttingDown,
}

/// A token bucket: `rate` messages per second sustained, bursts up to `2 * rate`.
#[derive(Clone, Debug, PartialEq)]
pub struct RateLimiter {
    rate: f64,
    capacity: f64,
    tokens: f64,
    last: f64,
}

impl RateLimiter {
    /// A full bucket at time `now` (a rate that is not positive is 1 per second).
    pub fn new(rate: f64, now: f64) -> Self {
        let rate = if rate.is_finite() && rate > 0.0 {
            rate
        } else {
            1.0
        };
        RateLimiter {
            rate,
            capacity: 2.0 * rate,
            tokens: 2.0 * rate,
            last: now,
        }
    }

    /// Whether one more message is allowed at `now`.
    pub fn allow(&mut self, now: f64) -> bool {
        let dt = (now - self.last).max(0.0);
        self.last = self.last.max(now);
        self.tokens = (self.tokens + dt * self.rate).min(self.capacity);
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

/// Where the session is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Waiting for a hello.
    Hello,
    /// A hello asked the admission for a place.
    Joining(Role),
    /// Joined, as this role.
    Joined(Role),
    /// Closing: nothing more is taken.
    Closed,
}

/// One connection's rules (see the module docs).
#[derive(Debug)]
pub struct Session {
    config: SessionConfig,
    phase: Phase,
    bad_hellos: u32,
    /// The admission gave it a place: the hub knows it.
    admitted: bool,
    limiter: RateLimiter,
    started: f64,
    last_frame: f64,
    last_heard: f64,
    last_alive: f64,
    out: VecDeque<SessionOutput>,
}

impl Session {
    /// A connection upgraded at `now`.
    pub fn new(config: SessionConfig, now: f64) -> Self {
        Session {
            limiter: RateLimiter::new(config.limits.max_messages_per_s, now),
            config,
            phase: Phase::Hello,
            bad_hellos: 0,
            admitted: false,
            started: now,
            last_frame: now,
            last_heard: f64::NEG_INFINITY,
            last_alive: f64::NEG_INFINITY,
            out: VecDeque::new(),
        }
    }

    /// The next thing to do.
    #[must_use]
    pub fn poll_output(&mut self) -> Option<SessionOutput> {
        self.out.pop_front()
    }

    /// Whether the hub knows this session (it was admitted): at its end the shell tells
    /// the hub ([`crate::Hub::leave`]).
    pub fn joined(&self) -> bool {
        self.admitted
    }

    /// When [`Session::handle_timeout`] must be called, and the close reason then: the
    /// hello's deadline, an observer's idle timeout; `None` for a client that proved the
    /// token (at its hello or by `request_control`): the hub's lease holds a controller.
    pub fn poll_timeout(&self) -> Option<(f64, String)> {
        match self.phase {
            Phase::Hello | Phase::Joining(_) => Some((
                self.started + self.config.hello_s,
                format!("no hello within {} s", self.config.hello_s),
            )),
            Phase::Joined(Role::Observe) => Some((
                self.last_frame + self.config.observer_idle_s,
                format!(
                    "an observer silent for {} s is closed: send something (a ping will do) \
                     more often",
                    self.config.observer_idle_s
                ),
            )),
            Phase::Joined(Role::Control) | Phase::Closed => None,
        }
    }

    /// Time passes: a deadline that is due closes the session.
    pub fn handle_timeout(&mut self, now: f64) {
        if let Some((deadline, reason)) = self.poll_timeout()
            && now >= deadline
        {
            self.close(CloseCode::Policy, reason);
        }
    }

    /// A frame arrived at `now`.
    pub fn handle_frame(&mut self, now: f64, frame: Frame<'_>) {
        if self.phase == Phase::Closed {
            return;
        }
        if !matches!(self.phase, Phase::Joined(_)) && now >= self.started + self.config.hello_s {
            return self.close(CloseCode::Policy, "no hello in time".into());
        }
        self.last_frame = now;
        // A ping or pong proves the connection alive, not the client's code: a browser
        // answers the bridge's pings by itself, even in a hidden tab whose timers are held
        // back. It keeps the control lease, never the watchdog of a move.
        let control = frame == Frame::Control;
        let last = if control {
            &mut self.last_alive
        } else {
            &mut self.last_heard
        };
        if matches!(self.phase, Phase::Joined(_)) && now - *last >= HEARD_EVERY_S {
            // Telling the hub at most every HEARD_EVERY_S keeps a flood of frames from
            // flooding it too.
            *last = now;
            self.out.push_back(if control {
                SessionOutput::Alive
            } else {
                SessionOutput::Heard
            });
        }
        let text = match frame {
            Frame::Text(t) => t,
            Frame::Binary => {
                return self.error(
                    None,
                    ErrorCode::BadMessage,
                    "binary frames are not part of the protocol: send JSON text".into(),
                );
            }
            Frame::Control => return,
        };
        let max = self.config.limits.max_message_bytes;
        if text.len() > max {
            // Not even looked into.
            return self.error(
                None,
                ErrorCode::TooLarge,
                format!(
                    "message of {} bytes is over the limit of {max} bytes",
                    text.len()
                ),
            );
        }
        // Parsed before the rate is checked: a `stop` is exempt from it (a STOP is never
        // lost), whatever else the client sent.
        let parsed: Result<ClientMessage, _> = serde_json::from_str(text);
        let is_stop = matches!(parsed, Ok(ClientMessage::Stop { .. }));
        if !is_stop && !self.limiter.allow(now) {
            return self.error(
                request_id(text),
                ErrorCode::RateLimited,
                format!(
                    "over {} messages per second: message dropped",
                    self.config.limits.max_messages_per_s
                ),
            );
        }
        let message = match parsed {
            Ok(m) => m,
            Err(e) => {
                return self.error(
                    request_id(text),
                    ErrorCode::BadMessage,
                    format!("not a valid message: {e}"),
                );
            }
        };
        match message {
            ClientMessage::Hello {
                version,
                client,
                role,
                token,
            } => self.hello(version, client, role, token.as_deref()),
            other if !matches!(self.phase, Phase::Joined(_)) => {
                self.error(other.id(), ErrorCode::NoHello, "send a hello first".into())
            }
            ClientMessage::RequestControl { id, token }
                if !token_matches(Some(&token), &self.config.token) =>
            {
                self.error(Some(id), ErrorCode::Unauthorized, "wrong token".into())
            }
            other => {
                if let (ClientMessage::RequestControl { .. }, Phase::Joined(_)) =
                    (&other, self.phase)
                {
                    // The token is right: the hub grants it if control is free.
                    self.phase = Phase::Joined(Role::Control);
                }
                self.out.push_back(SessionOutput::Hub(other));
            }
        }
    }

    /// The admission's answer to [`SessionOutput::Join`], at `now`.
    pub fn admitted(&mut self, now: f64, answer: Admission) {
        let Phase::Joining(role) = self.phase else {
            return;
        };
        match answer {
            Admission::Admitted => {
                self.phase = Phase::Joined(role);
                self.admitted = true;
                self.last_frame = now;
                self.last_heard = now;
            }
            Admission::Full(why) => {
                self.error(
                    None,
                    ErrorCode::TooManyClients,
                    format!("{why}: try again later"),
                );
                self.close(CloseCode::Again, "too many clients".into());
            }
            Admission::ShuttingDown => {
                self.close(CloseCode::Away, "the bridge is shutting down".into())
            }
            Admission::Evicted => self.close(
                CloseCode::Again,
                "the bridge has too many connections waiting for a hello; this one waited \
                 longest"
                    .into(),
            ),
        }
    }

    fn hello(&mut self, version: u32, client: String, role: Role, token: Option<&str>) {
        if self.phase != Phase::Hello {
            return self.error(
                None,
                ErrorCode::NoHello,
                "hello was already accepted".into(),
            );
        }
        if version != PROTOCOL_VERSION {
            return self.error(
                None,
                ErrorCode::UnsupportedVersion,
                format!("this bridge speaks protocol version {PROTOCOL_VERSION}, not {version}"),
            );
        }
        if role == Role::Control && !token_matches(token, &self.config.token) {
            self.bad_hellos += 1;
            self.error(
                None,
                ErrorCode::Unauthorized,
                "control needs the token printed by `headcal serve`".into(),
            );
            if self.bad_hellos >= MAX_BAD_HELLOS {
                self.close(CloseCode::Policy, "too many bad tokens".into());
            }
            return;
        }
        self.phase = Phase::Joining(role);
        self.out.push_back(SessionOutput::Join {
            client: client.chars().take(MAX_CLIENT_NAME).collect(),
            want_control: role == Role::Control,
        });
    }

    fn error(&mut self, id: Option<u64>, code: ErrorCode, message: String) {
        self.out
            .push_back(SessionOutput::Reply(ServerMessage::Error {
                id,
                code,
                message,
            }));
    }

    fn close(&mut self, code: CloseCode, reason: String) {
        if self.phase == Phase::Closed {
            return;
        }
        self.phase = Phase::Closed;
        self.out.push_back(SessionOutput::Close { code, reason });
    }
}

/// The `id` of a message that did not parse as a whole, when it has a readable one.
fn request_id(text: &str) -> Option<u64> {
    serde_json::from_str::<serde_json::Value>(text)
        .ok()?
        .get("id")?
        .as_u64()
}
