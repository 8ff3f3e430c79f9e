//! YARP 4.x's thrift control-board RPC on `/<robot>/head/nws/rpc:i`
//! (`src/devices/messages/ControlBoardMsgs/ControlBoardMsgs.thrift`).
//!
//! A call is a Bottle of the method name (a string without NUL) and its arguments, written
//! as YARP's `WireWriter` writes it (mixed lists, every element tagged). A reply is the
//! returned struct's fields in order: `getAxesRPC` -> `([ok]) 6` (observed on 4.0). The
//! return value `([ok])` is accepted as a list holding the vocab or as the bare vocab.
//! Used: `getAxesRPC`, `getEncoderAllRPC`, `positionMoveOneRPC`, `checkMotionDoneAllRPC`,
//! `stopAllRPC` (all observed, issue 5) and `setTrajSpeedOneRPC` (from the thrift file;
//! not observed: if a robot refuses it, the link refuses to move rather than move at an
//! unknown speed).

use super::board_v3::{flag, numbers};
use super::bottle::{Value, to_text};
use super::error::YarpError;

fn call(name: &str, args: Vec<Value>) -> Vec<Value> {
    let mut v = vec![Value::String(name.to_string())];
    v.extend(args);
    v
}

pub fn get_axes() -> Vec<Value> {
    call("getAxesRPC", vec![])
}

pub fn get_encoders() -> Vec<Value> {
    call("getEncoderAllRPC", vec![])
}

pub fn set_speed(axis: usize, deg_s: f64) -> Vec<Value> {
    call(
        "setTrajSpeedOneRPC",
        vec![Value::Int32(axis as i32), Value::Float64(deg_s)],
    )
}

pub fn position_move(axis: usize, deg: f64) -> Vec<Value> {
    call(
        "positionMoveOneRPC",
        vec![Value::Int32(axis as i32), Value::Float64(deg)],
    )
}

pub fn motion_done_all() -> Vec<Value> {
    call("checkMotionDoneAllRPC", vec![])
}

pub fn stop_all() -> Vec<Value> {
    call("stopAllRPC", vec![])
}

/// Whether a return value is ok: `([ok])` or `[ok]`.
fn is_ok(ret: &Value) -> bool {
    ret.is_vocab("ok")
        || ret
            .as_list()
            .and_then(|l| l.first())
            .is_some_and(|v| v.is_vocab("ok"))
}

/// Checks the reply's return value (its first field).
pub fn check_ok(what: &str, reply: &[Value]) -> Result<(), YarpError> {
    match reply.first() {
        Some(ret) if is_ok(ret) => Ok(()),
        Some(_) => Err(YarpError::Refused {
            what: what.to_string(),
            reply: to_text(reply),
        }),
        None => Err(YarpError::protocol(what, "empty reply")),
    }
}

/// The second field of an ok reply.
fn field<'a>(what: &str, reply: &'a [Value]) -> Result<&'a Value, YarpError> {
    check_ok(what, reply)?;
    reply.get(1).ok_or_else(|| {
        YarpError::protocol(what, format!("reply ({}) lacks its value", to_text(reply)))
    })
}

pub fn parse_axes(what: &str, reply: &[Value]) -> Result<usize, YarpError> {
    field(what, reply)?
        .as_int()
        .filter(|&n| (0..=1024).contains(&n))
        .map(|n| n as usize)
        .ok_or_else(|| YarpError::protocol(what, "axis count is not a small integer"))
}

pub fn parse_encoders(what: &str, reply: &[Value]) -> Result<Vec<f64>, YarpError> {
    numbers(what, field(what, reply)?)
}

pub fn parse_flag(what: &str, reply: &[Value]) -> Result<bool, YarpError> {
    flag(field(what, reply)?).ok_or_else(|| YarpError::protocol(what, "flag is not a boolean"))
}

#[cfg(test)]
mod tests {
    use super::super::bottle::{Generation, ListStyle, encode, vocab};
    use super::*;

    fn ok() -> Value {
        Value::List(vec![Value::Vocab64(u64::from(vocab("ok")))])
    }

    #[test]
    fn calls_are_name_then_args_without_nul() {
        // Issue 5 (observed on 4.0): strings in thrift calls carry no NUL.
        let bytes = encode(&position_move(2, 10.0), Generation::V4, ListStyle::Wire);
        let mut expected: Vec<u8> = [256i32, 3, 4, 18]
            .iter()
            .flat_map(|w| w.to_le_bytes())
            .collect();
        expected.extend(b"positionMoveOneRPC");
        expected.extend([1i32, 2, 20].iter().flat_map(|w| w.to_le_bytes()));
        expected.extend(10.0f64.to_le_bytes());
        assert_eq!(bytes, expected);
    }

    #[test]
    fn replies_as_observed_on_4_0() {
        // `getAxesRPC` -> `([ok]) 6`.
        assert_eq!(parse_axes("t", &[ok(), Value::Int32(6)]).unwrap(), 6);
        let encs = Value::List(vec![Value::Float64(1.0), Value::Float64(2.0)]);
        assert_eq!(parse_encoders("t", &[ok(), encs]).unwrap(), vec![1.0, 2.0]);
        assert!(check_ok("t", &[ok()]).is_ok());
        assert!(check_ok("t", &[Value::vocab("ok")]).is_ok());
        assert!(parse_flag("t", &[ok(), Value::vocab("fail")]).is_ok_and(|f| !f));
    }

    #[test]
    fn non_ok_is_a_refusal() {
        let bad = Value::List(vec![Value::vocab("fail")]);
        assert!(matches!(
            check_ok("t", &[bad]),
            Err(YarpError::Refused { .. })
        ));
        assert!(parse_axes("t", &[ok()]).is_err());
        assert!(check_ok("t", &[]).is_err());
    }
}
