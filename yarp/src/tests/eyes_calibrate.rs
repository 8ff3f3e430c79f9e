//! The eyes calibrated over YARP (issue 21): the peer's cameras render the board from the
//! head's pose, the driver moves the neck and the eyes through the link, grabs a frame per
//! eye at each designed pose, detects the corners and fits; the offsets come back within
//! their sigma of the peer's truth.

use super::super::eyes::EyesSpec;
use super::super::eyes_drive::{EyesCameraStreams, EyesDrive, drive_eyes};
use super::super::name;
use super::super::peer::{Cameras, Peer, PeerConfig};
use super::super::stream::StreamReader;
use super::{Clock, config_for, connect, poll_until};
use headcal_core::Joints;
use headcal_core::eyes::chain::HeadAngles;
use headcal_core::eyes::design::{EyesDesignOptions, design_eyes_poses};
use headcal_core::eyes::detect::DetectOptions;
use headcal_core::eyes::estimate::{EyesOptions, EyesPrior};
use headcal_core::eyes::model::{Layout, Rig};
use headcal_core::eyes::procedure::EyesRun;
use headcal_core::eyes::sim::{EyesTruth, board_in_front_at};
use headcal_core::eyes::{BoardSpec, HeadVersion, Intrinsics};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

#[test]
fn the_eyes_offsets_come_back_from_the_peers_cameras_within_their_sigma() {
    let peer = Peer::start(PeerConfig {
        cameras: Some(Cameras::default()),
        ..PeerConfig::default()
    })
    .unwrap();
    let truth = peer.scene_truth().unwrap();
    let config = config_for(&peer);
    let generation = peer.config().generation;
    let camera = |side: &str| {
        let contact = name::query(
            peer.name_server(),
            &format!("/icub/cam/{side}"),
            Duration::from_secs(1),
        )
        .unwrap()
        .unwrap();
        StreamReader::open_camera(
            &contact,
            &format!("/headcal/eyes/{side}"),
            generation,
            Duration::from_secs(1),
            Duration::from_secs(5),
        )
        .unwrap()
    };
    let cameras = EyesCameraStreams {
        left: camera("left"),
        right: camera("right"),
    };
    let mut link = connect(&peer, config).unwrap();
    link.set_eyes(EyesSpec {
        limits_deg: [Some((-30.0, 30.0)); 3],
        speed_deg_s: [Some(40.0); 3],
        settle_s: 0.1,
        ..EyesSpec::icub_unknown()
    });
    let clock = Clock::new();
    poll_until(&mut link, &clock, "the eyes' encoders", |l| {
        l.eye_encoders().is_some()
    });
    // The neck as its calibration gave it: the truth, known to 0.05 degrees.
    let neck = peer.true_offsets();
    let prior = EyesPrior {
        neck_offsets: [neck.tilt, neck.swing, neck.pan],
        neck_sigma: [0.05f64.to_radians(); 3],
        pixel_sigma: 0.2,
    };
    let rig = Rig::new(
        HeadVersion::V2,
        Intrinsics::icub_genova11_left(),
        Intrinsics::icub_genova11_right(),
        BoardSpec::icub(),
    );
    // The technician's board about 0.6 m in front of the eyes at the head's home.
    let home = HeadAngles {
        neck: prior.neck_offsets,
        ..HeadAngles::default()
    };
    let nominal = EyesTruth {
        offsets: [0.0; 3],
        neck: prior.neck_offsets,
        board: board_in_front_at(&rig, &home, 0.6),
        mounts: [(0.0, 0.0); 2],
    };
    let poses = design_eyes_poses(
        &rig,
        &nominal,
        &prior,
        Layout { mount: false },
        &EyesDesignOptions {
            margin_px: 14.0,
            ..EyesDesignOptions::default()
        },
    );
    let mut run = EyesRun::new(poses);
    let started = Instant::now();
    drive_eyes(
        &mut link,
        &cameras,
        &mut run,
        &EyesDrive {
            board: BoardSpec::icub(),
            detect: DetectOptions::default(),
            neck_speed: Joints::splat(3.0),
            step_timeout: Duration::from_secs(20),
            origin: clock.origin(),
        },
        &AtomicBool::new(false),
    )
    .unwrap();
    let (e, pixel) = run.finish(&rig, &prior, &EyesOptions::default()).unwrap();
    eprintln!(
        "{} views in {:.1} s, lost {:?}; detector noise by the residuals {pixel:.3} px",
        run.views().len(),
        started.elapsed().as_secs_f64(),
        run.lost()
    );
    assert!(run.lost().is_empty(), "{:?}", run.lost());
    for k in 0..3 {
        let err = e.offsets[k] - truth.offsets[k];
        eprintln!(
            "offset {k}: {:+.4} deg (truth {:+.4}), sigma {:.4} deg, error {:.2} sigma",
            e.offsets[k].to_degrees(),
            truth.offsets[k].to_degrees(),
            e.sigma[k].to_degrees(),
            err / e.sigma[k]
        );
        assert!(e.sigma[k] < 0.1f64.to_radians());
        assert!(
            err.abs() < 4.0 * e.sigma[k],
            "offset {k}: {err} vs sigma {}",
            e.sigma[k]
        );
    }
}
