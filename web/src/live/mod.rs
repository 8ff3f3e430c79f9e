//! The live link's logic without the socket: the bridge's protocol (`headcal_core::protocol`,
//! docs/protocol.md) mapped to and from the console's [`RobotRequest`]/[`RobotInput`], the
//! reconnect backoff, and [`LiveSession`], the sans-IO machine that decides everything the
//! link does (stop ids, control, refusals, reconnect, keep-alive). The WebSocket itself lives
//! in `socket.rs` (wasm only), a thin shell that carries out what the session asks.

mod session;
#[cfg(test)]
mod session_tests;

pub use session::{LinkOutput, LiveSession, SessionError, SocketEvent};

use crate::app::HelloInfo;
use crate::robot::{News, RobotInput, RobotRequest, robot_news};
use headcal_core::protocol::{
    ClientMessage, PROTOCOL_VERSION, Role, ServerMessage, StreamKind, Subscription,
};

/// Numbers requests and translates messages for one connection.
#[derive(Clone, Debug)]
pub struct Protocol {
    next_id: u64,
    pub token: Option<String>,
    /// What the hello asks for: control (with the token) or watching only.
    pub role: Role,
}

impl Default for Protocol {
    fn default() -> Self {
        Protocol::new(None)
    }
}

impl Protocol {
    /// A controller's protocol; the token is trimmed (a pasted token often carries spaces).
    pub fn new(token: Option<String>) -> Self {
        Protocol {
            next_id: 1,
            token: token
                .map(|t| t.trim().to_string())
                .filter(|t| !t.is_empty()),
            role: Role::Control,
        }
    }

    /// An observer's protocol: streams only, no token.
    pub fn watching() -> Self {
        Protocol {
            role: Role::Observe,
            ..Protocol::new(None)
        }
    }

    /// The link dropped: the next connection only watches (its hello carries no token), so
    /// a bridge that comes back is never controlled again without the technician's click
    /// on Request control. The token is kept for that click.
    pub fn link_lost(&mut self) {
        self.role = Role::Observe;
    }

    /// Asks the bridge for control after the hello (an observer taking over).
    pub fn request_control(&mut self, token: &str) -> ClientMessage {
        ClientMessage::RequestControl {
            id: self.id(),
            token: token.trim().to_string(),
        }
    }

    fn id(&mut self) -> u64 {
        let id = self.next_id;
        self.next_id += 1;
        id
    }

    /// The first messages on a fresh socket: hello as the controller, then the IMU and
    /// encoder streams the stillness check and the 3D view need.
    pub fn opening(&mut self) -> Vec<ClientMessage> {
        vec![
            ClientMessage::Hello {
                version: PROTOCOL_VERSION,
                client: "headcal-web".into(),
                role: self.role,
                token: self.token.clone().filter(|_| self.role == Role::Control),
            },
            ClientMessage::Subscribe {
                id: self.id(),
                streams: vec![
                    Subscription {
                        stream: StreamKind::Imu,
                        rate_hz: 20.0,
                    },
                    Subscription {
                        stream: StreamKind::Encoders,
                        rate_hz: 30.0,
                    },
                ],
            },
        ]
    }

    /// Keeps the bridge's watchdog fed while the head moves (it stops a silent controller).
    pub fn ping(&mut self) -> ClientMessage {
        ClientMessage::Ping { id: self.id() }
    }

    pub fn encode(&mut self, request: &RobotRequest) -> ClientMessage {
        let id = self.id();
        match *request {
            RobotRequest::Move { target } => ClientMessage::Move { id, target },
            RobotRequest::Sample { count } => ClientMessage::Sample { id, count },
            RobotRequest::Stop => ClientMessage::Stop { id },
            RobotRequest::ApplyZero { offsets } => ClientMessage::ApplyZero { id, offsets },
        }
    }

    /// What a server message means to the console; `None` for acks and pongs.
    pub fn decode(&self, message: ServerMessage) -> Option<RobotInput> {
        let message = match robot_news(message) {
            News::Robot(input) => return Some(input),
            News::Other(other) => other,
        };
        Some(match message {
            ServerMessage::Hello {
                session,
                robot,
                role,
                ..
            } => RobotInput::Connected {
                session,
                robot: Some(robot),
                controller: role == Role::Control,
            },
            ServerMessage::Role { role, .. } => RobotInput::Role {
                controller: role == Role::Control,
            },
            ServerMessage::Ack { .. } | ServerMessage::Pong { .. } => return None,
            // The robot's news, read by `robot_news` above.
            ServerMessage::MoveDone { .. }
            | ServerMessage::Samples { .. }
            | ServerMessage::Stopped { .. }
            | ServerMessage::ZeroApplied { .. }
            | ServerMessage::Imu { .. }
            | ServerMessage::Encoders { .. }
            | ServerMessage::Motion { .. } => return None,
            ServerMessage::Status { state, message } => RobotInput::Status { state, message },
            ServerMessage::Error { code, message, .. } => RobotInput::Error {
                message: format!(
                    "bridge error ({}): {message}",
                    serde_json::to_string(&code)
                        .unwrap_or_default()
                        .trim_matches('"')
                ),
            },
        })
    }
}

