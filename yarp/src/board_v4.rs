//! YARP 4.x's thrift control-board RPC on `/<robot>/head/nws/rpc:i` (the service
//! `ControlBoardMsgs` of `src/devices/messages/ControlBoardMsgs/ControlBoardMsgs.thrift`,
//! served by `ControlBoardServerImpl.cpp` of `controlBoard_nws_yarp`, robotology/yarp).
//!
//! A call is a Bottle of the method name (a string without NUL) and its arguments, written
//! as YARP's `WireWriter` writes them (`src/libYARP_os/src/yarp/os/idl/WireWriter.cpp`,
//! and the generated `idl_generated_code/ControlBoardMsgs.cpp`, tag v4.0.0): the call a
//! mixed list (`writeListHeader`), every scalar argument tagged; a `list<i32>` specialised,
//! `LIST|INT32` (257), the count, the raw int32s (`writeListBegin(BOTTLE_TAG_INT32, n)`,
//! `writeBlock`). The generated reader of a `list<i32>` refuses any other form
//! (`readArgs`: `_etype.code != expected_tag`), and the board then answers with the
//! carrier's ack alone ([`YarpError::NoAnswer`]).
//!
//! Replies, as YARP 4.0.0 sent them (issue 12): return values are `VOCAB32` (tag 9):
//! - a method that returns only a status (`yReturnValue`) answers a bare `[ok]`, or
//!   `[err1]`..`[err6]` (the codes of `yarp/dev/ReturnValue.h`);
//! - a method that returns a struct answers its fields, the status first as a list:
//!   `([ok]) value`, or `([err6]) 0`;
//! - booleans are `[ok]` / `[fail]` (`WireWriter::writeBool`);
//! - an unknown method gets `[fail]`.
//!
//! Used: `getAxesRPC`, `getAxisNameRPC`, `getEncoderAllRPC`, `setTrajSpeedOneRPC`,
//! `positionMoveOneRPC`, and, on the neck's axes only (the eyes are left alone),
//! `checkMotionDoneGroupRPC` and `stopGroupRPC`; `stopAllRPC` only as the fallback of a
//! refused `stopGroupRPC` (stopping the eyes too is better than not stopping).

use super::board_v3::{flag, numbers};
use super::bottle::{Value, to_text};
use super::error::YarpError;

fn call(name: &str, args: Vec<Value>) -> Vec<Value> {
    let mut v = vec![Value::String(name.to_string())];
    v.extend(args);
    v
}

fn joints(axes: &[usize]) -> Value {
    Value::List(axes.iter().map(|&a| Value::Int32(a as i32)).collect())
}

/// `getAxesRPC`: how many axes the board has.
pub fn get_axes() -> Vec<Value> {
    call("getAxesRPC", vec![])
}

/// `getAxisNameRPC axis`: the axis's name (`IAxisInfo`).
pub fn get_axis_name(axis: usize) -> Vec<Value> {
    call("getAxisNameRPC", vec![Value::Int32(axis as i32)])
}

/// `getEncoderAllRPC`: every axis's encoder (degrees).
pub fn get_encoders() -> Vec<Value> {
    call("getEncoderAllRPC", vec![])
}

/// `setTrajSpeedOneRPC axis deg/s`: the reference speed of `axis`'s position moves.
pub fn set_speed(axis: usize, deg_s: f64) -> Vec<Value> {
    call(
        "setTrajSpeedOneRPC",
        vec![Value::Int32(axis as i32), Value::Float64(deg_s)],
    )
}

/// `positionMoveOneRPC axis deg`: a position move of `axis`.
pub fn position_move(axis: usize, deg: f64) -> Vec<Value> {
    call(
        "positionMoveOneRPC",
        vec![Value::Int32(axis as i32), Value::Float64(deg)],
    )
}

/// Whether the moves of `axes` (and only those) are done.
pub fn motion_done_group(axes: &[usize]) -> Vec<Value> {
    call("checkMotionDoneGroupRPC", vec![joints(axes)])
}

/// Stops `axes` (and only those).
pub fn stop_group(axes: &[usize]) -> Vec<Value> {
    call("stopGroupRPC", vec![joints(axes)])
}

/// Stops every axis of the board (the eyes too).
pub fn stop_all() -> Vec<Value> {
    call("stopAllRPC", vec![])
}

/// The status vocab of a return value: `[ok]`, or the list `([ok])` a struct starts with.
fn status(ret: &Value) -> Option<String> {
    ret.as_vocab().or_else(|| match ret.as_list() {
        Some([v]) => v.as_vocab(),
        _ => None,
    })
}

