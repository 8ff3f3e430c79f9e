//! The cameras' streams (issue 21): an `ImageOf<PixelRgb>` port read as YARP writes it,
//! for both generations, keeping only the newest frames.

use super::super::bottle::Generation;
use super::super::image::PixelCode;
use super::super::name;
use super::super::peer::{Cameras, Peer, PeerConfig, Show, Side, test_pattern};
use super::super::stream::{IMAGE_QUEUE, StreamEvent, StreamReader};
use std::time::{Duration, Instant};

fn camera(
    generation: Generation,
    cameras: Cameras,
    side: &str,
) -> (Peer, StreamReader<super::super::image::Image>) {
    let peer = Peer::start(PeerConfig {
        generation,
        cameras: Some(cameras),
        ..PeerConfig::default()
    })
    .unwrap();
    let contact = name::query(
        peer.name_server(),
        &format!("/icub/cam/{side}"),
        Duration::from_secs(1),
    )
    .unwrap()
    .expect("the camera is registered");
    let reader = StreamReader::open_camera(
        &contact,
        "/probe/cam",
        generation,
        Duration::from_secs(1),
        Duration::from_secs(2),
    )
    .unwrap();
    (peer, reader)
}

/// The frame number the peer's pattern carries in its first pixel.
fn frame_number(image: &super::super::image::Image) -> u64 {
    u64::from(image.data[0]) | (u64::from(image.data[1]) << 8)
}

#[test]
fn both_generations_read_the_icubs_320_by_240_frames() {
    for generation in [Generation::V3, Generation::V4] {
        for (side, which) in [("left", Side::Left), ("right", Side::Right)] {
            let cameras = Cameras {
                show: Show::TestPattern,
                ..Cameras::default()
            };
            let (_peer, reader) = camera(generation, cameras.clone(), side);
            let start = Instant::now();
            let image = loop {
                assert!(start.elapsed() < Duration::from_secs(10), "no frame");
                match reader.drain().into_iter().next_back() {
                    Some(StreamEvent::Data { items, .. }) => break items,
                    Some(StreamEvent::Failed(e)) => panic!("{generation:?} {side}: {e}"),
                    None => std::thread::sleep(Duration::from_millis(10)),
                }
            };
            assert_eq!(
                (image.width, image.height, image.pixel),
                (320, 240, PixelCode::Rgb)
            );
            let n = frame_number(&image);
            assert_eq!(
                image,
                test_pattern(&cameras, which, n),
                "{generation:?} {side}"
            );
        }
    }
}

