//! End to end over real sockets: the core's `Calibration` driven through [`YarpLink`]
//! against the in-process [`peer`](super::peer), for both generations, and the failures a
//! robot link must survive. `cargo test -p headcal-yarp`.

mod calibrate;
mod camera;
mod driver;
mod eyes;
mod eyes_calibrate;
mod faults;
mod fresh;
mod garbage;
mod neck;

use super::bottle::Generation;
use super::peer::{Peer, PeerConfig};
use super::{HeadSpec, YarpConfig, YarpLink};
use crate::LinkError;
use headcal_core::{Joints, NoiseModel};
use std::time::{Duration, Instant};

/// The iCub head with fast speeds (tests finish quickly), assuming twice the peer's IMU
/// noise: as on a robot, the assumed noise is a bound, and the "upright within the noise
/// floor" verdict needs that margin not to fail on an unlucky draw.
pub fn spec_for(peer: &Peer) -> HeadSpec {
    HeadSpec {
        speed_limit: Joints::splat(3.0),
        settle_s: 0.1,
        noise: NoiseModel {
            accel_std: 2.0 * peer.config().accel_std,
            ..NoiseModel::paper()
        },
        ..HeadSpec::icub()
    }
}

/// Connects a link to `peer` with `config` and the peer's spec.
pub fn connect(peer: &Peer, config: YarpConfig) -> Result<YarpLink, LinkError> {
    YarpLink::connect(config, spec_for(peer))
}

/// A link configuration pointed at `peer`, with short timeouts.
pub fn config_for(peer: &Peer) -> YarpConfig {
    let p = peer.config();
    YarpConfig {
        name_server: peer.name_server().to_string(),
        robot: p.robot.clone(),
        imu_port: p.imu_port.clone(),
        imu_format: p.imu_format,
        // Generous: CI machines are shared, and a starved thread is not a robot fault.
        reply_timeout_s: 1.0,
        stream_timeout_s: 1.5,
        reconnect_s: 0.2,
        ..YarpConfig::default()
    }
}

pub fn peer(generation: Generation) -> Peer {
    Peer::start(PeerConfig {
        generation,
        ..PeerConfig::default()
    })
    .expect("the peer starts on 127.0.0.1")
}

/// The link's clock in a test: seconds since the test began, so that the peer's real
/// motion and the link's rules agree; a test of a rule alone passes its own numbers.
#[derive(Clone, Copy)]
pub struct Clock(Instant);

impl Clock {
    pub fn new() -> Clock {
        Clock(Instant::now())
    }

    pub fn now(&self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }

    /// When the clock's zero was.
    pub fn origin(&self) -> Instant {
        self.0
    }
}

/// Polls `link` until `f` holds; waits on the peer's sockets (real time), at most 5 s.
pub fn poll_until(
    link: &mut YarpLink,
    clock: &Clock,
    what: &str,
    mut f: impl FnMut(&mut YarpLink) -> bool,
) {
    let start = Instant::now();
    loop {
        link.poll(clock.now())
            .unwrap_or_else(|e| panic!("while waiting for {what}: {e}"));
        if f(link) {
            return;
        }
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Polls `link` until the encoder stream has delivered a reading (a move needs one).
pub fn wait_for_encoders(link: &mut YarpLink, clock: &Clock) {
    poll_until(link, clock, "an encoder reading", |l| {
        l.has_encoder_reading()
    });
}
