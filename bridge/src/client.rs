//! A blocking client of the bridge protocol, and the calibration driver over it: the core's
//! [`Calibration`] state machine with the bridge as its robot (`headcal calibrate
//! --connect`). The robot's description in the bridge's hello configures the method, so the
//! same command works for any robot behind any bridge. `ws://` and `wss://` (TLS, see
//! [`crate::client_stream`]).

use crate::client_stream::{ClientStream, Trust, TrustError};
use headcal_core::presets::ImuPreset;
use headcal_core::procedure::{LinkDriver, LinkReply, LinkRequest, LinkStop};
use headcal_core::protocol::{
    ClientMessage, ErrorCode, PROTOCOL_VERSION, RobotDescription, Role, ServerMessage,
    SessionLimits, StatusState,
};
use headcal_core::{Calibration, CalibrationReport, Event, Joints, Method, MethodConfig};
use std::collections::VecDeque;
use std::io::ErrorKind;
use std::net::{TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

/// The bridge's answer to a `stop` ([`BridgeClient::stop`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StopAnswer {
    /// Whether the robot took the stop; `false`: the head's state is unknown (the robot
    /// link is lost, or the robot did not confirm the stop in time).
    pub confirmed: bool,
    /// The bridge's words.
    pub reason: String,
}

impl StopAnswer {
    /// The line to show an operator for an unconfirmed stop, in red when `color` (a
    /// terminal); `None` for a confirmed one.
    pub fn warning(&self, color: bool) -> Option<String> {
        if self.confirmed {
            return None;
        }
        let text = format!(
            "STOP NOT CONFIRMED: {}. The head may still move: check it, and stop it at the robot",
            self.reason
        );
        Some(if color {
            format!("\x1b[1;31m{text}\x1b[0m")
        } else {
            text
        })
    }
}

/// Sends the `stop` a calibration owes the robot and, when the robot did not take it, says
/// so on stderr (in red on a terminal). A stop that fails altogether (the bridge is gone)
/// is said too; the run's own error is the one returned.
fn stop_and_tell(client: &mut BridgeClient) {
    use std::io::IsTerminal;
    let color = std::io::stderr().is_terminal();
    match client.stop() {
        Ok(answer) => {
            if let Some(line) = answer.warning(color) {
                eprintln!("headcal: {line}");
            }
        }
        Err(e) => {
            let answer = StopAnswer {
                confirmed: false,
                reason: format!("the stop got no answer: {e}"),
            };
            if let Some(line) = answer.warning(color) {
                eprintln!("headcal: {line}");
            }
        }
    }
}

/// Why talking to a bridge failed.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The URL is not `ws://host:port/path` or `wss://…`, or the host cannot be reached.
    #[error("cannot connect to {url}: {message}")]
    Connect { url: String, message: String },
    /// A `wss://` URL whose TLS cannot be set up (the trusted certificates, the host name,
    /// a certificate not trusted).
    #[error(transparent)]
    Trust(#[from] TrustError),
    /// The WebSocket failed (the bridge closed, the network broke). Said in one sentence:
    /// tungstenite's error is not chained as a source, whose own sources repeat it.
    #[error("connection to the bridge failed: {}", ws_reason(.0))]
    WebSocket(tungstenite::Error),
    /// The bridge refused a request.
    #[error("the bridge refused: {code:?}: {message}")]
    Refused { code: ErrorCode, message: String },
    /// The bridge sent something this client does not expect (a version mismatch, a bug).
    #[error("unexpected answer from the bridge: {0}")]
    Protocol(String),
    /// No answer in time.
    #[error("no answer from the bridge within {0:?}")]
    Timeout(Duration),
}

impl From<tungstenite::Error> for ClientError {
    fn from(e: tungstenite::Error) -> Self {
        ClientError::WebSocket(e)
    }
}

