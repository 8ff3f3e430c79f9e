//! A YARP 4 thrift call read as YARP 4.0.0's generated readers read it, so that the peer
//! refuses what a real board refuses, and answers a refusal as it does (issue 18: it used
//! to accept a mixed `list<i32>`).
//!
//! This follows `src/libYARP_os/src/yarp/os/idl/WireReader.cpp` (tag v4.0.0) and the
//! generated `ControlBoardMsgs::read` and `readArgs` of `ControlBoardMsgs.cpp`, written
//! anew here:
//! - the call is a list (`readListHeader`: a tag with the `LIST` bit, then a count). When
//!   that list is specialised (its tag's element code not 0), its elements carry no tag of
//!   their own: every one is read as that code (`state->code`), so only a call of strings
//!   alone (a method without arguments) can be read from one;
//! - its first element is the method name, a STRING or VOCAB32 (`readTag(1)`, through
//!   `readString`, which also fails on a list of no element);
//! - a scalar argument is tagged: `readI32` takes INT8, INT16, INT32 or VOCAB32;
//!   `readFloat64` INT8, INT16, INT32, INT64, FLOAT32 or FLOAT64;
//! - a `list<i32>` (`readListBegin`, then `readBlock`) must be specialised: `WireReader`
//!   keeps the element tag only of a specialised list, and `readArgs` refuses any list of
//!   one or more elements whose element tag is not INT32 (`_etype.code != expected_tag`);
//!   the elements are then raw int32s. A tag without the `LIST` bit reads as a list of no
//!   element (`readListHeader` fails, the length stays 0), the tag consumed;
//! - after the last argument nothing may be left (`!reader.noMore()` fails the call).
//!
//! How a call that fails to read is answered ([`Unread`]) depends on where it fails: most
//! checks call `reader.fail()`, which writes a `[fail]` Bottle as the reply
//! (`WireReader::fail`; `StreamConnectionReader::getWriter` marks the reply pending and
//! `Protocol::endRead` flushes it before the ack); the `list<i32>` element-tag check and its
//! `readBlock` only `return false`, so the board sends nothing but the carrier's ack.
//! Either way `ControlBoard_nws_yarp::read` logs `read() Command failed`.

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

/// Why YARP 4.0.0's reader does not take a call, which says what the board answers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unread {
    /// `reader.fail()` was called: the reply is a specialised `[fail]`, then the ack.
    Fail,
    /// `readArgs` returned false without `reader.fail()` (a `list<i32>` not specialised
    /// on INT32, or cut short): no reply, the carrier's ack alone.
    Silent,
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
    /// The element code of the call's list when it is specialised (`state->code`).
    code: Option<i32>,
    /// Elements of the call's list not read yet (`state->len`).
    left: usize,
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

    /// `readListHeader` of a nested list: its element code when specialised and its
    /// count; a tag without the `LIST` bit (consumed) or a missing count reads as no
    /// element.
    fn list_header(&mut self) -> Option<(Option<i32>, usize)> {
        let tag = self.i32()?;
        if tag & TAG_LIST == 0 || self.no_more() {
            return Some((None, 0));
        }
        let count = usize::try_from(self.i32()?).ok()?;
        let code = tag & !TAG_LIST;
        Some(((code != 0).then_some(code), count))
    }

    /// The tag of the call's next element: the list's code when specialised, else read.
    fn element_tag(&mut self) -> Option<i32> {
        match self.code {
            Some(c) => Some(c),
            None => self.i32(),
        }
    }

    /// `readString` (through `readTag(1)`).
    fn string(&mut self) -> Option<String> {
        if self.left == 0 {
            return None;
        }
        let tag = self.element_tag()?;
        self.left -= 1;
        match tag {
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
        let tag = self.element_tag()?;
        self.left = self.left.saturating_sub(1);
        match tag {
            TAG_INT8 => self.take::<1>().map(|b| i32::from(i8::from_le_bytes(b))),
            TAG_INT16 => self.take::<2>().map(|b| i32::from(i16::from_le_bytes(b))),
            TAG_INT32 | TAG_VOCAB32 => self.i32(),
            _ => None,
        }
    }

    /// `readFloat64` (4.x tags).
    fn read_f64(&mut self) -> Option<f64> {
        let tag = self.element_tag()?;
        self.left = self.left.saturating_sub(1);
        match tag {
            TAG_INT8 => self.take::<1>().map(|b| f64::from(i8::from_le_bytes(b))),
            TAG_INT16 => self.take::<2>().map(|b| f64::from(i16::from_le_bytes(b))),
            TAG_INT32 => self.i32().map(f64::from),
            TAG_INT64 => self.take::<8>().map(|b| i64::from_le_bytes(b) as f64),
            TAG_V4_FLOAT32 => self.take::<4>().map(|b| f64::from(f32::from_le_bytes(b))),
            TAG_V4_FLOAT64 => self.take::<8>().map(f64::from_le_bytes),
            _ => None,
        }
    }

    /// A `list<i32>` argument: `readListBegin`, the element-tag check, `readBlock`.
    fn read_list_i32(&mut self) -> Result<Vec<i32>, Unread> {
        let (code, count) = self.list_header().ok_or(Unread::Silent)?;
        if count != 0 && code != Some(TAG_INT32) {
            return Err(Unread::Silent);
        }
        if count > self.bytes.len() {
            return Err(Unread::Silent);
        }
        self.left = self.left.saturating_sub(1);
        (0..count)
            .map(|_| self.i32())
            .collect::<Option<_>>()
            .ok_or(Unread::Silent)
    }

    /// The check before each argument (`if (reader.noMore()) { reader.fail(); ... }`).
    fn more(&self) -> Result<(), Unread> {
        if self.no_more() {
            Err(Unread::Fail)
        } else {
            Ok(())
        }
    }
}

