//! The neck's calls name the neck's axes only: a stop or a motion check never reaches the
//! eyes on the same board (issue 12: 4.x `stopAllRPC` and `checkMotionDoneAllRPC` act on
//! all six head axes). And what the link does when a 4.x board lacks the group calls.

use super::super::bottle::Generation;
use super::super::peer::{Peer, PeerConfig, Quirks};
use super::super::{YarpConfig, YarpLink};
use super::{Clock, config_for, connect, poll_until, wait_for_encoders};
use headcal_core::Joints;

fn start(generation: Generation, quirks: Quirks) -> Peer {
    Peer::start(PeerConfig {
        generation,
        quirks,
        eyes_moving: true,
        ..PeerConfig::default()
    })
    .unwrap()
}

/// A link to `peer` with `config`, its first encoders read.
fn ready(peer: &Peer, config: YarpConfig) -> (YarpLink, Clock) {
    let mut link = connect(peer, config).unwrap();
    let clock = Clock::new();
    wait_for_encoders(&mut link, &clock);
    (link, clock)
}

/// [`ready`], then a 0.05 rad tilt move started at 1 rad/s.
fn moving(peer: &Peer, config: YarpConfig) -> (YarpLink, Clock) {
    let (mut link, clock) = ready(peer, config);
    link.start_move(Joints::new(0.05, 0.0, 0.0), Joints::splat(1.0))
        .unwrap();
    (link, clock)
}

#[test]
fn a_stop_reaches_the_neck_and_not_the_eyes() {
    for generation in [Generation::V3, Generation::V4] {
        let peer = start(generation, Quirks::default());
        let (mut link, _clock) = ready(&peer, config_for(&peer));
        link.start_move(Joints::new(0.2, 0.0, 0.0), Joints::splat(0.5))
            .unwrap();
        let sent = peer.commands().len();
        link.stop().unwrap();
        assert!(!link.is_moving());
        let stops = peer.commands()[sent..].to_vec();
        let expected: Vec<String> = match generation {
            // `[set] [sto] j` per neck joint (3.x).
            Generation::V3 => (0..3).map(|j| format!("[set] [sto] {j}")).collect(),
            // One `stopGroupRPC` naming the neck (4.x).
            Generation::V4 => vec!["\"stopGroupRPC\" (0 1 2)".into()],
        };
        assert_eq!(stops, expected, "{generation:?}");
        assert_eq!(peer.stops(), [1, 1, 1, 0, 0, 0], "{generation:?}");
        assert!(peer.eyes_are_moving(), "{generation:?}");
        assert!(
            link.take_notices()
                .iter()
                .all(|n| !n.contains("stopAllRPC"))
        );
    }
}

#[test]
fn a_4x_board_without_group_calls_is_stopped_whole_and_moves_end_by_the_encoders() {
    let peer = start(
        Generation::V4,
        Quirks {
            no_group_calls: true,
            ..Quirks::default()
        },
    );
    let (mut link, clock) = moving(&peer, config_for(&peer));
    // checkMotionDoneGroupRPC answers `[fail]` (unknown method): the encoders end it.
    poll_until(&mut link, &clock, "the move's end", |l| !l.is_moving());
    let notices = link.take_notices();
    assert!(
        notices.iter().any(|n| n.contains("checkMotionDoneGroupRPC")
            && n.contains("answered [fail]")
            && n.contains("moves end when the encoders settle")),
        "{notices:?}"
    );
    assert!(
        notices
            .iter()
            .any(|n| n.contains("moves end by the encoders")),
        "{notices:?}"
    );
    // stopGroupRPC answers `[fail]`: stopping the whole board beats not stopping.
    link.stop().unwrap();
    assert_eq!(peer.stops(), [1, 1, 1, 1, 1, 1]);
    let notices = link.take_notices();
    assert!(
        notices
            .iter()
            .any(|n| n.contains("(stopGroupRPC (0 1 2)) answered [fail]")
                && n.contains("the eyes too")),
        "{notices:?}"
    );
}

/// Hex bytes as issue 18 quotes them.
fn hex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap())
        .collect()
}

