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
