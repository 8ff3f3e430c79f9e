//! End to end over real sockets: the core's `Calibration` driven through [`YarpLink`]
//! against the in-process [`peer`](super::peer), for both generations, and the failures a
//! robot link must survive. `cargo test -p headcal-bridge yarp`.

mod calibrate;
mod driver;
mod faults;

use super::peer::{Peer, PeerConfig};
use super::{Generation, YarpConfig};
use headcal_core::{Joints, NoiseModel};

/// A link configuration pointed at `peer`, with fast speeds so tests finish quickly.
pub fn config_for(peer: &Peer) -> YarpConfig {
    let p = peer.config();
    YarpConfig {
        name_server: peer.name_server().to_string(),
        robot: p.robot.clone(),
        imu_port: p.imu_port.clone(),
        imu_format: p.imu_format,
        speed_limit: Joints::splat(3.0),
        noise: NoiseModel {
            accel_std: p.accel_std,
            ..NoiseModel::paper()
        },
        reply_timeout_s: 0.5,
        stream_timeout_s: 0.5,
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
