//! The eyes' joints through the link (issue 21): head axes 3-5 on the same board as the
//! neck, moved only with known limits and speeds, refused before anything is sent
//! otherwise, and stopped with the neck once the link has moved them.

use super::super::bottle::Generation;
use super::super::eyes::EyesSpec;
use super::super::peer::{Peer, PeerConfig};
use super::{Clock, config_for, connect, poll_until, wait_for_encoders};
use crate::LinkError;

fn known() -> EyesSpec {
    EyesSpec {
        limits_deg: [Some((-30.0, 30.0)), Some((-30.0, 30.0)), Some((0.0, 50.0))],
        speed_deg_s: [Some(20.0); 3],
        ..EyesSpec::icub_unknown()
    }
}

fn moves(peer: &Peer) -> Vec<String> {
    peer.commands()
        .into_iter()
        .filter(|c| {
            c.contains("pos") || c.contains("vel") || c.contains("Move") || c.contains("Speed")
        })
        .collect()
}

#[test]
fn the_eyes_are_not_moved_while_their_limits_or_speeds_are_unknown() {
    let peer = Peer::start(PeerConfig::default()).unwrap();
    let mut link = connect(&peer, config_for(&peer)).unwrap();
    let clock = Clock::new();
    wait_for_encoders(&mut link, &clock);
    let before = moves(&peer);
    match link.start_eye_move([1.0, 0.0, 5.0]) {
        Err(LinkError::Refused(m)) => assert!(m.contains("not configured"), "{m}"),
        other => panic!("{other:?}"),
    }
    link.set_eyes(EyesSpec::icub_unknown());
    poll_until(&mut link, &clock, "the eyes' encoders", |l| {
        l.eye_encoders().is_some()
    });
    match link.start_eye_move([1.0, 0.0, 5.0]) {
        Err(LinkError::Refused(m)) => {
            assert!(m.contains("eyes tilt joint's limits are unknown"), "{m}")
        }
        other => panic!("{other:?}"),
    }
    link.set_eyes(known());
    poll_until(&mut link, &clock, "the eyes' encoders", |l| {
        l.eye_encoders().is_some()
    });
    match link.start_eye_move([0.0, 0.0, -2.0]) {
        Err(LinkError::Refused(m)) => assert!(m.contains("outside its limits"), "{m}"),
        other => panic!("{other:?}"),
    }
    assert_eq!(moves(&peer), before, "a refused eye move sent nothing");
    assert_eq!(peer.encoders()[3..], [0.0; 3]);
    // The same filter sees a move that is sent.
    link.start_eye_move([1.0, 0.0, 5.0]).unwrap();
    assert_ne!(moves(&peer), before);
}

#[test]
fn an_eye_move_arrives_and_a_stop_halts_the_eyes_with_the_neck() {
    for generation in [Generation::V3, Generation::V4] {
        let peer = Peer::start(PeerConfig {
            generation,
            ..PeerConfig::default()
        })
        .unwrap();
        let mut link = connect(&peer, config_for(&peer)).unwrap();
        let clock = Clock::new();
        wait_for_encoders(&mut link, &clock);
        link.set_eyes(known());
        poll_until(&mut link, &clock, "the eyes' encoders", |l| {
            l.eye_encoders().is_some()
        });
        link.start_eye_move([2.0, -3.0, 4.0]).unwrap();
        assert!(link.eyes_moving());
        poll_until(&mut link, &clock, "the eyes' arrival", |l| !l.eyes_moving());
        assert_eq!(peer.encoders()[3..], [2.0, -3.0, 4.0], "{generation:?}");
        // A long move, stopped halfway: the eyes stop where they are.
        link.start_eye_move([20.0, 20.0, 40.0]).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(300));
        link.stop().unwrap();
        assert!(!link.eyes_moving());
        let stops = peer.stops();
        assert!(
            stops[3..].iter().all(|&n| n >= 1),
            "{generation:?}: {stops:?}"
        );
        let at = peer.encoders();
        std::thread::sleep(std::time::Duration::from_millis(300));
        assert_eq!(peer.encoders(), at, "{generation:?}: the eyes kept moving");
        assert!(at[5] < 40.0, "{generation:?}: {at:?}");
    }
}
