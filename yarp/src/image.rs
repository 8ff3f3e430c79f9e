//! Camera images as YARP sends them (`yarp::sig::ImageOf<PixelRgb>` and `PixelMono` on the
//! iCub's `/icub/cam/left` and `/icub/cam/right`): decoded and encoded exactly as YARP's
//! `Image::read` / `Image::write` lay them out, for the eyes' calibration (issue 21).
//!
//! The layout is YARP's `ImageNetworkHeader` (`src/libYARP_sig/src/yarp/sig/
//! ImageNetworkHeader.h`; tags v3.12.3 = 41fb7648, v4.0.0 = f0caf100), fifteen
//! little-endian 32-bit words that also read as a Bottle, then the raw pixels:
//!
//! | word | value | meaning |
//! |---|---|---|
//! | 0, 1 | 256, 4 | `BOTTLE_TAG_LIST`, four items |
//! | 2, 3 | 9, `mat` | `BOTTLE_TAG_VOCAB32`, the vocab `mat` |
//! | 4, 5 | 9, code | `BOTTLE_TAG_VOCAB32`, the pixel code (`rgb`, `mono`, ...) |
//! | 6, 7 | 257, 5 | `BOTTLE_TAG_LIST + BOTTLE_TAG_INT32`, five int32s |
//! | 8..12 | depth, imgSize, quantum, width, height | bytes per pixel, raw size, row alignment, size |
//! | 13, 14 | 12, imgSize | `BOTTLE_TAG_BLOB`, the raw image's length |
//!
//! The raw image is `height` rows of `width * depth` bytes, each padded to a multiple of
//! `quantum` (`IplImage.cpp`: `widthStep = linew + PAD_BYTES(linew, align)`, `imageSize =
//! widthStep * height`), the top row first.
//!
//! The one difference between the generations is word 10: YARP 3.x packs it as two 16-bit
//! halves, `quantum` then `topIsLow` (3.12.3 always writes `topIsLow = 1` and its reader
//! ignores it), so a 3.12 camera sends `quantum + 65536`; YARP 4.0 sends `quantum` as one
//! int32. A reader of the wrong generation sees a quantum of 65544, which is said as such.

use super::bottle::Generation;

/// `BOTTLE_TAG_LIST` (`Bottle.h`).
const TAG_LIST: i32 = 256;
/// `BOTTLE_TAG_VOCAB32` (`Bottle.h`: `1 + 8`).
const TAG_VOCAB32: i32 = 9;
/// `BOTTLE_TAG_LIST + BOTTLE_TAG_INT32`.
const TAG_LIST_INT32: i32 = 257;
/// `BOTTLE_TAG_BLOB` (`Bottle.h`: `4 + 8`).
const TAG_BLOB: i32 = 12;
/// The header's fifteen words.
pub const HEADER_BYTES: usize = 60;
/// The largest image accepted (a 4K camera): a header that asks for more is refused
/// before anything is allocated.
pub const MAX_PIXELS: usize = 4096 * 4096;

/// A YARP vocab of up to 4 characters, the first in the lowest byte (`createVocab32`).
const fn vocab(s: &[u8]) -> i32 {
    let mut v = 0u32;
    let mut i = 0;
    while i < s.len() {
        v |= (s[i] as u32) << (8 * i);
        i += 1;
    }
    v as i32
}

/// The pixel types headcal reads (`Image.h`, `YarpVocabPixelTypesEnum`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelCode {
    /// `VOCAB_PIXEL_RGB`: 3 bytes, red first (the iCub's cameras).
    Rgb,
    /// `VOCAB_PIXEL_BGR`: 3 bytes, blue first.
    Bgr,
    /// `VOCAB_PIXEL_MONO`: 1 byte of grey.
    Mono,
}

impl PixelCode {
    /// The vocab on the wire.
    pub fn code(self) -> i32 {
        match self {
            PixelCode::Rgb => vocab(b"rgb"),
            PixelCode::Bgr => vocab(b"bgr"),
            PixelCode::Mono => vocab(b"mono"),
        }
    }

