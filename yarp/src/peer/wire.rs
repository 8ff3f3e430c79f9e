//! A YARP 4 thrift call read as YARP 4.0.0's generated readers read it, so that the peer
//! refuses what a real board refuses (issue 18: it used to accept a mixed `list<i32>`).
//!
//! This follows `src/libYARP_os/src/yarp/os/idl/WireReader.cpp` (tag v4.0.0) and the
//! generated `readArgs` of `ControlBoardMsgs.cpp`, written anew here:
//! - the call is a list (`readListHeader`: a tag with the `LIST` bit, then a count); its
//!   first element the method name, a tagged STRING (or VOCAB32) (`readTag(1)`);
//! - a scalar argument is tagged: `readI32` takes INT8, INT16, INT32 or VOCAB32;
//!   `readFloat64` INT8, INT16, INT32, INT64, FLOAT32 or FLOAT64;
//! - a `list<i32>` (`readListBegin`, then `readBlock`) must be specialised: `WireReader`
//!   keeps the element tag only of a specialised list, and `readArgs` refuses any list of
//!   one or more elements whose element tag is not INT32 (`_etype.code != expected_tag`);
//!   the elements are then raw int32s;
//! - after the last argument nothing may be left (`!reader.noMore()` fails the call).
//!
//! A call that fails to read gets no reply: `ControlBoard_nws_yarp::read` logs `read()
//! Command failed` and the carrier sends its ack alone.

use super::super::bottle::{
    Generation, TAG_INT8, TAG_INT16, TAG_INT32, TAG_INT64, TAG_LIST, TAG_STRING, TAG_V4_FLOAT32,
    TAG_V4_FLOAT64, TAG_VOCAB32,
};

/// The arguments of a call the peer's board knows, as read.
#[derive(Clone, Debug, PartialEq)]
pub enum Args {
    /// A method without arguments.
    None,
    /// `(i32 j)`.
    Axis(i32),
    /// `(i32 j, double x)`.
    AxisValue(i32, f64),
    /// `(list<i32> joints)`.
    Axes(Vec<i32>),
    /// A method the board does not know (its arguments are not read).
    Unknown,
}

/// What a method of `ControlBoardMsgs.thrift` takes, for those the peer serves.
enum Signature {
    None,
    Axis,
    AxisValue,
    Axes,
}

fn signature(method: &str) -> Option<Signature> {
    Some(match method {
        "getAxesRPC" | "getEncoderAllRPC" | "checkMotionDoneAllRPC" | "stopAllRPC" => {
            Signature::None
        }
        "getAxisNameRPC" | "checkMotionDoneOneRPC" | "stopOneRPC" => Signature::Axis,
        "positionMoveOneRPC" | "setTrajSpeedOneRPC" => Signature::AxisValue,
        "checkMotionDoneGroupRPC" | "stopGroupRPC" | "setControlModeAllRPC" => Signature::Axes,
        _ => return None,
    })
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let s = self.bytes.get(self.at..self.at.checked_add(N)?)?;
        self.at += N;
        s.try_into().ok()
    }

    fn i32(&mut self) -> Option<i32> {
        self.take::<4>().map(i32::from_le_bytes)
    }

    fn no_more(&self) -> bool {
        self.at >= self.bytes.len()
    }

    /// `readListHeader`: the tag (with the `LIST` bit) and the count; the element tag of
    /// a specialised list.
    fn list_header(&mut self) -> Option<(Option<i32>, usize)> {
        let tag = self.i32()?;
        if tag & TAG_LIST == 0 {
            return None;
        }
        let count = usize::try_from(self.i32()?).ok()?;
        let code = tag & !TAG_LIST;
        Some(((code != 0).then_some(code), count))
    }

    fn string(&mut self) -> Option<String> {
        match self.i32()? {
            TAG_STRING => {
                let len = usize::try_from(self.i32()?).ok()?;
                let s = self.bytes.get(self.at..self.at.checked_add(len)?)?;
                self.at += len;
                Some(String::from_utf8_lossy(s).into_owned())
            }
            TAG_VOCAB32 => {
                let v = self.take::<4>()?;
                Some(
                    String::from_utf8_lossy(&v)
                        .trim_end_matches('\0')
                        .to_string(),
                )
            }
            _ => None,
        }
    }

    /// `readI32`.
    fn read_i32(&mut self) -> Option<i32> {
        match self.i32()? {
            TAG_INT8 => self.take::<1>().map(|b| i32::from(i8::from_le_bytes(b))),
            TAG_INT16 => self.take::<2>().map(|b| i32::from(i16::from_le_bytes(b))),
            TAG_INT32 | TAG_VOCAB32 => self.i32(),
            _ => None,
        }
    }

    /// `readFloat64` (4.x tags).
    fn read_f64(&mut self) -> Option<f64> {
        match self.i32()? {
            TAG_INT8 => self.take::<1>().map(|b| f64::from(i8::from_le_bytes(b))),
            TAG_INT16 => self.take::<2>().map(|b| f64::from(i16::from_le_bytes(b))),
            TAG_INT32 => self.i32().map(f64::from),
            TAG_INT64 => self.take::<8>().map(|b| i64::from_le_bytes(b) as f64),
            TAG_V4_FLOAT32 => self.take::<4>().map(|b| f64::from(f32::from_le_bytes(b))),
            TAG_V4_FLOAT64 => self.take::<8>().map(f64::from_le_bytes),
            _ => None,
        }
    }

    /// A `list<i32>`: `readListBegin`, the element-tag check, `readBlock`.
    fn read_list_i32(&mut self) -> Option<Vec<i32>> {
        let (code, count) = self.list_header()?;
        if count != 0 && code != Some(TAG_INT32) {
            return None;
        }
        if count > self.bytes.len() {
            return None;
        }
        (0..count).map(|_| self.i32()).collect()
    }
}