/// What a non-ok status means (`yarp/dev/ReturnValue.h`'s `return_code` of v4.0.0, `err1`
/// to `err7` and `miss`, and the `[fail]` of an unknown method or an unreadable call).
pub fn meaning(status: &str) -> &'static str {
    match status {
        "err1" => "return_value_error_generic",
        "err2" => "return_value_error_not_implemented_by_device",
        "err3" => "return_value_error_nws_nwc_communication_error",
        "err4" => "return_value_error_deprecated",
        "err5" => "return_value_error_method_failed",
        "err6" => "return_value_error_not_ready: the device lacks the interface or is not ready",
        "err7" => "return_value_error_input_out_of_bounds: an argument is out of its range",
        "miss" => "return_value_uninitialized: the device set no return value",
        "fail" => {
            "YARP 4 answers so a method this board does not offer, or a call whose arguments \
             its reader refuses (WireReader::fail)"
        }
        _ => "not a status this link knows",
    }
}

/// Checks the reply's return value (its first field): `[ok]` or `([ok])`. Anything else is
/// the board's refusal, said with what the status means.
pub fn check_ok(what: &str, reply: &[Value]) -> Result<(), YarpError> {
    let Some(first) = reply.first() else {
        return Err(YarpError::protocol(what, "empty reply"));
    };
    match status(first).as_deref() {
        Some("ok") => Ok(()),
        Some(s) => Err(YarpError::Refused {
            what: what.to_string(),
            reply: format!("{} ({})", to_text(reply), meaning(s)),
        }),
        None => Err(YarpError::protocol(
            what,
            format!("reply ({}) does not start with a status", to_text(reply)),
        )),
    }
}

/// The second field of an ok reply.
fn field<'a>(what: &str, reply: &'a [Value]) -> Result<&'a Value, YarpError> {
    check_ok(what, reply)?;
    reply.get(1).ok_or_else(|| {
        YarpError::protocol(what, format!("reply ({}) lacks its value", to_text(reply)))
    })
}

/// The axis count in the reply to [`get_axes`] (`what` names the port in errors).
pub fn parse_axes(what: &str, reply: &[Value]) -> Result<usize, YarpError> {
    field(what, reply)?
        .as_int()
        .filter(|&n| (0..=1024).contains(&n))
        .map(|n| n as usize)
        .ok_or_else(|| YarpError::protocol(what, "axis count is not a small integer"))
}

/// The axis name in the reply to [`get_axis_name`].
pub fn parse_name(what: &str, reply: &[Value]) -> Result<String, YarpError> {
    field(what, reply)?
        .as_str()
        .map(str::to_string)
        .ok_or_else(|| YarpError::protocol(what, "axis name is not a string"))
}

/// The encoders (degrees) in the reply to [`get_encoders`].
pub fn parse_encoders(what: &str, reply: &[Value]) -> Result<Vec<f64>, YarpError> {
    numbers(what, field(what, reply)?)
}

/// A boolean return value (a done check's flag).
pub fn parse_flag(what: &str, reply: &[Value]) -> Result<bool, YarpError> {
    flag(field(what, reply)?).ok_or_else(|| YarpError::protocol(what, "flag is not a boolean"))
}

#[cfg(test)]
mod tests {
    use super::super::bottle::{Generation, ListStyle, decode, encode};
    use super::*;

    /// Little-endian int32 words.
    fn words(ws: &[i32]) -> Vec<u8> {
        ws.iter().flat_map(|w| w.to_le_bytes()).collect()
    }

    fn decode4(bytes: &[u8]) -> Vec<Value> {
        decode(bytes, Generation::V4).expect("decodes")
    }

    #[test]
    fn calls_are_name_then_args_without_nul() {
        // Issue 5 (observed on 4.0): strings in thrift calls carry no NUL.
        let bytes = encode(&position_move(2, 10.0), Generation::V4, ListStyle::Wire);
        let mut expected = words(&[256, 3, 4, 18]);
        expected.extend(b"positionMoveOneRPC");
        expected.extend(words(&[1, 2, 20]));
        expected.extend(10.0f64.to_le_bytes());
        assert_eq!(bytes, expected);
    }

    /// Hex bytes (`"00 01 00 00"`) as YARP's logs and issue 18 quote them.
    fn hex(s: &str) -> Vec<u8> {
        s.split_whitespace()
            .map(|b| u8::from_str_radix(b, 16).expect("hex byte"))
            .collect()
    }