/// What a hello says beyond the robot, for [`crate::app::App::on_hello`].
pub fn hello_info(message: &ServerMessage) -> Option<HelloInfo> {
    match message {
        ServerMessage::Hello {
            zero,
            limits,
            interrupted,
            imu_preset,
            ..
        } => Some(HelloInfo {
            zero: *zero,
            watchdog_s: limits.watchdog_s,
            interrupted: interrupted.clone(),
            imu_preset: *imu_preset,
        }),
        _ => None,
    }
}

/// A text frame from the bridge that is not a message of the protocol (the bridge's fault,
/// or another server on that address).
#[derive(Debug, thiserror::Error)]
#[error("unreadable message from the bridge: {0}")]
pub struct UnreadableMessage(#[from] serde_json::Error);

/// Parses one text frame from the bridge.
pub fn parse(text: &str) -> Result<ServerMessage, UnreadableMessage> {
    Ok(serde_json::from_str(text)?)
}

/// A bridge address the technician typed that cannot be a bridge's socket. Each shows the
/// page's own bridge address (`example`) as the form to follow.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BridgeUrlError {
    /// Not a `ws://` or `wss://` URL (`hint` adds what an `http://` address means).
    #[error("the bridge address must start with ws:// or wss://, as {example}{hint} (got {url:?})")]
    Scheme {
        /// The page's own bridge address.
        example: String,
        /// Extra advice, or empty.
        hint: &'static str,
        /// What was typed.
        url: String,
    },
    /// No host, or spaces in it.
    #[error("the bridge address needs a host and no spaces, as {example} (got {url:?})")]
    Host {
        /// The page's own bridge address.
        example: String,
        /// What was typed.
        url: String,
    },
}

/// Reconnect delays: 0.5 s doubling to 8 s, so a restarting bridge is found quickly and a
/// dead one is not hammered.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Backoff {
    pub attempt: u32,
}

impl Backoff {
    pub fn next_delay(&mut self) -> f64 {
        let d = (0.5 * 2f64.powi(self.attempt.min(4) as i32)).min(8.0);
        self.attempt += 1;
        d
    }

    pub fn reset(&mut self) {
        self.attempt = 0;
    }
}

/// The bridge's WebSocket URL for a page served from `host` (`ws://host/ws`).
pub fn default_url(protocol: &str, host: &str) -> String {
    let scheme = if protocol == "https:" { "wss" } else { "ws" };
    format!("{scheme}://{host}/ws")
}

/// Checks a bridge address typed by the technician before a socket is opened: it must be a
/// `ws://` or `wss://` URL with a host (the browser would quietly take anything else as a
/// path on the page's own server). `example` is this page's own bridge address, shown in
/// every refusal. An address without a path gets the bridge's `/ws`, and says so.
/// Returns the URL to open and, when it was completed, a note for the log.
pub fn bridge_url(input: &str, example: &str) -> Result<(String, Option<String>), BridgeUrlError> {
    let url = input.trim();
    let Some((scheme, rest)) = url
        .strip_prefix("ws://")
        .map(|r| ("ws://", r))
        .or_else(|| url.strip_prefix("wss://").map(|r| ("wss://", r)))
    else {
        let hint = match url.split_once("://") {
            Some(("http" | "https", _)) => {
                " (http:// is the page's address; the bridge's socket is ws://…/ws)"
            }
            _ => "",
        };
        return Err(BridgeUrlError::Scheme {
            example: example.into(),
            hint,
            url: url.into(),
        });
    };
    let host = rest.split(['/', '?', '#']).next().unwrap_or("");
    if host.is_empty() || host.chars().any(char::is_whitespace) || rest.contains(' ') {
        return Err(BridgeUrlError::Host {
            example: example.into(),
            url: url.into(),
        });
    }
    let path = &rest[host.len()..];
    if path.is_empty() || path == "/" {
        let full = format!("{scheme}{host}/ws");
        let note = format!("{url} has no path: connecting to {full} (the bridge's socket is /ws)");
        return Ok((full, Some(note)));
    }
    Ok((url.to_string(), None))
}

#[cfg(test)]
mod tests {
    use super::*;
    use headcal_core::Joints;

