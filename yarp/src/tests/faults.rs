//! The failures a robot link must survive: a robot that is not there, a port that vanishes
//! mid-calibration, a reply that comes late or never, a stream that falls silent, a move
//! outside the limits. Each gives a clear `LinkError`, the head stopped, nothing commanded
//! blindly afterwards. The link's rules run on the test's clock; waits are only for what
//! the peer's real sockets do.

use super::super::bottle::Generation;
use super::super::peer::PeerPort;
use super::super::{HeadSpec, YarpConfig, YarpLink};
use super::driver::{Outcome, Progress, run};

use super::{Clock, config_for, connect, peer, poll_until, wait_for_encoders};
use crate::LinkError;
use headcal_core::{Joints, Method};
use std::io::Write;
use std::net::{TcpListener, TcpStream};
use std::time::{Duration, Instant};

/// Runs a calibration and does `fault` mid-calibration (the first pose measured, the head
/// moving: the hardest moment to lose something); the run must end in a link error.
fn fail_mid_move(link: &mut YarpLink, clock: &Clock, mut fault: impl FnMut()) -> LinkError {
    let mut done = false;
    let outcome = run(
        link,
        clock,
        Method::BroydenSafe,
        Duration::from_secs(30),
        |p: Progress| {
            if p.moves == 1 && p.moving && !done {
                fault();
                done = true;
            }
        },
    );
    match outcome {
        Outcome::LinkFailed(e) => e,
        Outcome::Finished { report, .. } => {
            panic!("finished despite the fault: {:?}", report.verdict)
        }
    }
}