    #[test]
    fn group_calls_write_the_joints_as_yarp_4_reads_them() {
        // Issue 18, from YARP 4.0.0: the joint list of `stopGroupRPC (0 1 2)` that the board
        // accepts, as `WireWriter::writeListBegin(BOTTLE_TAG_INT32, 3)` and `writeBlock`
        // write it (the generated `ControlBoardMsgs.cpp`): tag 257, the count, raw int32s.
        // The mixed form (`00 01 00 00 03 00 00 00 01 00 00 00 00 00 00 00 ...`) is
        // refused with only the carrier's ack.
        let list = "01 01 00 00 03 00 00 00 00 00 00 00 01 00 00 00 02 00 00 00";
        let mut stop = hex("00 01 00 00 02 00 00 00 04 00 00 00 0c 00 00 00");
        stop.extend(b"stopGroupRPC");
        stop.extend(hex(list));
        let bytes = encode(&stop_group(&[0, 1, 2]), Generation::V4, ListStyle::Wire);
        assert_eq!(bytes, stop, "{bytes:02x?}");
        let mut done = hex("00 01 00 00 02 00 00 00 04 00 00 00 17 00 00 00");
        done.extend(b"checkMotionDoneGroupRPC");
        done.extend(hex(list));
        let bytes = encode(
            &motion_done_group(&[0, 1, 2]),
            Generation::V4,
            ListStyle::Wire,
        );
        assert_eq!(bytes, done, "{bytes:02x?}");
    }

    #[test]
    fn a_status_only_reply_is_a_bare_vocab32_ok() {
        // Issue 12, from YARP 4.0.0: a method returning only a status answers
        // `00 01 00 00 01 00 00 00 09 00 00 00 6f 6b 00 00` (a list of one VOCAB32 `[ok]`).
        let bytes = [
            0x00, 0x01, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x09, 0x00, 0x00, 0x00, 0x6f, 0x6b,
            0x00, 0x00,
        ];
        let reply = decode4(&bytes);
        assert_eq!(reply, vec![Value::vocab("ok")]);
        assert!(check_ok("t", &reply).is_ok());
    }

    #[test]
    fn an_unknown_method_gets_a_specialised_fail() {
        // Issue 12, from YARP 4.0.0: `09 01 00 00 01 00 00 00 66 61 69 6c`
        // (LIST + VOCAB32, one element, `fail`).
        let bytes = [
            0x09, 0x01, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x66, 0x61, 0x69, 0x6c,
        ];
        let reply = decode4(&bytes);
        assert_eq!(reply, vec![Value::vocab("fail")]);
        match check_ok("/icub/head/nws/rpc:i (stopGroupRPC (0 1 2))", &reply) {
            Err(e @ YarpError::Refused { .. }) => {
                let text = e.to_string();
                assert!(
                    text.contains("answered [fail]") && text.contains("does not offer"),
                    "{text}"
                );
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn struct_replies_carry_their_status_first() {
        // Issue 12, from YARP 4.0.0: `([ok]) value`, VOCAB32 inside the list.
        let ok = || Value::List(vec![Value::vocab("ok")]);
        assert_eq!(parse_axes("t", &[ok(), Value::Int32(6)]).unwrap(), 6);
        let encs = Value::List(vec![Value::Float64(1.0), Value::Float64(2.0)]);
        assert_eq!(parse_encoders("t", &[ok(), encs]).unwrap(), vec![1.0, 2.0]);
        let name = Value::String("joint0".into());
        assert_eq!(parse_name("t", &[ok(), name]).unwrap(), "joint0");
        // Booleans are `[ok]` / `[fail]`: fakeMotionControl's `checkMotionDoneAllRPC` is
        // always `([ok]) [fail]`.
        assert!(!parse_flag("t", &[ok(), Value::vocab("fail")]).unwrap());
        assert!(parse_flag("t", &[ok(), Value::vocab("ok")]).unwrap());
    }

    #[test]
    fn get_axes_without_axis_info_is_err6() {
        // Issue 12, from YARP 4.0.0: `getAxesRPC` answers `([err6]) 0` on a board without
        // IAxisInfo (ControlBoardServerImpl.cpp: return_value_error_not_ready).
        let err6 = Value::List(vec![Value::vocab("err6")]);
        let mut bytes = words(&[256, 2, 256, 1, 9]);
        bytes.extend(b"err6");
        bytes.extend(words(&[1, 0]));
        assert_eq!(decode4(&bytes), vec![err6.clone(), Value::Int32(0)]);
        match parse_axes("/icub/head/nws/rpc:i (getAxesRPC)", &decode4(&bytes)) {
            Err(e @ YarpError::Refused { .. }) => {
                let text = e.to_string();
                assert!(
                    text.contains("(getAxesRPC) answered ([err6]) 0") && text.contains("not_ready"),
                    "{text}"
                );
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn garbage_is_a_protocol_error() {
        assert!(matches!(
            check_ok("t", &[]),
            Err(YarpError::Protocol { .. })
        ));
        assert!(matches!(
            check_ok("t", &[Value::Int32(0)]),
            Err(YarpError::Protocol { .. })
        ));
        let ok = Value::List(vec![Value::vocab("ok")]);
        assert!(parse_axes("t", std::slice::from_ref(&ok)).is_err());
        assert!(parse_flag("t", &[ok, Value::Int32(7)]).unwrap());
    }
}
