//! A STOP is never lost, and never claimed when it was not carried out: a stop with the
//! robot link lost says so (`stop_confirmed: false`), and a link that comes back is stopped
//! first and watched before the hub says the head is at rest.

use crate::pair::bench::Bench;
use crate::pair::{Pair, reply_id};
use headcal_core::Joints;
use headcal_core::protocol::{ClientMessage, Fault, ServerMessage, StatusState};
use headcal_hub::{LinkCommand, LinkEvent};

/// The `stop_confirmed` field of a message as its JSON has it (absent: `None`).
fn stop_confirmed(m: &ServerMessage) -> Option<bool> {
    serde_json::to_value(m)
        .ok()?
        .get("stop_confirmed")?
        .as_bool()
}

#[test]
fn a_stop_with_the_link_lost_says_it_is_not_confirmed() {
    let mut p = Pair::icub();
    p.controller(1);
    p.join(2, false);
    p.request(1, |id| ClientMessage::Inject {
        id,
        fault: Fault::LinkDrop,
    });
    p.status(1, StatusState::LinkLost, 0.1);
    for sender in [1, 2] {
        let other = 3 - sender;
        let stop = p.request(sender, |id| ClientMessage::Stop { id });
        assert!(
            matches!(stop.message, ServerMessage::Stopped { .. }),
            "{:?}",
            stop.message
        );
        assert_eq!(
            stop_confirmed(&stop.message),
            Some(false),
            "s{sender}: {:?}",
            stop.message
        );
        let ServerMessage::Stopped { reason, .. } = &stop.message else {
            unreachable!()
        };
        assert!(
            reason.contains("NOT confirmed: the robot link is lost"),
            "{reason}"
        );
        let told = p
            .take(other, |m| matches!(m, ServerMessage::Stopped { .. }))
            .expect("the other client is told");
        assert_eq!(stop_confirmed(&told.message), Some(false));
    }
}

#[test]
fn a_stop_on_a_working_link_is_confirmed() {
    let mut p = Pair::icub();
    p.controller(1);
    p.send(1, |id| ClientMessage::Move {
        id,
        target: Joints::new(0.5, 0.0, 0.0),
    });
    p.run_to(0.3);
    let stop = p.request(1, |id| ClientMessage::Stop { id });
    assert_eq!(
        stop_confirmed(&stop.message),
        Some(true),
        "{:?}",
        stop.message
    );
}

/// The link's own motion flag is not trusted after a reconnect (YARP's link starts a fresh
/// motion tracker, which says "not moving" whatever the board does): the hub sends a stop,
/// waits for it to be confirmed and for the encoders to be still, and only then says the
/// head is at rest.
#[test]
fn a_link_that_comes_back_is_stopped_and_watched_before_it_is_called_at_rest() {
    let mut b = Bench::new();
    b.at(0.01);
    b.state(Joints::ZERO, false);
    b.link(LinkEvent::Lost {
        reason: "the board stopped answering".into(),
    });
    b.commands.clear();
    b.out.clear();
    // The link comes back while the head still drifts (a move the old connection started),
    // and the fresh link says "not moving".
    b.at(2.0);
    assert_eq!(b.commands, vec![LinkCommand::Poll]);
    b.commands.clear();
    b.state(Joints::new(0.30, 0.0, 0.0), false);
    assert_eq!(
        b.commands.first(),
        Some(&LinkCommand::Stop),
        "a stop first, before anything is said"
    );
    assert!(!b.said_link_ok(), "not at rest yet: {:?}", b.out);
    b.link(LinkEvent::Stopped);
    // Still drifting: every 10 ms the tilt creeps on.
    let mut t = 2.0;
    for k in 1..=20 {
        t += 0.01;
        b.at(t);
        b.state(Joints::new(0.30 + 0.002 * f64::from(k), 0.0, 0.0), false);
        assert!(!b.said_link_ok(), "at {t}: the encoders still move");
    }
    // A move is refused meanwhile.
    b.hub.handle(
        t,
        1,
        ClientMessage::Move {
            id: 77,
            target: Joints::ZERO,
        },
    );
    b.drain();
    assert!(
        b.out.iter().any(|tx| reply_id(&tx.message) == Some(77)
            && matches!(tx.message, ServerMessage::Error { .. })),
        "{:?}",
        b.out
    );
    // Then still: at rest once it has been still long enough.
    let still = Joints::new(0.34, 0.0, 0.0);
    let mut ok_at = None;
    for _ in 0..200 {
        t += 0.01;
        b.at(t);
        b.state(still, false);
        if b.said_link_ok() {
            ok_at = Some(t);
            break;
        }
    }
    let ok_at = ok_at.expect("link_ok once the head is still");
    assert!(
        ok_at - 2.2 >= 0.4,
        "said at rest after {} s still",
        ok_at - 2.2
    );
}

