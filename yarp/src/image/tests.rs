//! The image layout against YARP's `ImageNetworkHeader` field by field, written out by hand
//! from the header's source (not from [`encode`]), and every refusal.

use super::*;
use crate::bottle::{self, Value};

/// A 2 x 1 RGB image: red then green.
fn two_pixels() -> Image {
    Image {
        pixel: PixelCode::Rgb,
        width: 2,
        height: 1,
        data: vec![255, 0, 0, 0, 255, 0],
    }
}

fn le(words: &[i32]) -> Vec<u8> {
    words.iter().flat_map(|w| w.to_le_bytes()).collect()
}

#[test]
fn the_header_is_yarps_word_for_word() {
    // ImageNetworkHeader.h (v4.0.0): listTag 256, listLen 4, paramNameTag 9, 'mat',
    // paramIdTag 9, id = createVocab32('r','g','b'), paramListTag 257, paramListLen 5,
    // depth 3, imgSize, quantum, width, height, paramBlobTag 12, paramBlobLen.
    let mat = i32::from_le_bytes(*b"mat\0");
    let rgb = i32::from_le_bytes(*b"rgb\0");
    // One row of 6 bytes padded to 8 (PAD_BYTES(6, 8) = 2): imgSize 8.
    let mut expected = le(&[256, 4, 9, mat, 9, rgb, 257, 5, 3, 8, 8, 2, 1, 12, 8]);
    expected.extend_from_slice(&[255, 0, 0, 0, 255, 0, 0, 0]);
    assert_eq!(encode(&two_pixels(), 8, Generation::V4), expected);
    assert_eq!(decode(&expected, Generation::V4).unwrap(), two_pixels());
}

#[test]
fn yarp_3_packs_quantum_and_top_is_low_in_one_word() {
    // ImageNetworkHeader.h (v3.12.3): NetInt16 quantum, then NetInt16 topIsLow = 1.
    let bytes = encode(&two_pixels(), 8, Generation::V3);
    assert_eq!(&bytes[40..44], &[8, 0, 1, 0]);
    assert_eq!(decode(&bytes, Generation::V3).unwrap(), two_pixels());
    // Read as 4.x, the word is a quantum of 65544: refused, and the hint names YARP 3.
    let err = decode(&bytes, Generation::V4).unwrap_err().to_string();
    assert!(err.contains("65544") && err.contains("YARP 3"), "{err}");
}

#[test]
fn the_header_reads_as_the_bottle_yarp_means_it_to_be() {
    // Held against the Bottle reader (written from YARP's Bottle sources): four items, the
    // vocabs, the specialised int list, the blob of padded rows.
    for generation in [Generation::V3, Generation::V4] {
        let bytes = encode(&two_pixels(), 8, generation);
        let items = bottle::decode(&bytes, generation).unwrap();
        let q = if generation == Generation::V3 {
            8 + 65536
        } else {
            8
        };
        assert_eq!(
            items,
            [
                Value::Vocab32(u32::from_le_bytes(*b"mat\0")),
                Value::Vocab32(u32::from_le_bytes(*b"rgb\0")),
                Value::List([3, 8, q, 2, 1].into_iter().map(Value::Int32).collect()),
                Value::Blob(vec![255, 0, 0, 0, 255, 0, 0, 0]),
            ],
            "{generation:?}"
        );
    }
}

#[test]
fn odd_widths_and_every_pixel_type_round_trip_through_any_alignment() {
    for pixel in [PixelCode::Rgb, PixelCode::Bgr, PixelCode::Mono] {
        for (width, height) in [(1, 1), (7, 3), (320, 240)] {
            let n = width * height * pixel.depth();
            let image = Image {
                pixel,
                width,
                height,
                data: (0..n).map(|i| (i * 31 % 251) as u8).collect(),
            };
            for quantum in [1, 4, 8] {
                for generation in [Generation::V3, Generation::V4] {
                    let bytes = encode(&image, quantum, generation);
                    let row = width * pixel.depth();
                    assert_eq!(
                        bytes.len(),
                        HEADER_BYTES + height * row.div_ceil(quantum) * quantum
                    );
                    assert_eq!(decode(&bytes, generation).unwrap(), image);
                }
            }
        }
    }
}

#[test]
fn grey_is_luma_and_knows_blue_from_red() {
    let rgb = two_pixels();
    assert_eq!(rgb.to_grey(), [76, 150]);
    let bgr = Image {
        pixel: PixelCode::Bgr,
        ..two_pixels()
    };
    // 255 in the first byte is blue now.
    assert_eq!(bgr.to_grey(), [29, 150]);
}

#[test]
fn what_is_not_an_image_is_refused_with_its_reason() {
    let good = encode(&two_pixels(), 8, Generation::V4);
    let v4 = Generation::V4;
    assert_eq!(decode(&good[..59], v4), Err(ImageError::Truncated(59)));
    // A Bottle of something else (an int and a string) is not an image.
    let ints = bottle::encode(
        &[Value::Int32(1), Value::String("x".into())],
        v4,
        bottle::ListStyle::Bottle,
    );
    let mut padded = ints.clone();
    padded.resize(64, 0);
    assert!(matches!(
        decode(&padded, v4),
        Err(ImageError::NotAnImage { word: 1, .. })
    ));
    let with = |k: usize, value: i32| {
        let mut b = good.clone();
        b[4 * k..4 * k + 4].copy_from_slice(&value.to_le_bytes());
        decode(&b, v4)
    };
    assert!(matches!(
        with(3, 0),
        Err(ImageError::NotAnImage { word: 3, .. })
    ));
    assert!(matches!(with(5, 7), Err(ImageError::PixelCode(7))));
    assert!(
        matches!(with(8, 1), Err(ImageError::Inconsistent(_))),
        "depth"
    );
    assert!(
        matches!(with(9, 6), Err(ImageError::Inconsistent(_))),
        "imgSize"
    );
    assert!(
        matches!(with(14, 9), Err(ImageError::Inconsistent(_))),
        "blob"
    );
    assert!(
        matches!(with(10, 0), Err(ImageError::Inconsistent(_))),
        "quantum 0"
    );
    assert!(
        matches!(with(11, -2), Err(ImageError::Inconsistent(_))),
        "width"
    );
    assert!(
        matches!(with(12, 0), Err(ImageError::Inconsistent(_))),
        "empty"
    );
    // A header asking for 2^30 pixels is refused before anything is allocated.
    let huge = with(11, 1 << 15).and(with(12, 1 << 15));
    assert!(matches!(huge, Err(ImageError::Inconsistent(_))));
    // Bytes missing from, or beyond, the pixels the header announces.
    let mut short = good.clone();
    short.pop();
    assert!(matches!(
        decode(&short, v4),
        Err(ImageError::Inconsistent(_))
    ));
    let mut long = good;
    long.push(0);
    assert!(matches!(
        decode(&long, v4),
        Err(ImageError::Inconsistent(_))
    ));
}