#[test]
fn an_undrained_camera_keeps_its_newest_frames_only() {
    let cameras = Cameras {
        width: 31,
        height: 7,
        period: Duration::from_millis(2),
        quantum: 8,
        show: Show::TestPattern,
    };
    let (_peer, reader) = camera(Generation::V4, cameras, "left");
    let start = Instant::now();
    while reader.dropped() < 20 {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "the camera stalled"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let frames: Vec<u64> = reader
        .drain()
        .into_iter()
        .map(|e| match e {
            StreamEvent::Data { items, .. } => frame_number(&items),
            StreamEvent::Failed(e) => panic!("{e}"),
        })
        .collect();
    assert!(frames.len() <= IMAGE_QUEUE, "{frames:?}");
    // Consecutive, and newer than the ones dropped.
    assert!(frames.windows(2).all(|w| w[1] == w[0] + 1), "{frames:?}");
    assert!(frames[0] >= 20, "{frames:?}");
}

/// The newest frame of `reader`, waiting up to 20 s.
fn newest(reader: &StreamReader<super::super::image::Image>) -> super::super::image::Image {
    let start = Instant::now();
    loop {
        assert!(start.elapsed() < Duration::from_secs(20), "no frame");
        if let Some(e) = reader.drain().into_iter().next_back() {
            match e {
                StreamEvent::Data { items, .. } => return items,
                StreamEvent::Failed(e) => panic!("{e}"),
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The corners the detector finds in a frame off the wire.
fn corners(image: &super::super::image::Image) -> Vec<nalgebra::Vector2<f64>> {
    use headcal_core::eyes::BoardSpec;
    use headcal_core::eyes::detect::{DetectOptions, detect_board};
    use headcal_core::eyes::image::GrayImage;
    let grey = GrayImage {
        width: image.width,
        height: image.height,
        data: image
            .to_grey()
            .into_iter()
            .map(|v| f32::from(v) / 255.0)
            .collect(),
    };
    detect_board(&grey, &BoardSpec::icub(), &DetectOptions::default())
        .expect("the board is found in the peer's frame")
        .corners
}

/// Where the core's model puts the corners for the peer's truth at `encoders` (degrees).
fn predicted(
    peer: &Peer,
    encoders: [f64; 6],
    eye: headcal_core::eyes::Eye,
) -> Vec<nalgebra::Vector2<f64>> {
    use headcal_core::eyes::chain::HeadAngles;
    use headcal_core::eyes::model::{Layout, Rig, View, predict};
    use headcal_core::eyes::{BoardSpec, HeadVersion, Intrinsics};
    let truth = peer.scene_truth().expect("the peer renders the board");
    let rig = Rig::new(
        HeadVersion::V2,
        Intrinsics::icub_genova11_left(),
        Intrinsics::icub_genova11_right(),
        BoardSpec::icub(),
    );
    let d = |k: usize| encoders[k].to_radians();
    let view = View {
        encoders: HeadAngles {
            neck: [d(0), d(1), d(2)],
            tilt: d(3),
            version: d(4),
            vergence: d(5),
        },
        eye,
        corners: Vec::new(),
    };
    let layout = Layout { mount: true };
    predict(&rig, layout, &truth.parameters(layout), &view, false)
        .expect("in the model")
        .0
}

fn rms(a: &[nalgebra::Vector2<f64>], b: &[nalgebra::Vector2<f64>]) -> f64 {
    assert_eq!(a.len(), b.len());
    (a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm_squared())
        .sum::<f64>()
        / a.len() as f64)
        .sqrt()
}

#[test]
fn the_cameras_show_the_board_where_the_head_and_eyes_pose_puts_it() {
    use headcal_core::eyes::Eye;
    let (peer, left) = camera(Generation::V4, Cameras::default(), "left");
    let contact = name::query(
        peer.name_server(),
        "/icub/cam/right",
        Duration::from_secs(1),
    )
    .unwrap()
    .expect("the right camera is registered");
    let right = StreamReader::open_camera(
        &contact,
        "/probe/camr",
        Generation::V4,
        Duration::from_secs(1),
        Duration::from_secs(2),
    )
    .unwrap();
    let home = peer.encoders();
    for (reader, eye) in [(&left, Eye::Left), (&right, Eye::Right)] {
        let seen = corners(&newest(reader));
        let e = rms(&seen, &predicted(&peer, home, eye));
        assert!(e < 0.3, "{eye:?} at home: corners {e:.3} px from the model");
    }
    // Version by 4 degrees and the tilt by 3: the board moves in the image as the eye
    // chain says, by about 19 pixels.
    assert!(peer.move_head(4, 4.0) && peer.move_head(3, 3.0));
    let start = Instant::now();
    while peer.encoders()[3..5] != [3.0, 4.0] {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "the head did not arrive"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let moved = peer.encoders();
    // A frame begun before the head arrived may still be on its way: take one begun after.
    let mut frame = newest(&left);
    let first = frame_number(&frame);
    while frame_number(&frame) < first + 2 {
        frame = newest(&left);
    }
    let seen = corners(&frame);
    let e = rms(&seen, &predicted(&peer, moved, Eye::Left));
    let shift = rms(&seen, &predicted(&peer, home, Eye::Left));
    assert!(e < 0.3, "after the move: corners {e:.3} px from the model");
    assert!(shift > 10.0, "the board moved only {shift:.1} px");
}