    /// Bytes per pixel (`Image::pixelCode2Size`).
    pub fn depth(self) -> usize {
        match self {
            PixelCode::Rgb | PixelCode::Bgr => 3,
            PixelCode::Mono => 1,
        }
    }

    fn from_code(code: i32) -> Option<PixelCode> {
        [PixelCode::Rgb, PixelCode::Bgr, PixelCode::Mono]
            .into_iter()
            .find(|p| p.code() == code)
    }
}

/// An image, rows packed (no padding), the top row first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// The pixel type.
    pub pixel: PixelCode,
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// `height * width * pixel.depth()` bytes.
    pub data: Vec<u8>,
}

impl Image {
    /// The image in grey, one byte per pixel (ITU-R BT.601 luma for colour), as the board
    /// detector reads it.
    pub fn to_grey(&self) -> Vec<u8> {
        match self.pixel {
            PixelCode::Mono => self.data.clone(),
            PixelCode::Rgb | PixelCode::Bgr => self
                .data
                .chunks_exact(3)
                .map(|p| {
                    let (r, b) = match self.pixel {
                        PixelCode::Rgb => (p[0], p[2]),
                        _ => (p[2], p[0]),
                    };
                    let y = 0.299 * f64::from(r) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(b);
                    y.round().clamp(0.0, 255.0) as u8
                })
                .collect(),
        }
    }
}

/// Why bytes are not a YARP image. Always the sender's fault (or a wrong generation).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ImageError {
    /// Fewer bytes than the header.
    #[error("an image message of {0} bytes is shorter than YARP's 60-byte image header")]
    Truncated(usize),
    /// A header word that YARP writes as a constant is something else.
    #[error("not a YARP image: header word {word} is {found}, YARP writes {expected} ({what})")]
    NotAnImage {
        /// The word's index.
        word: usize,
        /// What it holds.
        found: i32,
        /// What YARP's `ImageNetworkHeader` holds there.
        expected: i32,
        /// Its meaning.
        what: &'static str,
    },
    /// A pixel type headcal does not read.
    #[error("the image's pixel code {0:#010x} is not rgb, bgr or mono")]
    PixelCode(i32),
    /// The header's fields disagree with each other or with the bytes.
    #[error("inconsistent YARP image header: {0}")]
    Inconsistent(String),
}

fn word(bytes: &[u8], k: usize) -> i32 {
    i32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().expect("4 bytes"))
}

/// Padding after a row of `len` bytes for a row alignment of `quantum` (`PAD_BYTES`).
fn pad_bytes(len: usize, quantum: usize) -> usize {
    let rem = len % quantum;
    if rem != 0 { quantum - rem } else { 0 }
}

