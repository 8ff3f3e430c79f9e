//! The neck's calls name the neck's axes only: a stop or a motion check never reaches the
//! eyes on the same board (issue 12: 4.x `stopAllRPC` and `checkMotionDoneAllRPC` act on
//! all six head axes). And what the link does when a 4.x board lacks the group calls.

use super::super::bottle::Generation;
use super::super::peer::{Peer, PeerConfig, Quirks};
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

#[test]
fn a_stop_reaches_the_neck_and_not_the_eyes() {
    for generation in [Generation::V3, Generation::V4] {
        let peer = start(generation, Quirks::default());
        let mut link = connect(&peer, config_for(&peer)).unwrap();
        let clock = Clock::new();
        wait_for_encoders(&mut link, &clock);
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
    let mut link = connect(&peer, config_for(&peer)).unwrap();
    let clock = Clock::new();
    wait_for_encoders(&mut link, &clock);
    link.start_move(Joints::new(0.05, 0.0, 0.0), Joints::splat(1.0))
        .unwrap();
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
