//! A full calibration against the peer, for each generation and IMU layout, and against
//! boards as issue 12 found real ones: a `fakeMotionControl` that never reports a move
//! done, eyes that move on their own during a neck calibration.

use super::super::bottle::Generation;
use super::super::config::YarpConfig;
use super::super::imu::ImuFormat;
use super::super::motion::{MoveDoneRule, MoveEnd};
use super::super::peer::{Peer, PeerConfig, Quirks};
use super::driver::{Outcome, run};
use super::{Clock, config_for, connect, peer};
use headcal_core::Method;
use std::time::Duration;

/// Calibrates through `config` and checks the result; returns how each move ended.
fn calibrate_with(peer: &Peer, config: YarpConfig, method: Method) -> Vec<MoveEnd> {
    let mut link = connect(peer, config).expect("connects to the peer");
    assert_eq!(
        link.generation(),
        peer.config().generation,
        "generation detected"
    );
    let clock = Clock::new();
    let (report, ends) = match run(&mut link, &clock, method, Duration::from_secs(60), |_| {}) {
        Outcome::Finished { report, ends } => (report, ends),
        Outcome::LinkFailed(e) => panic!("link failed: {e}"),
    };
    assert!(report.verdict.is_success(), "verdict: {:?}", report.verdict);
    let offsets = report.offsets.expect("a converged report has offsets");
    let err = offsets - peer.true_offsets();
    assert!(
        err.max_abs() < 0.02,
        "offsets {offsets} vs truth {} (error {err})",
        peer.true_offsets()
    );
    assert!(!link.is_moving());
    assert!(!ends.is_empty(), "moves were made");
    assert_eq!(
        peer.bad_handshakes(),
        0,
        "only the binary tcp carrier is spoken"
    );
    assert_eq!(peer.violations(), 0, "every request canonically encoded");
    ends
}

fn calibrate(peer: &Peer, method: Method) -> Vec<MoveEnd> {
    calibrate_with(peer, config_for(peer), method)
}

#[test]
fn yarp3_full_calibration() {
    calibrate(&peer(Generation::V3), Method::BroydenSafe);
}

#[test]
fn yarp4_full_calibration() {
    calibrate(&peer(Generation::V4), Method::BroydenSafe);
}

#[test]
fn yarp3_legacy_inertial_port() {
    let peer = Peer::start(PeerConfig {
        imu_format: ImuFormat::Legacy,
        imu_port: "{robot}/inertial".into(),
        ..PeerConfig::default()
    })
    .unwrap();
    calibrate(&peer, Method::BroydenSafe);
}

#[test]
fn icub_sim_prefix() {
    let peer = Peer::start(PeerConfig {
        robot: "/icubSim".into(),
        generation: Generation::V4,
        ..PeerConfig::default()
    })
    .unwrap();
    calibrate(&peer, Method::Designed);
}

/// A board like YARP's `fakeMotionControl` (issue 12): never done, stops ignored, targets
/// reached at once, no `IAxisInfo`.
fn fake_motion_control(generation: Generation) -> Peer {
    Peer::start(PeerConfig {
        generation,
        quirks: Quirks {
            never_done: true,
            ignores_stop: true,
            instant: true,
            no_axis_info: true,
            ..Quirks::default()
        },
        ..PeerConfig::default()
    })
    .unwrap()
}

#[test]
fn a_board_that_never_reports_done_still_calibrates() {
    // Issue 12: on fakeMotionControl every calibration ended "did not answer within 10s";
    // with the default rule the encoders end each move, and the link says so.
    for generation in [Generation::V3, Generation::V4] {
        let peer = fake_motion_control(generation);
        let ends = calibrate(&peer, Method::BroydenSafe);
        assert!(
            ends.iter().all(|&e| e == MoveEnd::EncodersSettled),
            "{generation:?}: {ends:?}"
        );
    }
}

#[test]
fn a_truthful_board_ends_moves_by_its_flag_when_told_to() {
    let peer = peer(Generation::V4);
    let config = YarpConfig {
        move_done: MoveDoneRule::Board,
        ..config_for(&peer)
    };
    let ends = calibrate_with(&peer, config, Method::BroydenSafe);
    assert!(ends.iter().all(|&e| e == MoveEnd::BoardDone), "{ends:?}");
}

#[test]
fn moving_eyes_neither_block_nor_are_stopped_by_a_neck_calibration() {
    // The eyes (axes 3-5) move the whole time. Moves end by the board's flag only, so a
    // check that included the eyes would never say done; and no stop may reach them.
    for generation in [Generation::V3, Generation::V4] {
        let peer = Peer::start(PeerConfig {
            generation,
            eyes_moving: true,
            ..PeerConfig::default()
        })
        .unwrap();
        let config = YarpConfig {
            move_done: MoveDoneRule::Board,
            ..config_for(&peer)
        };
        calibrate_with(&peer, config, Method::BroydenSafe);
        assert!(
            peer.eyes_are_moving(),
            "{generation:?}: the eyes still move"
        );
        assert_eq!(
            peer.stops()[3..],
            [0, 0, 0],
            "{generation:?}: no stop reached the eyes"
        );
        let reached_eyes: Vec<String> = peer
            .commands()
            .into_iter()
            .filter(|c| touches_eyes(c))
            .collect();
        assert!(
            reached_eyes.is_empty(),
            "{generation:?}: calls that reach the eyes: {reached_eyes:?}"
        );
    }
}

/// Whether a request (in YARP's text form) moves, stops or waits for an eye axis.
fn touches_eyes(c: &str) -> bool {
    let words: Vec<&str> = c.split_whitespace().collect();
    match words.as_slice() {
        // 3.x: `[set] [pos] j deg`, `[get] [don] j`, `[set] [sto] j`...
        [_, key, j, ..] if ["[pos]", "[vel]", "[don]", "[sto]"].contains(key) => {
            j.parse::<usize>().map_or(true, |j| j >= 3)
        }
        // 4.x: the All calls act on the eyes too; One and Group calls name their axes.
        [name, ..] if name.contains("AllRPC") => !name.contains("getEncoderAllRPC"),
        [name, args @ ..] if name.contains("RPC") => args.iter().any(|a| {
            a.trim_matches(|ch| ch == '(' || ch == ')')
                .parse::<usize>()
                .is_ok_and(|j| j >= 3)
                && !a.contains('.')
        }),
        _ => false,
    }
}