/// Decodes a data message's body (after the port command) as YARP's `Image::read` does,
/// refusing what it would misread: every constant word checked, sizes consistent, at most
/// [`MAX_PIXELS`].
pub fn decode(bytes: &[u8], generation: Generation) -> Result<Image, ImageError> {
    if bytes.len() < HEADER_BYTES {
        return Err(ImageError::Truncated(bytes.len()));
    }
    let fixed: [(usize, i32, &'static str); 7] = [
        (0, TAG_LIST, "BOTTLE_TAG_LIST"),
        (1, 4, "four items"),
        (2, TAG_VOCAB32, "BOTTLE_TAG_VOCAB32"),
        (3, vocab(b"mat"), "the vocab mat"),
        (4, TAG_VOCAB32, "BOTTLE_TAG_VOCAB32"),
        (6, TAG_LIST_INT32, "BOTTLE_TAG_LIST + BOTTLE_TAG_INT32"),
        (7, 5, "five int32s"),
    ];
    for (k, expected, what) in fixed {
        let found = word(bytes, k);
        if found != expected {
            return Err(ImageError::NotAnImage {
                word: k,
                found,
                expected,
                what,
            });
        }
    }
    if word(bytes, 13) != TAG_BLOB {
        return Err(ImageError::NotAnImage {
            word: 13,
            found: word(bytes, 13),
            expected: TAG_BLOB,
            what: "BOTTLE_TAG_BLOB",
        });
    }
    let code = word(bytes, 5);
    let pixel = PixelCode::from_code(code).ok_or(ImageError::PixelCode(code))?;
    let int = |k: usize, what: &str| {
        usize::try_from(word(bytes, k))
            .map_err(|_| ImageError::Inconsistent(format!("{what} {} is negative", word(bytes, k))))
    };
    let depth = int(8, "depth")?;
    let size = int(9, "imgSize")?;
    let raw_quantum = word(bytes, 10);
    let quantum = match generation {
        // Two 16-bit halves: quantum, then topIsLow (written 1, read by no one).
        Generation::V3 => (raw_quantum & 0xffff) as usize,
        Generation::V4 => usize::try_from(raw_quantum).unwrap_or(0),
    };
    let (width, height) = (int(11, "width")?, int(12, "height")?);
    let blob = int(14, "the blob's length")?;
    if depth != pixel.depth() {
        return Err(ImageError::Inconsistent(format!(
            "depth {depth} for {pixel:?} pixels of {} bytes",
            pixel.depth()
        )));
    }
    if quantum == 0 || quantum > 64 {
        let hint = if generation == Generation::V4 && raw_quantum & 0xffff != 0 {
            format!(
                " (it reads as YARP 3.x's quantum {} and topIsLow {}: is the camera on YARP 3?)",
                raw_quantum & 0xffff,
                raw_quantum >> 16
            )
        } else {
            String::new()
        };
        return Err(ImageError::Inconsistent(format!(
            "row alignment (quantum) {raw_quantum}{hint}"
        )));
    }
    if width == 0 || height == 0 || width.saturating_mul(height) > MAX_PIXELS {
        return Err(ImageError::Inconsistent(format!(
            "{width} x {height} pixels (at most {MAX_PIXELS}, none empty)"
        )));
    }
    let line = width * depth;
    let step = line + pad_bytes(line, quantum);
    if size != step * height || blob != size {
        return Err(ImageError::Inconsistent(format!(
            "imgSize {size} and blob {blob} bytes for {height} rows of {step} bytes"
        )));
    }
    let raw = &bytes[HEADER_BYTES..];
    if raw.len() != size {
        return Err(ImageError::Inconsistent(format!(
            "{} bytes of pixels where the header says {size}",
            raw.len()
        )));
    }
    let mut data = Vec::with_capacity(line * height);
    for row in raw.chunks_exact(step) {
        data.extend_from_slice(&row[..line]);
    }
    Ok(Image {
        pixel,
        width,
        height,
        data,
    })
}

/// Encodes `image` as YARP's `Image::write` does, rows aligned to `quantum` bytes (YARP's
/// default `YARP_IMAGE_ALIGN` is 8): the peer's cameras and the tests.
pub fn encode(image: &Image, quantum: usize, generation: Generation) -> Vec<u8> {
    assert!(quantum > 0, "a row alignment of at least 1");
    let depth = image.pixel.depth();
    let line = image.width * depth;
    let step = line + pad_bytes(line, quantum);
    let size = step * image.height;
    let q = match generation {
        Generation::V3 => quantum as i32 + (1 << 16),
        Generation::V4 => quantum as i32,
    };
    let words = [
        TAG_LIST,
        4,
        TAG_VOCAB32,
        vocab(b"mat"),
        TAG_VOCAB32,
        image.pixel.code(),
        TAG_LIST_INT32,
        5,
        depth as i32,
        size as i32,
        q,
        image.width as i32,
        image.height as i32,
        TAG_BLOB,
        size as i32,
    ];
    let mut out = Vec::with_capacity(HEADER_BYTES + size);
    for w in words {
        out.extend_from_slice(&w.to_le_bytes());
    }
    for row in image.data.chunks_exact(line) {
        out.extend_from_slice(row);
        out.resize(out.len() + step - line, 0);
    }
    out
}

#[cfg(test)]
mod tests;