    #[test]
    fn requests_get_fresh_ids_and_round_trip() {
        let mut p = Protocol::new(Some("abc".into()));
        let open = p.opening();
        assert!(matches!(&open[0], ClientMessage::Hello { token: Some(t), .. } if t == "abc"));
        let a = p.encode(&RobotRequest::Stop);
        let b = p.encode(&RobotRequest::Move {
            target: Joints::ZERO,
        });
        assert_ne!(a.id(), b.id());
        let json = serde_json::to_string(&b).unwrap();
        assert!(json.contains("\"type\":\"move\""));
        let m = parse(r#"{"type":"move_done","id":3,"encoders":{"tilt":0.1,"swing":0,"pan":0},"reached":true}"#).unwrap();
        assert!(matches!(
            p.decode(m),
            Some(RobotInput::MoveDone { reached: true, .. })
        ));
        assert!(parse("nonsense").is_err());
        let m = parse(r#"{"type":"status","state":"watchdog","message":"stopped"}"#).unwrap();
        assert!(
            matches!(p.decode(m), Some(RobotInput::Status { state, .. }) if state == headcal_core::protocol::StatusState::Watchdog)
        );
    }

    /// Issue 20, point 4: a bridge that comes back is never controlled again without a
    /// click: the reconnect's hello only watches and carries no token.
    #[test]
    fn a_reconnect_after_a_lost_link_only_watches() {
        let mut p = Protocol::new(Some("abc".into()));
        let hello = |p: &mut Protocol| match p.opening().remove(0) {
            ClientMessage::Hello { role, token, .. } => (role, token),
            other => panic!("{other:?}"),
        };
        assert_eq!(hello(&mut p), (Role::Control, Some("abc".into())));
        p.link_lost();
        assert_eq!(hello(&mut p), (Role::Observe, None));
        // The click on Request control still has the token.
        assert!(matches!(
            p.request_control(p.token.clone().unwrap().as_str()),
            ClientMessage::RequestControl { token, .. } if token == "abc"
        ));
    }

    #[test]
    fn backoff_doubles_and_caps() {
        let mut b = Backoff::default();
        let d: Vec<f64> = (0..7).map(|_| b.next_delay()).collect();
        assert_eq!(d, vec![0.5, 1.0, 2.0, 4.0, 8.0, 8.0, 8.0]);
        assert_eq!(
            default_url("http:", "127.0.0.1:8080"),
            "ws://127.0.0.1:8080/ws"
        );
    }

    #[test]
    fn bridge_addresses_are_checked_before_a_socket_opens() {
        let example = "ws://10.0.0.2:9000/ws";
        assert_eq!(
            bridge_url("  ws://127.0.0.1:8030/ws ", example).unwrap(),
            ("ws://127.0.0.1:8030/ws".to_string(), None)
        );
        assert!(bridge_url("wss://robot.lab:443/ws", example).is_ok());
        for bad in [
            "127.0.0.1:8030",
            "http://127.0.0.1:8030/ws",
            "ws://",
            "ws:///ws",
            "ws://a b/ws",
            "",
        ] {
            let e = bridge_url(bad, example).unwrap_err().to_string();
            assert!(e.contains(example), "{bad:?}: {e}");
            assert!(
                !e.contains("8030/ws,"),
                "the example is the page's own: {e}"
            );
        }
        assert!(
            bridge_url("http://robot:8030/", example)
                .unwrap_err()
                .to_string()
                .contains("http:// is the page")
        );
    }

    /// Issue 13, point 12: `ws://host:port` without `/ws` is taken as the bridge's socket.
    #[test]
    fn an_address_without_a_path_gets_the_bridges_ws() {
        for given in ["ws://127.0.0.1:8030", "ws://127.0.0.1:8030/"] {
            let (url, note) = bridge_url(given, "ws://x/ws").unwrap();
            assert_eq!(url, "ws://127.0.0.1:8030/ws");
            assert!(note.unwrap().contains("/ws"));
        }
        let (url, note) = bridge_url("wss://lab/proxy/headcal", "ws://x/ws").unwrap();
        assert_eq!((url.as_str(), note), ("wss://lab/proxy/headcal", None));
    }

    /// Tokens are trimmed; watching sends no token and asks for no control.
    #[test]
    fn tokens_are_trimmed_and_watching_asks_for_nothing() {
        let mut p = Protocol::new(Some("  abc123\n".into()));
        assert!(
            matches!(&p.opening()[0], ClientMessage::Hello { token: Some(t), role: Role::Control, .. } if t == "abc123")
        );
        assert_eq!(Protocol::new(Some("   ".into())).token, None);
        let mut w = Protocol::watching();
        assert!(matches!(
            &w.opening()[0],
            ClientMessage::Hello {
                token: None,
                role: Role::Observe,
                ..
            }
        ));
        assert!(
            matches!(p.request_control(" t "), ClientMessage::RequestControl { token, .. } if token == "t")
        );
    }
}