/// Why a WebSocket failed, once (tungstenite's `Display` of an error and of its source say
/// the same thing again).
fn ws_reason(e: &tungstenite::Error) -> String {
    use tungstenite::Error as E;
    use tungstenite::error::ProtocolError as P;
    match e {
        E::Protocol(P::ResetWithoutClosingHandshake) => {
            "the bridge went away without closing the connection (was it stopped?)".into()
        }
        E::Io(io)
            if matches!(
                io.kind(),
                ErrorKind::ConnectionReset
                    | ErrorKind::ConnectionAborted
                    | ErrorKind::BrokenPipe
                    | ErrorKind::UnexpectedEof
            ) =>
        {
            format!("the bridge went away ({io}; was it stopped?)")
        }
        E::ConnectionClosed | E::AlreadyClosed => "the bridge closed the connection".into(),
        E::Protocol(p) => format!("WebSocket protocol error: {p}"),
        E::Io(io) => io.to_string(),
        other => other.to_string(),
    }
}

/// What the bridge said in its hello.
#[derive(Clone, Debug)]
pub struct Session {
    pub session: String,
    pub robot: RobotDescription,
    pub role: Role,
    pub limits: SessionLimits,
    pub zero: Joints,
    /// The IMU preset the bridge's robot names, if any.
    pub imu_preset: Option<ImuPreset>,
}

/// Called with a `status` message's state and text.
pub type StatusHook = Box<dyn FnMut(StatusState, &str)>;

/// How often a client pings while it waits on a move, for a bridge whose watchdog stops
/// the head after `watchdog_s` of silence: three times per watchdog period, but never more
/// than a quarter of the bridge's message rate (nor more often than every 20 ms).
pub fn ping_interval(limits: &SessionLimits) -> Duration {
    let floor = (4.0 / limits.max_messages_per_s.max(1.0)).max(0.02);
    Duration::from_secs_f64((limits.watchdog_s / 3.0).max(floor))
}

/// How long a client may stay silent before it pings anyway: a bridge closes observers that
/// say nothing for its `--observer-idle`, which `headcal serve` keeps at 1 s and two
/// watchdog periods or more.
pub fn keepalive_interval(limits: &SessionLimits) -> Duration {
    Duration::from_secs_f64(limits.watchdog_s.clamp(0.1, 20.0))
}

/// One connection to a bridge.
pub struct BridgeClient {
    ws: WebSocket<ClientStream>,
    next_id: u64,
    pub session: Session,
    /// Messages received while waiting for something else, oldest first.
    pending: VecDeque<ServerMessage>,
    /// Called with every `status` (stalls, watchdog) while waiting.
    pub on_status: Option<StatusHook>,
    /// When this client last sent something (for the keep-alive ping).
    last_sent: Instant,
}