/// A link that does not answer a stop (a frozen board) still gets the STOP answered, by
/// its deadline, as not confirmed; the late confirmation is told when it comes.
#[test]
fn a_stop_the_link_does_not_confirm_is_answered_unconfirmed_by_its_deadline() {
    let mut b = Bench::new();
    b.at(0.01);
    b.state(Joints::ZERO, false);
    b.commands.clear();
    b.out.clear();
    b.hub.handle(0.02, 1, ClientMessage::Stop { id: 5 });
    b.drain();
    assert_eq!(b.commands, vec![LinkCommand::Stop]);
    assert!(
        b.out.is_empty(),
        "answered when the link answers: {:?}",
        b.out
    );
    let deadline = b.hub.poll_timeout().expect("a deadline");
    assert!(
        (deadline - (0.02 + headcal_hub::STOP_CONFIRM_S)).abs() < 1e-9,
        "{deadline}"
    );
    b.at(deadline);
    let answer = b
        .out
        .iter()
        .find(|t| reply_id(&t.message) == Some(5))
        .expect("the stop answered at its deadline");
    assert_eq!(stop_confirmed(&answer.message), Some(false));
    b.out.clear();
    b.now = 0.5;
    b.link(LinkEvent::Stopped);
    let late = b
        .out
        .iter()
        .find(|t| matches!(t.message, ServerMessage::Stopped { .. }))
        .expect("the late confirmation is told");
    assert_eq!(stop_confirmed(&late.message), Some(true));
}

/// A STOP while the link is lost (a reconnect under way) is answered at once, unconfirmed,
/// and still handed to the link: YARP's link stops the board on a fresh connection even
/// while its streams are gone. When the link takes it, every client is told. (The hub used
/// to send nothing to a lost link: a STOP the board could have received was dropped.)
#[test]
fn a_stop_during_a_reconnect_still_goes_to_the_link_and_its_confirmation_is_told() {
    let mut b = Bench::new();
    b.hub.join(0.0, 2, "observer".into(), false);
    b.at(0.01);
    b.state(Joints::ZERO, false);
    b.link(LinkEvent::Lost {
        reason: "the IMU port vanished".into(),
    });
    b.commands.clear();
    b.out.clear();
    // A reconnect is being tried (the retry's poll is out, unanswered) when the STOP comes.
    b.at(1.5);
    assert_eq!(b.commands, vec![LinkCommand::Poll]);
    b.commands.clear();
    b.hub.handle(1.6, 2, ClientMessage::Stop { id: 9 });
    b.drain();
    assert_eq!(b.commands, vec![LinkCommand::Stop], "handed to the link");
    let answer = b
        .out
        .iter()
        .find(|t| reply_id(&t.message) == Some(9))
        .expect("answered at once, not when the link answers");
    assert_eq!(stop_confirmed(&answer.message), Some(false));
    b.out.clear();
    // The reconnect fails (the poll's answer), then the stop reaches the board.
    b.now = 2.4;
    b.link(LinkEvent::Lost {
        reason: "cannot reconnect".into(),
    });
    b.link(LinkEvent::Stopped);
    let told: Vec<_> = b
        .out
        .iter()
        .filter(|t| matches!(t.message, ServerMessage::Stopped { .. }))
        .collect();
    assert_eq!(told.len(), 1, "{:?}", b.out);
    assert_eq!(told[0].to.len(), 2, "every client is told");
    assert_eq!(stop_confirmed(&told[0].message), Some(true));
    let ServerMessage::Stopped { reason, .. } = &told[0].message else {
        unreachable!()
    };
    assert!(reason.contains("fresh connection after 0.80 s"), "{reason}");
    // Still lost: the link comes back only through its recovery (a stop, then stillness).
    assert!(!b.said_link_ok());
}

/// A STOP from a client the shell has just cut (its outbox was full: it did not read) or
/// that left, still on its way: carried out, and everyone told. (The hub used to drop every
/// message of an unknown session, a STOP too.)
#[test]
fn a_stop_from_a_client_just_cut_is_still_carried_out() {
    let mut b = Bench::new();
    b.hub.join(0.0, 2, "observer".into(), false);
    b.at(0.01);
    b.state(Joints::ZERO, false);
    b.hub.drop_client(0.02, 1);
    b.drain();
    b.commands.clear();
    b.out.clear();
    b.hub.handle(0.03, 1, ClientMessage::Stop { id: 4 });
    b.drain();
    assert_eq!(b.commands, vec![LinkCommand::Stop]);
    b.link(LinkEvent::Stopped);
    let told = b
        .out
        .iter()
        .find(|t| matches!(t.message, ServerMessage::Stopped { .. }))
        .expect("the others are told");
    assert_eq!(told.to, vec![2]);
    assert_eq!(stop_confirmed(&told.message), Some(true));
    // Other messages of an unknown session are still dropped.
    b.out.clear();
    b.hub.handle(0.05, 1, ClientMessage::Ping { id: 5 });
    b.drain();
    assert!(b.out.is_empty(), "{:?}", b.out);
}
