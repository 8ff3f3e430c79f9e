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

/// The peer with its cameras, the driver's link and camera streams, the rig, the prior (the
/// neck's truth known to 0.05 degrees), the designed run and the link's clock.
struct Setup {
    peer: Peer,
    link: super::super::YarpLink,
    cameras: EyesCameraStreams,
    rig: Rig,
    prior: EyesPrior,
    run: EyesRun,
    clock: Clock,
}

fn setup() -> Setup {
    let peer = Peer::start(PeerConfig {
        cameras: Some(Cameras::default()),
        ..PeerConfig::default()
    })
    .unwrap();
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
    Setup {
        run: EyesRun::new(poses),
        peer,
        link,
        cameras,
        rig,
        prior,
        clock,
    }
}

fn drive(clock: &Clock) -> EyesDrive {
    EyesDrive {
        board: BoardSpec::icub(),
        detect: DetectOptions::default(),
        neck_speed: Joints::splat(3.0),
        step_timeout: Duration::from_secs(20),
        origin: clock.origin(),
    }
}

#[test]
fn the_eyes_offsets_come_back_from_the_peers_cameras_within_their_sigma() {
    let Setup {
        peer,
        mut link,
        cameras,
        rig,
        prior,
        mut run,
        clock,
    } = setup();
    let truth = peer.scene_truth().unwrap();
    let started = Instant::now();
    drive_eyes(
        &mut link,
        &cameras,
        &mut run,
        &drive(&clock),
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

#[test]
fn a_stop_during_the_eyes_run_halts_the_neck_and_the_eyes_and_ends_it() {
    let Setup {
        peer,
        mut link,
        cameras,
        mut run,
        clock,
        ..
    } = setup();
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let pressed = std::sync::Arc::clone(&stop);
    let presser = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(1500));
        pressed.store(true, std::sync::atomic::Ordering::SeqCst);
        Instant::now()
    });
    let result = drive_eyes(&mut link, &cameras, &mut run, &drive(&clock), &stop);
    let returned = Instant::now();
    let pressed_at = presser.join().unwrap();
    assert!(
        matches!(
            result,
            Err(super::super::eyes_drive::EyesDriveError::Stopped)
        ),
        "{result:?}"
    );
    let latency = returned.saturating_duration_since(pressed_at);
    assert!(
        latency < Duration::from_millis(500),
        "stopped after {latency:?}"
    );
    let stops = peer.stops();
    assert!(
        stops[..3].iter().all(|&n| n >= 1),
        "the neck was not stopped: {stops:?}"
    );
    assert!(run.views().len() < 16, "the run went on");
    let at = peer.encoders();
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(peer.encoders(), at, "the head kept moving after the stop");
}