impl BridgeClient {
    /// Connects (`ws://`, or `wss://` trusting `trust`), says hello and waits for the
    /// bridge's hello.
    pub fn connect(
        url: &str,
        role: Role,
        token: Option<&str>,
        trust: &Trust,
    ) -> Result<Self, ClientError> {
        let fail = |m: String| ClientError::Connect {
            url: url.to_string(),
            message: m,
        };
        let request = url.into_client_request().map_err(|e| fail(e.to_string()))?;
        let uri = request.uri();
        let tls = match uri.scheme_str() {
            Some("ws") => false,
            Some("wss") => true,
            _ => return Err(fail("only ws:// and wss:// URLs are supported".into())),
        };
        let host = uri
            .host()
            .ok_or_else(|| fail("no host".into()))?
            .trim_matches(['[', ']'])
            .to_string();
        let port = uri.port_u16().unwrap_or(if tls { 443 } else { 80 });
        let addr = (host.as_str(), port)
            .to_socket_addrs()
            .map_err(|e| fail(e.to_string()))?
            .next()
            .ok_or_else(|| fail("host has no address".into()))?;
        let stream = TcpStream::connect_timeout(&addr, Duration::from_secs(5))
            .map_err(|e| fail(e.to_string()))?;
        let _ = stream.set_nodelay(true);
        // The handshakes (TLS's, then the upgrade) must not wait forever either.
        let _ = stream.set_read_timeout(Some(Duration::from_secs(10)));
        let stream = if tls {
            ClientStream::tls(stream, &host, trust.config()?)?
        } else {
            ClientStream::Plain(stream)
        };
        let (ws, _) =
            tungstenite::client(request, stream).map_err(|e| match rejected_certificate(&e) {
                Some(why) => ClientError::Trust(TrustError::Rejected(why)),
                None => fail(e.to_string()),
            })?;
        let mut client = BridgeClient {
            ws,
            next_id: 1,
            session: Session {
                session: String::new(),
                robot: placeholder_robot(),
                role: Role::Observe,
                limits: SessionLimits::default(),
                zero: Joints::ZERO,
                imu_preset: None,
            },
            pending: VecDeque::new(),
            on_status: None,
            last_sent: Instant::now(),
        };
        client.send(&ClientMessage::Hello {
            version: PROTOCOL_VERSION,
            client: format!("headcal-cli {}", env!("CARGO_PKG_VERSION")),
            role,
            token: token.map(str::to_string),
        })?;
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            match client.recv_until(deadline)? {
                ServerMessage::Hello {
                    session,
                    robot,
                    role,
                    limits,
                    zero,
                    imu_preset,
                    ..
                } => {
                    client.session = Session {
                        session,
                        robot,
                        role,
                        limits,
                        zero,
                        imu_preset,
                    };
                    return Ok(client);
                }
                ServerMessage::Error { code, message, .. } => {
                    return Err(ClientError::Refused { code, message });
                }
                _ => {}
            }
        }
    }

    /// A fresh request id.
    pub fn id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id
    }

    pub fn send(&mut self, msg: &ClientMessage) -> Result<(), ClientError> {
        let text = serde_json::to_string(msg).map_err(|e| ClientError::Protocol(e.to_string()))?;
        self.ws.send(Message::text(text))?;
        self.last_sent = Instant::now();
        Ok(())
    }

    /// The next message, waiting until `deadline`; a client silent for its
    /// [`keepalive_interval`] meanwhile pings, so that the bridge keeps it.
    pub fn recv_until(&mut self, deadline: Instant) -> Result<ServerMessage, ClientError> {
        if let Some(m) = self.pending.pop_front() {
            return Ok(m);
        }
        let keepalive = keepalive_interval(&self.session.limits);
        loop {
            let now = Instant::now();
            let left = deadline.saturating_duration_since(now);
            if left.is_zero() {
                return Err(ClientError::Timeout(Duration::ZERO));
            }
            let ping_at = self.last_sent + keepalive;
            if !self.session.session.is_empty() && now >= ping_at {
                let id = self.id();
                self.send(&ClientMessage::Ping { id })?;
                continue;
            }
            let wait = left.min(ping_at.saturating_duration_since(now));
            self.ws
                .get_mut()
                .set_read_timeout(Some(wait.max(Duration::from_millis(1))))
                .map_err(tungstenite::Error::Io)?;
            match self.ws.read() {
                Ok(Message::Text(t)) => {
                    let msg: ServerMessage = serde_json::from_str(&t)
                        .map_err(|e| ClientError::Protocol(format!("{e}: {t}")))?;
                    if let ServerMessage::Status { state, message } = &msg
                        && let Some(f) = self.on_status.as_mut()
                    {
                        f(*state, message);
                    }
                    return Ok(msg);
                }
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
                Err(e) => return Err(e.into()),
            }
        }
    }

    /// Waits for the answer to request `id` that `pick` accepts, keeping other messages for
    /// later, and pinging every `ping_every` so the bridge's watchdog stays fed. An `error`
    /// for `id` becomes [`ClientError::Refused`].
    pub fn wait_for<T>(
        &mut self,
        id: u64,
        timeout: Duration,
        ping_every: Option<Duration>,
        mut pick: impl FnMut(&ServerMessage) -> Option<T>,
    ) -> Result<T, ClientError> {
        let deadline = Instant::now() + timeout;
        let mut kept = VecDeque::new();
        let mut next_ping = ping_every.map(|p| Instant::now() + p);
        let result = loop {
            let until = next_ping.map_or(deadline, |p| p.min(deadline));
            let msg = match self.recv_until(until) {
                Ok(m) => m,
                Err(ClientError::Timeout(_)) if Instant::now() < deadline => {
                    if let Some(p) = ping_every {
                        let pid = self.id();
                        self.send(&ClientMessage::Ping { id: pid })?;
                        next_ping = Some(Instant::now() + p);
                    }
                    continue;
                }
                Err(ClientError::Timeout(_)) => break Err(ClientError::Timeout(timeout)),
                Err(e) => break Err(e),
            };
            if let ServerMessage::Error {
                id: Some(eid),
                code,
                message,
            } = &msg
                && *eid == id
            {
                break Err(ClientError::Refused {
                    code: *code,
                    message: message.clone(),
                });
            }
            if let Some(v) = pick(&msg) {
                break Ok(v);
            }
            if !matches!(
                msg,
                ServerMessage::Pong { .. } | ServerMessage::Status { .. }
            ) {
                kept.push_back(msg);
            }
        };
        kept.extend(self.pending.drain(..));
        self.pending = kept;
        result
    }

    /// Sends a `stop` and waits for its `stopped`: whether the robot took it, and why.
    pub fn stop(&mut self) -> Result<StopAnswer, ClientError> {
        let id = self.id();
        self.send(&ClientMessage::Stop { id })?;
        self.wait_for(id, Duration::from_secs(10), None, |m| match m {
            ServerMessage::Stopped {
                id: Some(d),
                reason,
                stop_confirmed,
                ..
            } if *d == id => Some(StopAnswer {
                confirmed: *stop_confirmed,
                reason: reason.clone(),
            }),
            _ => None,
        })
    }

    /// Moves and waits until the head is at rest: the encoders reached, whether the target
    /// was, and the robot's clock at the move's end (where the bridge stamps it).
    pub fn move_to(&mut self, target: Joints) -> Result<(Joints, bool, Option<f64>), ClientError> {
        let id = self.id();
        self.send(&ClientMessage::Move { id, target })?;
        let ping = ping_interval(&self.session.limits);
        self.wait_for(id, Duration::from_secs(120), Some(ping), |m| match m {
            ServerMessage::MoveDone {
                id: d,
                encoders,
                reached,
                time,
            } if *d == id => Some((*encoders, *reached, *time)),
            _ => None,
        })
    }

    /// Takes `count` samples (at most the session's `max_samples`), with the robot's clock
    /// when each was taken (empty from a bridge that does not stamp them).
    pub fn sample(
        &mut self,
        count: usize,
    ) -> Result<(Vec<headcal_core::Observation>, Vec<f64>), ClientError> {
        let id = self.id();
        self.send(&ClientMessage::Sample { id, count })?;
        self.wait_for(id, Duration::from_secs(60), None, |m| match m {
            ServerMessage::Samples {
                id: d,
                samples,
                times,
                ..
            } if *d == id => Some((samples.clone(), times.clone())),
            _ => None,
        })
    }

    /// Sends a request and waits for its `ack`.
    pub fn request_ack(
        &mut self,
        make: impl FnOnce(u64) -> ClientMessage,
    ) -> Result<(), ClientError> {
        let id = self.id();
        self.send(&make(id))?;
        self.wait_for(id, Duration::from_secs(10), None, |m| match m {
            ServerMessage::Ack { id: d } | ServerMessage::ZeroApplied { id: d, .. } if *d == id => {
                Some(())
            }
            ServerMessage::Stopped { id: Some(d), .. } if *d == id => Some(()),
            _ => None,
        })
    }

    /// Closes, and waits (up to two seconds) until the bridge has closed the TCP connection
    /// too: the bridge closes it only after its robot thread has processed the departure,
    /// so control is free when this returns (a next `headcal calibrate` finds it so).
    pub fn close(mut self) {
        let _ = self.ws.close(None);
        let _ = self.ws.flush();
        let deadline = Instant::now() + Duration::from_secs(2);
        // The close handshake first (tungstenite ends it with `ConnectionClosed`)...
        while Instant::now() < deadline {
            let _ = self
                .ws
                .get_mut()
                .set_read_timeout(Some(Duration::from_millis(100)));
            match self.ws.read() {
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
                Err(_) => break,
            }
        }
        // ...then the end of the stream.
        let stream = self.ws.get_mut();
        let mut buf = [0u8; 1024];
        while Instant::now() < deadline {
            match std::io::Read::read(stream, &mut buf) {
                Ok(0) => break,
                Ok(_) => {}
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
                Err(_) => break,
            }
        }
    }
}

