//! The control lease expires: a controller silent for longer than
//! [`headcal_hub::LEASE_WATCHDOGS`] watchdog periods loses control (a half-open connection
//! would otherwise keep it until a write fails, minutes later); a head that moves is stopped
//! and every console is told why.

use crate::pair::bench::Bench;
use crate::pair::{Pair, TOKEN};
use headcal_core::Joints;
use headcal_core::protocol::{ClientMessage, Role, ServerMessage, StatusState};
use headcal_hub::LinkCommand;

/// The lease in robot seconds at the default watchdog (1 s) and time scale.
fn lease_s() -> f64 {
    headcal_hub::LEASE_WATCHDOGS * 1.0
}

#[test]
fn a_silent_controller_loses_control_at_its_lease_and_everyone_is_told_why() {
    let mut p = Pair::icub();
    p.controller(1);
    p.join(2, false);
    let t0 = p.now();
    // Just before the lease runs out: still in control.
    p.run_to(t0 + lease_s() - 0.01);
    assert_eq!(p.robot.hub().controller(), Some(1));
    let free = p.status(2, StatusState::ControlFree, 0.1);
    assert!(
        (free.t - (t0 + lease_s())).abs() < 0.011,
        "released at {} s",
        free.t - t0
    );
    let ServerMessage::Status { message, .. } = &free.message else {
        unreachable!()
    };
    assert!(message.contains("lease"), "{message}");
    assert_eq!(p.robot.hub().controller(), None);
    // The controller itself is told it is an observer now.
    let role = p.wait(1, 0.0, "role", |m| matches!(m, ServerMessage::Role { .. }));
    assert!(
        matches!(
            role.message,
            ServerMessage::Role {
                id: None,
                role: Role::Observe
            }
        ),
        "{:?}",
        role.message
    );
    // And it may ask again, with the token.
    let m = p.request(1, |id| ClientMessage::RequestControl {
        id,
        token: TOKEN.into(),
    });
    assert!(
        matches!(
            m.message,
            ServerMessage::Role {
                role: Role::Control,
                ..
            }
        ),
        "{:?}",
        m.message
    );
}

#[test]
fn a_controller_that_keeps_talking_keeps_control() {
    let mut p = Pair::icub();
    p.controller(1);
    let t0 = p.now();
    while p.now() < t0 + 3.0 * lease_s() {
        let t = p.now() + 0.5;
        p.run_to(t);
        p.send(1, |id| ClientMessage::Ping { id });
    }
    assert_eq!(p.robot.hub().controller(), Some(1));
}

/// The head moves (the board says so) while the controller is silent: at the lease's end
/// it is stopped, and the consoles are told why.
#[test]
fn a_lease_that_expires_while_the_head_moves_stops_it() {
    let mut b = Bench::new();
    b.hub.join(0.0, 2, "observer".into(), false);
    b.drain();
    let mut t = 0.0;
    while t < lease_s() + 0.5 {
        t += 0.01;
        b.at(t);
        b.state(Joints::new(0.001 * t, 0.0, 0.0), true);
    }
    assert_eq!(b.hub.controller(), None);
    assert!(b.commands.contains(&LinkCommand::Stop), "{:?}", b.commands);
    let reasons: Vec<&str> = b
        .out
        .iter()
        .filter(|tx| tx.to.contains(&2))
        .filter_map(|tx| match &tx.message {
            ServerMessage::Status { message, .. } => Some(message.as_str()),
            _ => None,
        })
        .collect();
    assert!(
        reasons
            .iter()
            .any(|r| r.contains("lease") && r.contains("stopped")),
        "{reasons:?}"
    );
}

/// Issue 17: a console in a hidden tab, whose timers the browser holds back to one a
/// minute, sends nothing for a minute at a time; its browser still answers the bridge's
/// WebSocket pings by itself ([`headcal_hub::Hub::alive`]). Those pongs keep its lease, so it
/// is still in control when it wakes; they never keep a move going: the watchdog stops a
/// head whose controller's code is silent, pongs or not.
#[test]
fn pongs_keep_a_hidden_consoles_lease_but_never_a_move() {
    let mut p = Pair::icub();
    p.controller(1);
    p.join(2, false);
    let every = headcal_hub::lease_ping_s(&headcal_core::protocol::SessionLimits::default());
    assert!(
        every < lease_s() / 2.0,
        "pings well within the lease: {every} s"
    );
    let t0 = p.now();
    // Three minutes of a hidden tab: a ping once a minute, pongs every `every` seconds.
    let mut next_pong = t0 + every;
    let mut next_ping = t0 + 60.0;
    while p.now() < t0 + 180.0 {
        let t = next_pong.min(next_ping);
        p.run_to(t);
        if t == next_pong {
            p.robot.hub_mut().alive(t, 1);
            next_pong += every;
        } else {
            p.send(1, |id| ClientMessage::Ping { id });
            next_ping += 60.0;
        }
    }
    assert_eq!(p.robot.hub().controller(), Some(1), "the lease held");
    assert!(
        p.seen(2, |m| matches!(
            m,
            ServerMessage::Status {
                state: StatusState::ControlFree,
                ..
            }
        ))
        .is_empty()
    );
    // A move, then nothing from the page's code but pongs: the watchdog stops the head.
    p.send(1, |id| ClientMessage::Move {
        id,
        target: Joints::new(0.4, 0.0, 0.0),
    });
    let start = p.now();
    let mut t = start;
    while t < start + 3.0 {
        t += every.min(0.25);
        p.run_to(t);
        p.robot.hub_mut().alive(t, 1);
    }
    let dog = p.seen(2, |m| {
        matches!(
            m,
            ServerMessage::Status {
                state: StatusState::Watchdog,
                ..
            }
        )
    });
    assert!(!dog.is_empty(), "the watchdog stopped the move");
    assert!(
        dog[0].t - start < 1.5,
        "within its second: {} s",
        dog[0].t - start
    );
    assert_eq!(
        p.robot.hub().controller(),
        Some(1),
        "and the lease still holds"
    );
}

/// Without pongs (a bridge that does not ping, or a connection that is gone), the same
/// hidden console's minute of silence loses the lease at its end, as before.
#[test]
fn without_pongs_a_hidden_console_loses_its_lease() {
    let mut p = Pair::icub();
    p.controller(1);
    let t0 = p.now();
    p.run_to(t0 + 59.0);
    assert_eq!(p.robot.hub().controller(), None);
}
