//! The per-connection machine ([`headcal_hub::Session`]) on virtual time: the hello and its
//! deadline, the token (its one check), the rate limit that a `stop` is exempt from, an
//! observer's idle timeout, the admission's answer, and any text answered once.

use headcal_core::protocol::{ClientMessage, ErrorCode, ServerMessage, SessionLimits};
use headcal_hub::session::{Admission, CloseCode, Frame, SessionOutput};
use headcal_hub::{Session, SessionConfig};
use proptest::prelude::*;

const TOKEN: &str = "the-token";

fn config() -> SessionConfig {
    SessionConfig {
        token: TOKEN.into(),
        limits: SessionLimits::default(),
        hello_s: 5.0,
        observer_idle_s: 60.0,
    }
}

fn outputs(s: &mut Session) -> Vec<SessionOutput> {
    std::iter::from_fn(|| s.poll_output()).collect()
}

fn hello(role: &str, token: Option<&str>) -> String {
    let token = token.map_or(String::new(), |t| format!(r#","token":"{t}""#));
    format!(r#"{{"type":"hello","version":1,"client":"test","role":"{role}"{token}}}"#)
}

fn error_code(o: &SessionOutput) -> Option<ErrorCode> {
    match o {
        SessionOutput::Reply(ServerMessage::Error { code, .. }) => Some(*code),
        _ => None,
    }
}

/// A session joined as `role` at `now`.
fn joined(role: &str, now: f64) -> Session {
    let mut s = Session::new(config(), now);
    let token = (role == "control").then_some(TOKEN);
    s.handle_frame(now, Frame::Text(&hello(role, token)));
    let out = outputs(&mut s);
    assert!(
        matches!(out.as_slice(), [SessionOutput::Join { .. }]),
        "{out:?}"
    );
    s.admitted(now, Admission::Admitted);
    assert!(s.joined());
    let _ = outputs(&mut s);
    s
}

#[test]
fn a_stop_is_taken_over_the_rate_and_everything_else_is_not() {
    for role in ["control", "observe"] {
        let mut s = joined(role, 10.0);
        let t = 10.5;
        let mut limited = 0;
        for i in 0..1000 {
            s.handle_frame(t, Frame::Text(&format!(r#"{{"type":"ping","id":{i}}}"#)));
            limited += outputs(&mut s)
                .iter()
                .filter(|o| error_code(o) == Some(ErrorCode::RateLimited))
                .count();
        }
        // The burst is twice the rate (200/s), plus what 0.5 s refilled (capped).
        assert_eq!(limited, 600, "{role}");
        s.handle_frame(t, Frame::Text(r#"{"type":"stop","id":7}"#));
        let out = outputs(&mut s);
        assert!(
            out.contains(&SessionOutput::Hub(ClientMessage::Stop { id: 7 })),
            "{role}: {out:?}"
        );
        assert!(out.iter().all(|o| error_code(o).is_none()), "{out:?}");
        // And the rate comes back with time: 10 ms is two messages.
        s.handle_frame(t + 0.01, Frame::Text(r#"{"type":"ping","id":1}"#));
        assert!(
            outputs(&mut s)
                .iter()
                .any(|o| matches!(o, SessionOutput::Hub(ClientMessage::Ping { id: 1 })))
        );
    }
}

#[test]
fn no_hello_in_time_closes_and_messages_before_it_are_refused() {
    let mut s = Session::new(config(), 100.0);
    s.handle_frame(100.1, Frame::Text(r#"{"type":"stop","id":3}"#));
    let out = outputs(&mut s);
    assert_eq!(out.len(), 1);
    assert_eq!(error_code(&out[0]), Some(ErrorCode::NoHello));
    let (deadline, why) = s.poll_timeout().expect("the hello's deadline");
    assert_eq!(deadline, 105.0);
    assert!(why.contains("no hello within 5 s"), "{why}");
    s.handle_timeout(104.999);
    assert!(outputs(&mut s).is_empty());
    s.handle_timeout(105.0);
    assert!(matches!(
        outputs(&mut s).as_slice(),
        [SessionOutput::Close {
            code: CloseCode::Policy,
            ..
        }]
    ));
    assert!(!s.joined());
}

#[test]
fn the_token_is_checked_at_the_hello_and_at_request_control() {
    let mut s = Session::new(config(), 0.0);
    for k in 1..=3 {
        s.handle_frame(0.1, Frame::Text(&hello("control", Some("wrong"))));
        let out = outputs(&mut s);
        assert_eq!(error_code(&out[0]), Some(ErrorCode::Unauthorized));
        assert_eq!(
            out.iter().any(|o| matches!(o, SessionOutput::Close { .. })),
            k == 3,
            "closed at the third bad token: {out:?}"
        );
    }
    let mut s = Session::new(config(), 0.0);
    s.handle_frame(0.1, Frame::Text(&hello("control", Some(TOKEN))));
    assert_eq!(
        outputs(&mut s),
        vec![SessionOutput::Join {
            client: "test".into(),
            want_control: true
        }]
    );
    // An observer asking for control: a wrong token is answered here and never reaches
    // the hub; the right one goes on to the hub.
    let mut s = joined("observe", 0.0);
    s.handle_frame(
        1.0,
        Frame::Text(r#"{"type":"request_control","id":4,"token":"nope"}"#),
    );
    let out = outputs(&mut s);
    assert!(
        out.iter()
            .any(|o| error_code(o) == Some(ErrorCode::Unauthorized))
    );
    assert!(
        !out.iter().any(|o| matches!(o, SessionOutput::Hub(_))),
        "{out:?}"
    );
    let ask = format!(r#"{{"type":"request_control","id":5,"token":"{TOKEN}"}}"#);
    s.handle_frame(2.0, Frame::Text(&ask));
    assert!(
        outputs(&mut s).contains(&SessionOutput::Hub(ClientMessage::RequestControl {
            id: 5,
            token: TOKEN.into()
        }))
    );
}

#[test]
fn an_observer_is_closed_when_idle_and_a_controller_is_left_to_the_lease() {
    let mut s = joined("observe", 0.0);
    s.handle_frame(30.0, Frame::Control);
    // A pong keeps the connection (and a lease), not the watchdog.
    assert_eq!(outputs(&mut s), vec![SessionOutput::Alive]);
    let (deadline, _) = s.poll_timeout().expect("the idle timeout");
    assert_eq!(deadline, 90.0);
    s.handle_timeout(90.0);
    assert!(matches!(
        outputs(&mut s).as_slice(),
        [SessionOutput::Close {
            code: CloseCode::Policy,
            ..
        }]
    ));
    let s = joined("control", 0.0);
    assert_eq!(s.poll_timeout(), None);
}

#[test]
fn a_full_bridge_refuses_the_hello_and_closes() {
    let mut s = Session::new(config(), 0.0);
    s.handle_frame(0.1, Frame::Text(&hello("observe", None)));
    let _ = outputs(&mut s);
    s.admitted(
        0.1,
        Admission::Full("the bridge already serves 2 observers".into()),
    );
    let out = outputs(&mut s);
    assert_eq!(error_code(&out[0]), Some(ErrorCode::TooManyClients));
    assert!(matches!(
        out[1],
        SessionOutput::Close {
            code: CloseCode::Again,
            ..
        }
    ));
    assert!(!s.joined());
    let mut s = Session::new(config(), 0.0);
    s.handle_frame(0.1, Frame::Text(&hello("observe", None)));
    let _ = outputs(&mut s);
    s.admitted(0.1, Admission::ShuttingDown);
    assert!(matches!(
        outputs(&mut s).as_slice(),
        [SessionOutput::Close {
            code: CloseCode::Away,
            ..
        }]
    ));
}

#[test]
fn the_hub_hears_of_frames_at_most_every_50_ms() {
    let mut s = joined("control", 0.0);
    let mut heard = Vec::new();
    for k in 0..100 {
        let t = f64::from(k) * 0.01;
        s.handle_frame(t, Frame::Text(r#"{"type":"ping","id":1}"#));
        if outputs(&mut s).contains(&SessionOutput::Heard) {
            heard.push(t);
        }
    }
    // 0.99 s of frames every 10 ms: told about every 50 ms (60 where the sum of the
    // steps rounds just under), never more often.
    assert!((16..=19).contains(&heard.len()), "{heard:?}");
    assert!(
        heard.windows(2).all(|w| w[1] - w[0] >= 0.05 - 1e-9),
        "{heard:?}"
    );
}

proptest! {
    /// Any text gets exactly one answer: a message for the hub or an error with a code.
    #[test]
    fn any_text_is_taken_or_refused_with_a_code(text in "\\PC{0,200}") {
        let mut s = joined("observe", 0.0);
        s.handle_frame(1.0, Frame::Text(&text));
        let out: Vec<SessionOutput> = outputs(&mut s)
            .into_iter()
            .filter(|o| !matches!(o, SessionOutput::Heard))
            .collect();
        prop_assert_eq!(out.len(), 1, "{:?}", out);
        match &out[0] {
            SessionOutput::Hub(m) => prop_assert!(serde_json::to_string(m).is_ok()),
            o => prop_assert!(matches!(
                error_code(o),
                Some(ErrorCode::BadMessage | ErrorCode::TooLarge | ErrorCode::NoHello)
            ), "{:?}", o),
        }
    }

    #[test]
    fn truncated_messages_are_bad_and_keep_their_id_when_readable(cut in 1usize..60, id in 0u64..1000) {
        let full = format!(r#"{{"type":"move","id":{id},"target":{{"tilt":0.1,"swing":0.2,"pan":0.3}}}}"#);
        let cut = cut.min(full.len() - 1);
        let mut s = joined("control", 0.0);
        s.handle_frame(1.0, Frame::Text(&full[..cut]));
        let out = outputs(&mut s);
        let e = out.iter().find_map(|o| match o {
            SessionOutput::Reply(ServerMessage::Error { id: i, code, .. }) => Some((*i, *code)),
            _ => None,
        });
        let (i, code) = e.expect("an error");
        prop_assert_eq!(code, ErrorCode::BadMessage);
        prop_assert!(i.is_none() || i == Some(id));
    }
}

#[test]
fn oversized_frames_are_too_large() {
    let mut s = joined("control", 0.0);
    let big = "x".repeat(SessionLimits::default().max_message_bytes + 1);
    s.handle_frame(1.0, Frame::Text(&big));
    assert!(
        outputs(&mut s)
            .iter()
            .any(|o| error_code(o) == Some(ErrorCode::TooLarge))
    );
}