/// Reads a YARP 4 call's bytes as the board's generated reader does: the method name and
/// its arguments, or `None` where YARP's reader fails (the board then answers with the
/// ack alone). An unknown method reads as [`Args::Unknown`] (the board answers `[fail]`).
pub fn read_call(bytes: &[u8], generation: Generation) -> Option<(String, Args)> {
    if generation != Generation::V4 {
        return None;
    }
    let mut r = Reader { bytes, at: 0 };
    let (_, count) = r.list_header()?;
    if count == 0 {
        return None;
    }
    let method = r.string()?;
    let args = match signature(&method) {
        None => return Some((method, Args::Unknown)),
        Some(Signature::None) => Args::None,
        Some(Signature::Axis) => Args::Axis(r.read_i32()?),
        Some(Signature::AxisValue) => {
            let j = r.read_i32()?;
            Args::AxisValue(j, r.read_f64()?)
        }
        Some(Signature::Axes) => Args::Axes(r.read_list_i32()?),
    };
    r.no_more().then_some((method, args))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(s: &str) -> Vec<u8> {
        s.split_whitespace()
            .map(|b| u8::from_str_radix(b, 16).unwrap())
            .collect()
    }

    fn stop_group(list: &str) -> Vec<u8> {
        let mut b = hex("00 01 00 00 02 00 00 00 04 00 00 00 0c 00 00 00");
        b.extend(b"stopGroupRPC");
        b.extend(hex(list));
        b
    }

    #[test]
    fn a_list_of_i32_is_read_only_in_its_specialised_form() {
        // Issue 18, the raw probe against YARP 4.0.0: the form YARP writes is read...
        assert_eq!(
            read_call(
                &stop_group("01 01 00 00 03 00 00 00 00 00 00 00 01 00 00 00 02 00 00 00"),
                Generation::V4
            ),
            Some(("stopGroupRPC".into(), Args::Axes(vec![0, 1, 2])))
        );
        // ... the mixed form (each element tagged INT32) is not.
        let mixed = stop_group(
            "00 01 00 00 03 00 00 00 01 00 00 00 00 00 00 00 01 00 00 00 01 00 00 00 01 00 00 \
             00 02 00 00 00",
        );
        assert_eq!(read_call(&mixed, Generation::V4), None);
        // A list of doubles is no list<i32> either, nor is a list cut short, nor trailing
        // bytes.
        assert_eq!(
            read_call(
                &stop_group("14 01 00 00 01 00 00 00 00 00 00 00 00 00 00 00"),
                Generation::V4
            ),
            None
        );
        assert_eq!(
            read_call(
                &stop_group("01 01 00 00 03 00 00 00 00 00 00 00"),
                Generation::V4
            ),
            None
        );
        assert_eq!(
            read_call(
                &stop_group("01 01 00 00 01 00 00 00 00 00 00 00 01 00 00 00"),
                Generation::V4
            ),
            None
        );
    }

    #[test]
    fn scalars_are_tagged_and_doubles_take_integers() {
        let mut b = hex("00 01 00 00 03 00 00 00 04 00 00 00 12 00 00 00");
        b.extend(b"positionMoveOneRPC");
        b.extend(hex("01 00 00 00 02 00 00 00 14 00 00 00"));
        b.extend(10.5f64.to_le_bytes());
        assert_eq!(
            read_call(&b, Generation::V4),
            Some(("positionMoveOneRPC".into(), Args::AxisValue(2, 10.5)))
        );
        let mut b = hex("00 01 00 00 03 00 00 00 04 00 00 00 12 00 00 00");
        b.extend(b"positionMoveOneRPC");
        b.extend(hex("01 00 00 00 02 00 00 00 01 00 00 00 07 00 00 00"));
        assert_eq!(
            read_call(&b, Generation::V4),
            Some(("positionMoveOneRPC".into(), Args::AxisValue(2, 7.0)))
        );
        let mut b = hex("00 01 00 00 01 00 00 00 04 00 00 00 0a 00 00 00");
        b.extend(b"noSuchMeth");
        assert_eq!(
            read_call(&b, Generation::V4),
            Some(("noSuchMeth".into(), Args::Unknown))
        );
    }
}