/// Reads a YARP 4 call's bytes as the board's generated reader does: the method name and
/// its arguments, or why YARP's reader does not take it (which says what the board
/// answers, [`Unread`]). An unknown method reads as [`Args::Unknown`] (the board answers
/// `[fail]`).
pub fn read_call(bytes: &[u8], generation: Generation) -> Result<(String, Args), Unread> {
    if generation != Generation::V4 {
        return Err(Unread::Fail);
    }
    let mut r = Reader {
        bytes,
        at: 0,
        code: None,
        left: 0,
    };
    let tag = r.i32().ok_or(Unread::Fail)?;
    if tag & TAG_LIST == 0 {
        return Err(Unread::Fail);
    }
    r.more()?;
    r.left = usize::try_from(r.i32().ok_or(Unread::Fail)?).map_err(|_| Unread::Fail)?;
    r.code = Some(tag & !TAG_LIST).filter(|&c| c != 0);
    let method = r.string().ok_or(Unread::Fail)?;
    let args = match signature(&method) {
        None => return Ok((method, Args::Unknown)),
        Some(Signature::None) => Args::None,
        Some(Signature::Axis) => {
            r.more()?;
            Args::Axis(r.read_i32().ok_or(Unread::Fail)?)
        }
        Some(Signature::AxisValue) => {
            r.more()?;
            let j = r.read_i32().ok_or(Unread::Fail)?;
            r.more()?;
            Args::AxisValue(j, r.read_f64().ok_or(Unread::Fail)?)
        }
        Some(Signature::Axes) => {
            r.more()?;
            Args::Axes(r.read_list_i32()?)
        }
    };
    if r.no_more() {
        Ok((method, args))
    } else {
        Err(Unread::Fail)
    }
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
            Ok(("stopGroupRPC".into(), Args::Axes(vec![0, 1, 2])))
        );
        // ... the mixed form (each element tagged INT32) is not.
        let mixed = stop_group(
            "00 01 00 00 03 00 00 00 01 00 00 00 00 00 00 00 01 00 00 00 01 00 00 00 01 00 00 \
             00 02 00 00 00",
        );
        assert_eq!(read_call(&mixed, Generation::V4), Err(Unread::Silent));
        // A list of doubles is no list<i32> either, nor is a list cut short, nor trailing
        // bytes.
        assert_eq!(
            read_call(
                &stop_group("14 01 00 00 01 00 00 00 00 00 00 00 00 00 00 00"),
                Generation::V4
            ),
            Err(Unread::Silent)
        );
        assert_eq!(
            read_call(
                &stop_group("01 01 00 00 03 00 00 00 00 00 00 00"),
                Generation::V4
            ),
            Err(Unread::Silent)
        );
        assert_eq!(
            read_call(
                &stop_group("01 01 00 00 01 00 00 00 00 00 00 00 01 00 00 00"),
                Generation::V4
            ),
            Err(Unread::Fail)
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
            Ok(("positionMoveOneRPC".into(), Args::AxisValue(2, 10.5)))
        );
        let mut b = hex("00 01 00 00 03 00 00 00 04 00 00 00 12 00 00 00");
        b.extend(b"positionMoveOneRPC");
        b.extend(hex("01 00 00 00 02 00 00 00 01 00 00 00 07 00 00 00"));
        assert_eq!(
            read_call(&b, Generation::V4),
            Ok(("positionMoveOneRPC".into(), Args::AxisValue(2, 7.0)))
        );
        let mut b = hex("00 01 00 00 01 00 00 00 04 00 00 00 0a 00 00 00");
        b.extend(b"noSuchMeth");
        assert_eq!(
            read_call(&b, Generation::V4),
            Ok(("noSuchMeth".into(), Args::Unknown))
        );
    }

    /// Where YARP 4.0.0's reader calls `reader.fail()` (a `[fail]` reply) and where it only
    /// returns false (no reply): `ControlBoardMsgs.cpp`'s `readArgs`, `WireReader.cpp`.
    #[test]
    fn a_refused_call_is_answered_as_yarp_answers_it() {
        let position_move = |args: &str| {
            let mut b = hex("00 01 00 00 03 00 00 00 04 00 00 00 12 00 00 00");
            b.extend(b"positionMoveOneRPC");
            b.extend(hex(args));
            b
        };
        // `readI32` refuses a FLOAT64 axis: `reader.fail()`.
        let mut b = position_move("14 00 00 00");
        b.extend(2.0f64.to_le_bytes());
        b.extend(hex("14 00 00 00"));
        b.extend(10.5f64.to_le_bytes());
        assert_eq!(read_call(&b, Generation::V4), Err(Unread::Fail));
        // A missing argument (`noMore` before `readFloat64`): `reader.fail()`.
        assert_eq!(
            read_call(&position_move("01 00 00 00 02 00 00 00"), Generation::V4),
            Err(Unread::Fail)
        );
        // A STRING where the double goes (`readFloat64`'s default case).
        assert_eq!(
            read_call(
                &position_move("01 00 00 00 02 00 00 00 04 00 00 00 01 00 00 00 78"),
                Generation::V4
            ),
            Err(Unread::Fail)
        );
        // The group call's missing list: `reader.fail()`; an empty list of any element
        // tag passes (`_csize != 0 && ...`) and so does a bare tag without the LIST bit
        // (`readListHeader` fails, `_csize` stays 0): both are a stop of no axis.
        assert_eq!(
            read_call(&stop_group(""), Generation::V4),
            Err(Unread::Fail)
        );
        assert_eq!(
            read_call(&stop_group("00 01 00 00 00 00 00 00"), Generation::V4),
            Ok(("stopGroupRPC".into(), Args::Axes(vec![])))
        );
        assert_eq!(
            read_call(&stop_group("01 00 00 00"), Generation::V4),
            Ok(("stopGroupRPC".into(), Args::Axes(vec![])))
        );
        // Not a list, or a list of no element (`readString` fails at `state->len <= 0`).
        assert_eq!(
            read_call(&hex("04 00 00 00 02 00 00 00 68 69"), Generation::V4),
            Err(Unread::Fail)
        );
        assert_eq!(
            read_call(&hex("00 01 00 00 00 00 00 00"), Generation::V4),
            Err(Unread::Fail)
        );
    }

    /// A call list specialised on STRING (as a Bottle of one string is written): its
    /// elements carry no tag and `readString` takes the list's code (`state->code`), so a
    /// method without arguments is read; one with an i32 argument cannot be.
    #[test]
    fn a_specialised_call_list_is_read_with_the_lists_element_code() {
        let mut b = hex("04 01 00 00 01 00 00 00 0a 00 00 00");
        b.extend(b"stopAllRPC");
        assert_eq!(
            read_call(&b, Generation::V4),
            Ok(("stopAllRPC".into(), Args::None))
        );
        // The same string tagged inside a specialised list is read as its length: garbage.
        let mut b = hex("04 01 00 00 01 00 00 00 04 00 00 00 0a 00 00 00");
        b.extend(b"stopAllRPC");
        assert_ne!(
            read_call(&b, Generation::V4),
            Ok(("stopAllRPC".into(), Args::None))
        );
        let mut b = hex("04 01 00 00 02 00 00 00 0a 00 00 00");
        b.extend(b"stopOneRPC");
        b.extend(hex("01 00 00 00"));
        assert_eq!(read_call(&b, Generation::V4), Err(Unread::Fail));
    }
}
