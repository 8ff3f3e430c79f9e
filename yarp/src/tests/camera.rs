//! The cameras' streams (issue 21): an `ImageOf<PixelRgb>` port read as YARP writes it,
//! for both generations, keeping only the newest frames.

use super::super::bottle::Generation;
use super::super::image::PixelCode;
use super::super::name;
use super::super::peer::{Cameras, Peer, PeerConfig, Side, test_pattern};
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
            let cameras = Cameras::default();
            let (_peer, reader) = camera(generation, cameras, side);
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
