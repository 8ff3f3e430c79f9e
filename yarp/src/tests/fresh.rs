//! Readings newer than the command (issue 18): a stream keeps its newest messages, and a
//! head moved behind the link's back counts as moving until still, so that nothing reads
//! the pose it was moved away from.

use super::super::bottle::Generation;
use super::super::name;
use super::super::peer::{Peer, PeerConfig};
use super::super::stream::{QUEUE, StreamEvent, StreamReader};
use super::{Clock, config_for, connect, poll_until, wait_for_encoders};
use headcal_core::{ImuReading, Joints};
use std::time::{Duration, Instant};

#[test]
fn a_stream_not_drained_keeps_its_newest_messages() {
    // A fast encoder stream (1 kHz) left undrained for well over QUEUE messages: what is
    // drained is the newest QUEUE of them, the last one just arrived.
    let peer = Peer::start(PeerConfig {
        generation: Generation::V3,
        state_period: Duration::from_millis(1),
        ..PeerConfig::default()
    })
    .unwrap();
    let contact = name::query(
        peer.name_server(),
        "/icub/head/state:o",
        Duration::from_secs(1),
    )
    .unwrap()
    .expect("state:o is registered");
    let reader = StreamReader::open(
        &contact,
        "/probe/state",
        Generation::V3,
        Duration::from_secs(1),
        Duration::from_secs(2),
    )
    .unwrap();
    let start = Instant::now();
    while reader.dropped() < QUEUE as u64 {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "the stream is too slow"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let events = reader.drain();
    let drained = Instant::now();
    assert_eq!(events.len(), QUEUE);
    let at = |e: &StreamEvent| match e {
        StreamEvent::Data { at, .. } => *at,
        StreamEvent::Failed(e) => panic!("{e}"),
    };
    let newest = drained.duration_since(at(events.last().unwrap()));
    assert!(
        newest < Duration::from_millis(200),
        "newest is {newest:?} old"
    );
    // Oldest first, and none from the stream's first second.
    assert!(events.windows(2).all(|w| at(&w[0]) <= at(&w[1])));
    assert!(at(&events[0]) > start, "the oldest messages were kept");
}

#[test]
fn a_head_moved_behind_the_links_back_is_moving_until_still_then_read_anew() {
    for generation in [Generation::V3, Generation::V4] {
        let peer = Peer::start(PeerConfig {
            generation,
            ..PeerConfig::default()
        })
        .unwrap();
        let mut link = connect(&peer, config_for(&peer)).unwrap();
        let clock = Clock::new();
        wait_for_encoders(&mut link, &clock);
        // Idle and still for a while: not moving.
        let until = Instant::now() + Duration::from_millis(700);
        while Instant::now() < until {
            link.poll(clock.now()).unwrap();
            assert!(!link.is_moving());
            std::thread::sleep(Duration::from_millis(5));
        }
        link.take_imu();
        // Someone else moves the head: tilt to 8°, pan to -6° (the peer's 10°/s).
        assert!(peer.move_head(0, 8.0) && peer.move_head(2, -6.0));
        poll_until(&mut link, &clock, "the unasked motion seen", |l| {
            l.is_moving()
        });
        let notices = link.take_notices();
        assert!(
            notices
                .iter()
                .any(|n| n.contains("moved without a command from headcal")),
            "{notices:?}"
        );
        poll_until(&mut link, &clock, "the head still again", |l| {
            !l.is_moving()
        });
        assert!(
            !peer.is_moving(),
            "{generation:?}: not moving before the head stopped"
        );
        let moved = Joints::new(8f64.to_radians(), 0.0, -6f64.to_radians());
        assert!(
            (link.encoders() - moved).max_abs() < 1e-6,
            "{generation:?}: {}",
            link.encoders()
        );
        // The samples after it carry the new pose, and the accelerometer sees it.
        link.take_imu();
        let mut samples = Vec::new();
        poll_until(&mut link, &clock, "samples at the new pose", |l| {
            samples.extend(l.take_imu());
            samples.len() >= 20
        });
        let head = peer.config().head;
        let want = head.up_in_sensor(moved + peer.true_offsets());
        for (_, o) in samples {
            assert!((o.encoders - moved).max_abs() < 1e-6);
            let ImuReading::SpecificForce { force } = o.imu else {
                panic!("an accelerometer")
            };
            let up = nalgebra::Vector3::from(force).normalize();
            assert!(up.angle(&want) < 0.1, "{up:?} vs {want:?}");
        }
    }
}