/// The reason rustls gave for refusing the bridge's certificate, if that is why the
/// handshake failed.
fn rejected_certificate(
    e: &tungstenite::HandshakeError<tungstenite::ClientHandshake<ClientStream>>,
) -> Option<String> {
    let tungstenite::HandshakeError::Failure(tungstenite::Error::Io(io)) = e else {
        return None;
    };
    match io.get_ref()?.downcast_ref::<rustls::Error>()? {
        rustls::Error::InvalidCertificate(why) => Some(format!("{why:?}")),
        _ => None,
    }
}

fn placeholder_robot() -> RobotDescription {
    RobotDescription {
        name: String::new(),
        link: String::new(),
        head: Default::default(),
        limits: Default::default(),
        speed_limit: Joints::ZERO,
        imu: Default::default(),
        imu_rate_hz: 0.0,
        encoder_resolution: 0.0,
        noise: Default::default(),
        joint_names: Joints::NAMES.map(String::from),
        max_offset: 30f64.to_radians(),
        target_sigma: None,
    }
}

/// The method configuration for the robot a bridge describes, the chain check included.
pub fn method_config(robot: &RobotDescription, samples_per_pose: usize) -> MethodConfig {
    MethodConfig::for_robot(robot, samples_per_pose)
}

/// [`method_config`] for the session's robot, with the extended model its IMU preset needs
/// when the bridge names one.
pub fn session_config(session: &Session, samples_per_pose: usize) -> MethodConfig {
    method_config(&session.robot, samples_per_pose).with_preset(session.imu_preset)
}