#[test]
fn the_4x_board_refuses_a_mixed_joint_list_with_its_ack_alone() {
    // Issue 18's raw probe against YARP 4.0.0, replayed against the peer: `stopGroupRPC
    // (0 1 2)` with the joints as headcal once wrote them (a mixed list) is answered by
    // the carrier's ack alone, `59 41 00 00 00 00 52 50`; as YARP writes them (tag 257,
    // raw int32s) by `[ok]`, and the stop arrives.
    use super::super::carrier::{CMD_DATA, Connection};
    use super::super::error::YarpError;
    use super::super::name;
    use std::time::{Duration, Instant};
    let peer = start(Generation::V4, Quirks::default());
    let contact = name::query(
        peer.name_server(),
        "/icub/head/nws/rpc:i",
        Duration::from_secs(1),
    )
    .unwrap()
    .expect("the peer's board is registered");
    let mut conn = Connection::connect(
        contact.socket_addr().unwrap(),
        &contact.name,
        "/probe/rpc",
        Duration::from_secs(1),
    )
    .unwrap();
    let call = |list: &str| {
        let mut b = hex("00 01 00 00 02 00 00 00 04 00 00 00 0c 00 00 00");
        b.extend(b"stopGroupRPC");
        b.extend(hex(list));
        b
    };
    let mixed = call(
        "00 01 00 00 03 00 00 00 01 00 00 00 00 00 00 00 01 00 00 00 01 00 00 00 01 00 00 00 \
         02 00 00 00",
    );
    let specialised = call("01 01 00 00 03 00 00 00 00 00 00 00 01 00 00 00 02 00 00 00");
    let deadline = || Instant::now() + Duration::from_secs(1);
    conn.send_message(&[&CMD_DATA, &mixed], Duration::from_secs(1))
        .unwrap();
    match conn.read_reply(Generation::V4, deadline()) {
        Err(YarpError::NoAnswer { what }) => assert_eq!(what, "/icub/head/nws/rpc:i"),
        other => panic!("{other:?}"),
    }
    assert_eq!(peer.stops(), [0; 6]);
    assert_eq!(peer.unread(), 1);
    // The ack ended that exchange: the same connection carries the next call.
    conn.send_message(&[&CMD_DATA, &specialised], Duration::from_secs(1))
        .unwrap();
    let reply = conn.read_reply(Generation::V4, deadline()).unwrap();
    conn.read_ack(deadline()).unwrap();
    assert_eq!(
        super::super::bottle::to_text(&reply),
        "[ok]",
        "the status-only reply"
    );
    assert_eq!(peer.stops(), [1, 1, 1, 0, 0, 0]);
    assert_eq!(peer.unread(), 1);
    // `checkMotionDoneGroupRPC (0 1 2)` as YARP writes it: `(([ok]) [ok])`, the status
    // nested (`return_checkMotionDoneGroup::write`) and the flag a VOCAB32 (`writeBool`).
    let mut done = hex("00 01 00 00 02 00 00 00 04 00 00 00 17 00 00 00");
    done.extend(b"checkMotionDoneGroupRPC");
    done.extend(hex(
        "01 01 00 00 03 00 00 00 00 00 00 00 01 00 00 00 02 00 00 00",
    ));
    conn.send_message(&[&CMD_DATA, &done], Duration::from_secs(1))
        .unwrap();
    let reply = conn.read_reply(Generation::V4, deadline()).unwrap();
    conn.read_ack(deadline()).unwrap();
    assert_eq!(super::super::bottle::to_text(&reply), "([ok]) [ok]");
    assert_eq!(
        super::super::bottle::encode(
            &reply,
            Generation::V4,
            super::super::bottle::ListStyle::Wire
        ),
        hex(
            "00 01 00 00 02 00 00 00 00 01 00 00 01 00 00 00 09 00 00 00 6f 6b 00 00 09 00 00 00 6f 6b 00 00"
        )
    );
}

#[test]
fn the_link_speaks_the_joint_lists_yarp_4_reads() {
    // What the link sends is what YARP 4.0.0 reads: the group calls are answered
    // (`([ok])` and `(([ok]) [ok])`), none goes unread, every request canonical.
    let peer = start(Generation::V4, Quirks::default());
    let (mut link, clock) = ready(&peer, config_for(&peer));
    link.start_move(Joints::new(0.02, 0.0, 0.0), Joints::splat(1.0))
        .unwrap();
    poll_until(&mut link, &clock, "the move's end", |l| !l.is_moving());
    link.stop().unwrap();
    let commands = peer.commands();
    assert!(
        commands
            .iter()
            .any(|c| c == "\"checkMotionDoneGroupRPC\" (0 1 2)"),
        "{commands:?}"
    );
    assert_eq!(peer.unread(), 0, "{commands:?}");
    assert_eq!(peer.violations(), 0);
    assert_eq!(peer.stops(), [1, 1, 1, 0, 0, 0]);
    let notices = link.take_notices();
    assert!(
        notices
            .iter()
            .any(|n| n.contains("the board reports moves done")),
        "{notices:?}"
    );
}