/// Waits (real time: the peer's threads) until `f` holds, at most 5 s.
fn wait_until(what: &str, mut f: impl FnMut() -> bool) {
    let start = Instant::now();
    while !f() {
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// After a failure: the head has stopped, and a new move is refused without a word sent.
fn assert_stopped_and_refusing(link: &mut YarpLink, peer: &super::super::peer::Peer) {
    wait_until("the head to stop", || !peer.is_moving());
    let sent = peer.commands().len();
    assert!(link.start_move(Joints::ZERO, Joints::splat(0.1)).is_err());
    assert_eq!(
        peer.commands().len(),
        sent,
        "nothing commanded after the failure"
    );
    assert!(!link.is_moving());
}

#[test]
fn robot_not_there() {
    let free = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap();
    let config = YarpConfig {
        name_server: free.to_string(),
        connect_timeout_s: 0.5,
        ..YarpConfig::default()
    };
    match YarpLink::connect(config, HeadSpec::icub()) {
        Err(e @ LinkError::Disconnected(_)) => {
            // Issue 12: the start-up error names the address and what to do, once.
            let text = e.to_string();
            let expected = format!(
                "no YARP name server at {free} (is `yarpserver` running? \
                 `--yarp-name-server` sets the address): "
            );
            assert!(text.starts_with(&expected), "{text}");
            assert!(!text.contains("link lost"), "{text}");
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("connected to nothing"),
    }
}

#[test]
fn robot_not_running_or_wrong_prefix() {
    let peer = peer(Generation::V3);
    let config = YarpConfig {
        robot: "/icubSim".into(),
        ..config_for(&peer)
    };
    match connect(&peer, config) {
        Err(LinkError::Disconnected(m)) => {
            assert!(
                m.contains("/icubSim/head/rpc:i") && m.contains("prefix"),
                "{m}"
            )
        }
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("connected to a robot that is not there"),
    }
}

#[test]
fn imu_port_vanishes_mid_calibration() {
    for generation in [Generation::V3, Generation::V4] {
        let mut peer = peer(generation);
        let mut link = connect(&peer, config_for(&peer)).unwrap();
        let clock = Clock::new();
        match fail_mid_move(&mut link, &clock, || peer.vanish(PeerPort::Imu)) {
            LinkError::Disconnected(m) => {
                assert!(
                    m.contains("measures:o") && m.contains("head stopped"),
                    "{m}"
                )
            }
            e => panic!("wrong error {e}"),
        }
        assert_stopped_and_refusing(&mut link, &peer);
        // The port is gone for good: the link keeps saying so, and says why it cannot
        // reconnect once, however often it tries.
        for k in 1..=5 {
            assert!(matches!(
                link.poll(100.0 * f64::from(k)),
                Err(LinkError::Disconnected(_))
            ));
        }
        let reasons: Vec<String> = link
            .take_notices()
            .into_iter()
            .filter(|n| n.starts_with("cannot reconnect"))
            .collect();
        assert_eq!(reasons.len(), 1, "{reasons:?}");
        assert!(
            reasons[0].contains("does not know") && reasons[0].contains("measures:o"),
            "{reasons:?}"
        );
    }
}

/// A link lost to a vanished stream still stops the board, on a fresh RPC connection: what
/// the hub relies on when it hands a STOP to a lost link (issue 17; the hub used to send a
/// lost link nothing).
#[test]
fn a_lost_link_still_stops_the_board_on_a_fresh_connection() {
    for generation in [Generation::V3, Generation::V4] {
        let mut peer = peer(generation);
        let mut link = connect(&peer, config_for(&peer)).unwrap();
        let clock = Clock::new();
        fail_mid_move(&mut link, &clock, || peer.vanish(PeerPort::Imu));
        assert!(link.poll(50.0).is_err(), "{generation:?}: still lost");
        let before = peer.stops();
        link.stop().expect("the stop reaches the board");
        let after = peer.stops();
        assert!(
            (0..3).all(|a| after[a] > before[a]),
            "{generation:?}: {before:?} -> {after:?}"
        );
    }
}

#[test]
fn control_board_vanishes_mid_calibration() {
    let mut peer = peer(Generation::V4);
    let mut link = connect(&peer, config_for(&peer)).unwrap();
    let e = fail_mid_move(&mut link, &Clock::new(), || peer.vanish(PeerPort::Rpc));
    assert!(
        matches!(e, LinkError::Disconnected(_)),
        "a vanished board is a lost link: {e}"
    );
    assert!(!link.is_moving());
}

#[test]
fn late_reply_times_out_stops_and_reconnects_idle() {
    let peer = peer(Generation::V3);
    let mut link = connect(&peer, config_for(&peer)).unwrap();
    let clock = Clock::new();
    match fail_mid_move(&mut link, &clock, || {
        peer.set_reply_delay(Duration::from_millis(3000))
    }) {
        LinkError::Timeout(m) => {
            assert!(m.contains("rpc:i") && m.contains("did not answer"), "{m}")
        }
        e => panic!("wrong error {e}"),
    }
    // The peer carried out the stop even though its answer came too late to confirm it.
    assert_stopped_and_refusing(&mut link, &peer);
    // Replies come on time again: the link reconnects, idle, and nothing is resumed.
    peer.set_reply_delay(Duration::ZERO);
    let sent = peer.commands().len();
    wait_until("the link to reconnect", || link.poll(clock.now()).is_ok());
    assert!(!link.is_moving());
    let after: Vec<String> = peer.commands()[sent..].to_vec();
    assert!(
        after
            .iter()
            .all(|c| !c.contains("[pos]") && !c.contains("[vel]")),
        "reconnecting commanded a move: {after:?}"
    );
    wait_for_encoders(&mut link, &clock);
    assert!(link.start_move(Joints::ZERO, Joints::splat(0.5)).is_ok());
    poll_until(&mut link, &clock, "the move back", |l| !l.is_moving());
}

#[test]
fn reply_that_never_comes() {
    let peer = peer(Generation::V4);
    let mut link = connect(&peer, config_for(&peer)).unwrap();
    let clock = Clock::new();
    wait_for_encoders(&mut link, &clock);
    peer.set_reply_delay(Duration::from_secs(30));
    let t = Instant::now();
    match link.start_move(Joints::new(0.1, 0.0, 0.0), Joints::splat(0.5)) {
        Err(LinkError::Timeout(m)) => assert!(m.contains("nws/rpc:i"), "{m}"),
        other => panic!("expected a timeout, got {other:?}"),
    }
    assert!(t.elapsed() < Duration::from_secs(6), "gave up in time");
    assert!(!link.is_moving());
    assert!(link.poll(clock.now()).is_err(), "the link stays faulted");
}

#[test]
fn silent_imu_stream() {
    let peer = peer(Generation::V3);
    let mut link = connect(&peer, config_for(&peer)).unwrap();
    match fail_mid_move(&mut link, &Clock::new(), || {
        peer.set_silent(PeerPort::Imu, true)
    }) {
        LinkError::Timeout(m) => assert!(m.contains("measures:o"), "{m}"),
        e => panic!("wrong error {e}"),
    }
    assert_stopped_and_refusing(&mut link, &peer);
}

#[test]
fn moves_outside_the_limits_are_refused_unsent() {
    let peer = peer(Generation::V3);
    let mut link = connect(&peer, config_for(&peer)).unwrap();
    let clock = Clock::new();
    wait_for_encoders(&mut link, &clock);
    let sent = peer.commands().len();
    for (target, speed) in [
        (Joints::new(2.0, 0.0, 0.0), Joints::splat(0.5)),
        (Joints::new(f64::NAN, 0.0, 0.0), Joints::splat(0.5)),
        (Joints::ZERO, Joints::splat(0.0)),
        (Joints::ZERO, Joints::splat(f64::INFINITY)),
    ] {
        assert!(matches!(
            link.start_move(target, speed),
            Err(LinkError::Refused(_))
        ));
    }
    assert_eq!(peer.commands().len(), sent);
    // The bridge's refusal is not a fault: a good move still goes.
    assert!(
        link.start_move(Joints::new(0.05, 0.0, 0.0), Joints::splat(0.5))
            .is_ok()
    );
    link.poll(clock.now()).unwrap();
}

#[test]
fn no_move_before_the_first_poll_or_the_first_reading() {
    let peer = peer(Generation::V3);
    let mut link = connect(&peer, config_for(&peer)).unwrap();
    let sent = peer.commands().len();
    match link.start_move(Joints::new(0.05, 0.0, 0.0), Joints::splat(0.5)) {
        Err(LinkError::Refused(m)) => assert!(m.contains("not been polled"), "{m}"),
        other => panic!("{other:?}"),
    }
    assert_eq!(peer.commands().len(), sent, "nothing sent");
    assert!(!link.is_moving());
}

#[test]
fn speed_is_capped_at_the_limit() {
    let peer = peer(Generation::V3);
    let spec = HeadSpec {
        speed_limit: Joints::splat(0.2),
        ..super::spec_for(&peer)
    };
    let mut link = YarpLink::connect(config_for(&peer), spec).unwrap();
    wait_for_encoders(&mut link, &Clock::new());
    link.start_move(Joints::new(0.05, 0.0, 0.0), Joints::splat(5.0))
        .unwrap();
    let vel: Vec<String> = peer
        .commands()
        .into_iter()
        .filter(|c| c.contains("[vel]"))
        .collect();
    assert_eq!(vel.len(), 3);
    let cap = 0.2f64.to_degrees();
    for c in vel {
        let v: f64 = c.rsplit(' ').next().unwrap().parse().unwrap();
        assert!((v - cap).abs() < 1e-9, "{c}");
    }
}

#[test]
fn the_peer_notices_a_text_carrier() {
    // The check behind `bad_handshakes() == 0` in every calibration test works.
    let peer = peer(Generation::V3);
    let rpc = super::super::name::query(
        peer.name_server(),
        "/icub/head/rpc:i",
        Duration::from_secs(1),
    )
    .unwrap()
    .unwrap();
    let mut s = TcpStream::connect(rpc.socket_addr().unwrap()).unwrap();
    s.write_all(b"CONNECT /intruder\n").unwrap();
    wait_until("the refusal", || peer.bad_handshakes() == 1);
}

#[test]
fn no_move_on_stale_encoders() {
    // Virtual time: the last reading is 2 s old when the move comes, without waiting 2 s.
    let peer = peer(Generation::V3);
    let mut link = connect(&peer, config_for(&peer)).unwrap();
    let mut t = 0.0;
    poll_until(&mut link, &Clock::new(), "an encoder reading", |l| {
        l.has_encoder_reading()
    });
    peer.set_silent(PeerPort::State, true);
    // What was in flight when the stream fell silent arrives (real time, the socket's),
    // and is read at t = 0.
    std::thread::sleep(Duration::from_millis(50));
    link.poll(t).unwrap();
    t += 2.0;
    link.poll(t).unwrap();
    let sent = peer.commands().len();
    match link.start_move(Joints::new(0.05, 0.0, 0.0), Joints::splat(0.5)) {
        Err(LinkError::Timeout(m)) => assert!(m.contains("state:o"), "{m}"),
        other => panic!("expected a timeout, got {other:?}"),
    }
    let after = peer.commands()[sent..].to_vec();
    assert!(
        after.iter().all(|c| c.contains("[sto]")),
        "only stops after a stale reading: {after:?}"
    );
}

#[test]
fn a_port_that_comes_back_is_reconnected_idle() {
    let mut peer = peer(Generation::V4);
    let mut link = connect(&peer, config_for(&peer)).unwrap();
    let clock = Clock::new();
    wait_for_encoders(&mut link, &clock);
    link.start_move(Joints::new(0.3, 0.0, 0.0), Joints::splat(0.2))
        .unwrap();
    link.poll(clock.now()).unwrap();
    peer.vanish(PeerPort::Imu);
    wait_until("the failure", || link.poll(clock.now()).is_err());
    assert_stopped_and_refusing(&mut link, &peer);
    peer.restore(PeerPort::Imu).unwrap();
    let sent = peer.commands().len();
    wait_until("the reconnect", || link.poll(clock.now()).is_ok());
    assert!(!link.is_moving(), "nothing resumed");
    let after = peer.commands()[sent..].to_vec();
    assert!(
        after.iter().all(|c| !c.contains("positionMove")),
        "reconnecting commanded a move: {after:?}"
    );
    poll_until(&mut link, &clock, "IMU samples again", |l| {
        !l.take_imu().is_empty()
    });
}
