//! A full calibration against the peer, for each generation and IMU layout.

use super::super::bottle::Generation;
use super::super::imu::ImuFormat;
use super::super::peer::{Peer, PeerConfig};
use super::driver::{Outcome, run};
use super::{config_for, connect, peer};
use crate::link::HeadLink;
use headcal_core::Method;
use std::time::Duration;

fn calibrate(peer: &Peer, method: Method) {
    let mut link = connect(peer, config_for(peer)).expect("connects to the peer");
    assert_eq!(
        link.generation(),
        peer.config().generation,
        "generation detected"
    );
    let report = match run(&mut link, method, Duration::from_secs(60), |_| {}) {
        Outcome::Finished(r) => r,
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
    assert_eq!(
        peer.bad_handshakes(),
        0,
        "only the binary tcp carrier is spoken"
    );
    assert_eq!(peer.violations(), 0, "every request canonically encoded");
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