#[test]
fn a_4x_board_that_cannot_read_the_group_calls_is_stopped_whole_and_said_so() {
    // Issue 18: a group call answered by the ack alone is its own error ("the board did
    // not answer the command"), not malformed data; the fallbacks of a refused group call
    // engage (moves end by the encoders, the stop goes to every axis), and the link stays
    // up.
    let peer = start(
        Generation::V4,
        Quirks {
            unreadable_group_calls: true,
            ..Quirks::default()
        },
    );
    let (mut link, clock) = moving(&peer, config_for(&peer));
    poll_until(&mut link, &clock, "the move's end", |l| !l.is_moving());
    let notices = link.take_notices();
    assert!(
        notices
            .iter()
            .any(|n| n.contains("(checkMotionDoneGroupRPC (0 1 2))")
                && n.contains("the board did not answer the command")
                && n.contains("moves end when the encoders settle")),
        "{notices:?}"
    );
    assert!(
        notices.iter().all(|n| !n.contains("malformed")),
        "{notices:?}"
    );
    link.stop().unwrap();
    assert_eq!(peer.stops(), [1, 1, 1, 1, 1, 1]);
    let notices = link.take_notices();
    assert!(
        notices.iter().any(|n| n.contains("(stopGroupRPC (0 1 2))")
            && n.contains("did not answer the command")
            && n.contains("stopAllRPC instead, the eyes too")),
        "{notices:?}"
    );
    // Still up: the next move is accepted.
    link.poll(clock.now()).unwrap();
    link.start_move(Joints::new(0.0, 0.0, 0.0), Joints::splat(1.0))
        .unwrap();
}

#[test]
fn with_move_done_board_an_unread_motion_check_is_a_refusal_not_a_lost_link() {
    use super::super::motion::MoveDoneRule;
    let peer = start(
        Generation::V4,
        Quirks {
            unreadable_group_calls: true,
            ..Quirks::default()
        },
    );
    let config = super::super::YarpConfig {
        move_done: MoveDoneRule::Board,
        ..config_for(&peer)
    };
    let (mut link, clock) = moving(&peer, config);
    let start = std::time::Instant::now();
    let err = loop {
        if let Err(e) = link.poll(clock.now()) {
            break e;
        }
        assert!(start.elapsed().as_secs() < 5, "no error");
        std::thread::sleep(std::time::Duration::from_millis(5));
    };
    let text = err.to_string();
    assert!(
        matches!(err, crate::LinkError::Refused(_))
            && text.contains("did not answer the command")
            && text.contains("head stopped"),
        "{text}"
    );
    // The head was stopped (every axis: the neck-only stop is not read either).
    assert_eq!(peer.stops(), [1, 1, 1, 1, 1, 1]);
}

#[test]
fn moves_end_by_one_rule_said_once() {
    // Issue 18: moves ended by whichever evidence came first, the encoders on some moves
    // and the board on others, and the log alternated "moves end by the encoders" / "the
    // board reports moves done". A board that reports done decides every move; a board
    // that never does leaves it to the encoders, every move; each is said once.
    use super::super::motion::MoveEnd;
    // The board says done 0.17 s after the axes arrive (a real board's reference ends so
    // on a long move), after the encoders settled (0.1 s here).
    for (never_done, want) in [
        (false, MoveEnd::BoardDone),
        (true, MoveEnd::EncodersSettled),
    ] {
        for generation in [Generation::V3, Generation::V4] {
            let peer = Peer::start(PeerConfig {
                generation,
                quirks: Quirks {
                    never_done,
                    done_lag_ms: 170,
                    ..Quirks::default()
                },
                ..PeerConfig::default()
            })
            .unwrap();
            let (mut link, clock) = ready(&peer, config_for(&peer));
            for i in 0..4 {
                let tilt = if i % 2 == 0 { 0.06 } else { -0.04 };
                link.start_move(Joints::new(tilt, 0.02 * i as f64, 0.0), Joints::splat(1.0))
                    .unwrap();
                poll_until(&mut link, &clock, "the move's end", |l| !l.is_moving());
                assert_eq!(
                    link.last_move_end(),
                    Some(want),
                    "{generation:?}, never_done {never_done}, move {i}"
                );
            }
            let said: Vec<String> = link
                .take_notices()
                .into_iter()
                .filter(|n| n.contains("moves end") || n.contains("moves done"))
                .collect();
            assert_eq!(said.len(), 1, "{generation:?}: {said:?}");
        }
    }
}