/// Aborts a run that cannot go on and sends the `stop` it then owes the robot (the core
/// queues it; a driver that left without polling it would drop it). The bridge may be
/// unreachable by now: a stop that fails is given up, the error that ended the run is the
/// one reported.
fn abort_with_stop(
    client: &mut BridgeClient,
    link: &mut LinkDriver,
    calibration: &mut Calibration,
) {
    link.abort(calibration);
    while let Some(request) = link.poll_request(calibration) {
        if request == LinkRequest::Stop {
            stop_and_tell(client);
        }
    }
}

/// Runs one calibration by `method` against the robot behind `client`, calling `on_event`
/// for each event. The calibration's clock is the robot's: the bridge's time stamps on its
/// replies (see [`LinkDriver`]).
pub fn calibrate(
    client: &mut BridgeClient,
    method: Method,
    samples_per_pose: usize,
    on_event: impl FnMut(&Event),
) -> Result<CalibrationReport, ClientError> {
    let config = session_config(&client.session, samples_per_pose);
    calibrate_with(client, method, config, on_event)
}

/// [`calibrate`] with a configuration of the caller's (e.g. [`session_config`] with another
/// model or a target). The core's [`LinkDriver`] decides every request; this only carries
/// them to the bridge and its replies back.
pub fn calibrate_with(
    client: &mut BridgeClient,
    method: Method,
    config: MethodConfig,
    mut on_event: impl FnMut(&Event),
) -> Result<CalibrationReport, ClientError> {
    let mut calibration = Calibration::new(method, config);
    let mut link = LinkDriver::new(client.session.limits.max_samples);
    // The client's clock, for timeouts only (the link shifts it onto the robot's).
    let start = Instant::now();
    let now = || start.elapsed().as_secs_f64();
    loop {
        while let Some(e) = link.poll_event(&mut calibration) {
            on_event(&e);
        }
        if calibration.is_finished() {
            break;
        }
        link.handle_timeout(&mut calibration, now());
        let Some(request) = link.poll_request(&mut calibration) else {
            continue;
        };
        // A bridge from before the time stamps: the client's clock stands in for the robot's.
        let reply = match request {
            LinkRequest::Move { target } => {
                client
                    .move_to(target)
                    .map(|(encoders, _, time)| LinkReply::MoveDone {
                        time: time.unwrap_or_else(|| link.robot_time(now())),
                        encoders,
                    })
            }
            LinkRequest::Sample { count } => client.sample(count).map(|(samples, times)| {
                let t = link.robot_time(now());
                LinkReply::Samples(
                    samples
                        .into_iter()
                        .enumerate()
                        .map(|(k, o)| (times.get(k).copied().unwrap_or(t), o))
                        .collect(),
                )
            }),
            LinkRequest::Stop => {
                stop_and_tell(client);
                continue;
            }
        };
        match reply {
            Ok(reply) => {
                link.handle_reply(&mut calibration, now(), reply);
            }
            Err(ClientError::Refused { code, message }) => {
                link.handle_reply(
                    &mut calibration,
                    now(),
                    LinkReply::Refused { code, message },
                );
            }
            Err(e) => {
                abort_with_stop(client, &mut link, &mut calibration);
                return Err(e);
            }
        }
    }
    while let Some(e) = link.poll_event(&mut calibration) {
        on_event(&e);
    }
    // A refused sample ends the command with the bridge's refusal (a refused move with the
    // aborted run's report).
    if let Some(LinkStop::SampleRefused { code, message }) = link.stopped() {
        return Err(ClientError::Refused {
            code: *code,
            message: message.clone(),
        });
    }
    calibration
        .report()
        .cloned()
        .ok_or_else(|| ClientError::Protocol("the calibration ended without a report".into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reset_is_said_once() {
        // Issue 12: when the bridge was killed, `headcal calibrate --connect` printed
        // "Connection reset without closing handshake" three times in one line (the error
        // and its chain of sources, as anyhow's `{:#}` prints them).
        let e = ClientError::from(tungstenite::Error::Protocol(
            tungstenite::error::ProtocolError::ResetWithoutClosingHandshake,
        ));
        let line = format!(
            "{:#}",
            anyhow::Error::new(e).context("calibrating through the bridge")
        );
        assert_eq!(
            line,
            "calibrating through the bridge: connection to the bridge failed: the bridge went \
             away without closing the connection (was it stopped?)"
        );
        let io = std::io::Error::new(ErrorKind::ConnectionReset, "reset by peer");
        let line = format!(
            "{:#}",
            anyhow::Error::new(ClientError::from(tungstenite::Error::Io(io)))
        );
        assert_eq!(line.matches("reset by peer").count(), 1, "{line}");
    }

    use proptest::prelude::*;

    proptest! {
        /// For every watchdog `headcal serve` accepts ([0.05, 60] s) and rate limits from
        /// 160 messages/s (the bridge announces 200; below 160 a quarter of the rate cannot
        /// feed a 0.05 s watchdog twice), pings come at least twice per watchdog period and
        /// take at most a quarter of the rate.
        #[test]
        fn pings_feed_any_watchdog_within_the_rate(watchdog in prop_oneof![Just(0.05), 0.05f64..=1.0, 0.05f64..=60.0], rate in prop_oneof![Just(160.0), 160.0f64..=1000.0]) {
            let limits = SessionLimits { watchdog_s: watchdog, max_messages_per_s: rate, ..SessionLimits::default() };
            let p = ping_interval(&limits).as_secs_f64();
            // (A nanosecond of slack: a Duration rounds to it.)
            prop_assert!(p <= watchdog / 2.0 + 1e-9, "{} s for a {} s watchdog", p, watchdog);
            prop_assert!(p >= 4.0 / rate - 1e-9, "{} s at {} messages/s", p, rate);
            // The keep-alive stays within the shortest observer idle timeout `headcal serve`
            // takes: 1 s, and two watchdog periods.
            prop_assert!(keepalive_interval(&limits).as_secs_f64() < (2.0 * watchdog).max(1.0));
        }
    }

    #[test]
    fn an_unconfirmed_stop_is_said_in_red_on_a_terminal_and_a_confirmed_one_not_at_all() {
        let lost = StopAnswer {
            confirmed: false,
            reason: "stop requested; NOT delivered: the robot link is lost".into(),
        };
        let red = lost.warning(true).expect("a warning");
        assert!(
            red.starts_with("\x1b[1;31mSTOP NOT CONFIRMED: stop requested"),
            "{red}"
        );
        assert!(red.ends_with("\x1b[0m"), "{red}");
        let plain = lost.warning(false).expect("a warning");
        assert!(
            !plain.contains('\x1b') && plain.contains("may still move"),
            "{plain}"
        );
        let ok = StopAnswer {
            confirmed: true,
            ..lost
        };
        assert_eq!(ok.warning(true), None);
    }

    #[test]
    fn the_default_watchdog_gets_three_pings_per_second() {
        let p = ping_interval(&SessionLimits::default());
        assert!((p.as_secs_f64() - 1.0 / 3.0).abs() < 1e-9);
    }
}
