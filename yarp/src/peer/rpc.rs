//! The peer's control-board RPC, in both generations, answered as real YARP answered
//! (issues 5 and 12): what a YARP 3.12 `controlBoard_nws_yarp` answers on
//! `/<robot>/head/rpc:i` (vocab RPC, `[nak]` to a command it does not know) and what a
//! 4.0 one answers on `/<robot>/head/nws/rpc:i` (thrift: VOCAB32 statuses, a bare `[ok]`
//! for a status-only method, `([ok]) value` for a struct, `[ok]`/`[fail]` booleans, a
//! specialised `[fail]` to an unknown method).

use super::super::bottle::{Generation, ListStyle, Value};
use super::robot::{AXES, Robot};
use super::wire::{Args, Unread, read_call};

fn v(s: &str) -> Value {
    Value::vocab(s)
}

fn tsta_ok(counter: i32) -> [Value; 4] {
    [
        v("tsta"),
        Value::Int32(counter),
        Value::Float64(0.0),
        v("ok"),
    ]
}

fn axis(x: Option<&Value>) -> Option<usize> {
    x?.as_int()
        .and_then(|i| usize::try_from(i).ok())
        .filter(|&a| a < AXES)
}

fn axis_of(j: i32) -> Option<usize> {
    usize::try_from(j).ok().filter(|&a| a < AXES)
}

/// Answers one request (`req` decoded, `body` its bytes): the reply and how its lists are
/// written, or `None` where the board sends no reply (4.x: a call YARP 4.0.0's generated
/// reader refuses without `reader.fail()`, [`super::wire`]): it then answers with the
/// carrier's ack alone. A call it refuses with `reader.fail()` is answered `[fail]`.
pub fn handle(
    generation: Generation,
    req: &[Value],
    body: &[u8],
    robot: &mut Robot,
    counter: i32,
) -> Option<(Vec<Value>, ListStyle)> {
    match generation {
        Generation::V3 => Some((v3(req, robot, counter), ListStyle::Bottle)),
        Generation::V4 => {
            let (name, args) = match read_call(body, generation) {
                Ok(call) => call,
                // `reader.fail()`'s reply, written as a Bottle writes it (specialised).
                Err(Unread::Fail) => return Some((vec![v("fail")], ListStyle::Bottle)),
                Err(Unread::Silent) => return None,
            };
            let group_call = matches!(name.as_str(), "stopGroupRPC" | "checkMotionDoneGroupRPC");
            if group_call && robot.quirks.unreadable_group_calls {
                return None;
            }
            Some(v4(&name, &args, robot))
        }
    }
}

fn v3(req: &[Value], robot: &mut Robot, counter: i32) -> Vec<Value> {
    let word = |i: usize| req.get(i).and_then(Value::as_vocab).unwrap_or_default();
    let ok = |done: bool| vec![v(if done { "ok" } else { "fail" })];
    let get = |key: &str, value: Value| {
        let mut r = vec![v("is"), v(key), value];
        r.extend(tsta_ok(counter));
        r
    };
    let j = axis(req.get(2));
    let x = req.get(3).and_then(Value::as_f64);
    match (word(0).as_str(), word(1).as_str()) {
        ("get", "axes") => get("axes", Value::Int32(AXES as i32)),
        ("get", "encs") => get(
            "encs",
            Value::List(
                robot
                    .encoders()
                    .iter()
                    .map(|&d| Value::Float64(d))
                    .collect(),
            ),
        ),
        ("get", "name") => match j.and_then(|a| robot.axis_name(a)) {
            Some(name) => get("name", Value::String(name)),
            None => ok(false),
        },
        ("get", "don") => match j {
            Some(a) => get("don", Value::Int32(i32::from(robot.reports_done([a])))),
            None => ok(false),
        },
        ("set", "pos") => match (j, x) {
            (Some(a), Some(deg)) => ok(robot.move_to(a, deg)),
            _ => ok(false),
        },
        ("set", "vel") => match (j, x) {
            (Some(a), Some(s)) => ok(robot.set_speed(a, s)),
            _ => ok(false),
        },
        ("set", "sto") => match j {
            Some(a) => ok(robot.stop(a)),
            None => ok(false),
        },
        _ => vec![v("nak")],
    }
}

/// A struct's status field: `([ok])`, or `([err1])` (generic) / `([err6])` (not ready).
fn ret(code: &str) -> Value {
    Value::List(vec![v(code)])
}

fn status(ok: bool) -> &'static str {
    if ok { "ok" } else { "err1" }
}

fn v4(name: &str, args: &Args, robot: &mut Robot) -> (Vec<Value>, ListStyle) {
    let wire = |r: Vec<Value>| (r, ListStyle::Wire);
    // A status-only method: a bare `[ok]` or `[err1]`.
    let bare = |ok: bool| wire(vec![v(status(ok))]);
    let flag = |b: bool| v(if b { "ok" } else { "fail" });
    let (j, x, group) = match args {
        Args::Axis(j) => (axis_of(*j), None, None),
        Args::AxisValue(j, x) => (axis_of(*j), Some(*x), None),
        Args::Axes(g) => (
            None,
            None,
            g.iter().map(|&a| axis_of(a)).collect::<Option<Vec<_>>>(),
        ),
        Args::None | Args::Unknown => (None, None, None),
    };
    let groups = !robot.quirks.no_group_calls;
    match name {
        "getAxesRPC" if robot.quirks.no_axis_info => wire(vec![ret("err6"), Value::Int32(0)]),
        "getAxesRPC" => wire(vec![ret("ok"), Value::Int32(AXES as i32)]),
        "getAxisNameRPC" => match j.and_then(|a| robot.axis_name(a)) {
            Some(n) => wire(vec![ret("ok"), Value::String(n)]),
            None => wire(vec![ret("err6"), Value::String(String::new())]),
        },
        "getEncoderAllRPC" => wire(vec![
            ret("ok"),
            Value::List(
                robot
                    .encoders()
                    .iter()
                    .map(|&d| Value::Float64(d))
                    .collect(),
            ),
        ]),
        "positionMoveOneRPC" => {
            bare(matches!((j, x), (Some(a), Some(deg)) if robot.move_to(a, deg)))
        }
        "setTrajSpeedOneRPC" => bare(matches!((j, x), (Some(a), Some(s)) if robot.set_speed(a, s))),
        "checkMotionDoneAllRPC" => wire(vec![ret("ok"), flag(robot.reports_done(0..AXES))]),
        "checkMotionDoneOneRPC" => match j {
            Some(a) => wire(vec![ret("ok"), flag(robot.reports_done([a]))]),
            None => wire(vec![ret("err1"), flag(false)]),
        },
        "checkMotionDoneGroupRPC" if groups => match group {
            Some(g) => wire(vec![ret("ok"), flag(robot.reports_done(g))]),
            None => wire(vec![ret("err1"), flag(false)]),
        },
        "stopAllRPC" => bare((0..AXES).all(|a| robot.stop(a))),
        "stopOneRPC" => bare(j.is_some_and(|a| robot.stop(a))),
        "stopGroupRPC" if groups => {
            bare(group.is_some_and(|g| g.into_iter().all(|a| robot.stop(a))))
        }
        "setControlModeAllRPC" => bare(true),
        // An unknown method: `[fail]`, written as a Bottle writes it (specialised).
        _ => (vec![v("fail")], ListStyle::Bottle),
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::bottle::{decode, encode};
    use super::*;
    use headcal_core::Joints;

    /// The reply's bytes to `req` written as the link writes calls (empty: the ack alone).
    fn answer(g: Generation, robot: &mut Robot, req: Vec<Value>) -> Vec<u8> {
        let style = match g {
            Generation::V3 => ListStyle::Bottle,
            Generation::V4 => ListStyle::Wire,
        };
        let body = encode(&req, g, style);
        match handle(g, &req, &body, robot, 1) {
            Some((reply, style)) => encode(&reply, g, style),
            None => vec![],
        }
    }

    fn call(name: &str, args: Vec<Value>) -> Vec<Value> {
        let mut v = vec![Value::String(name.into())];
        v.extend(args);
        v
    }

    #[test]
    fn the_peer_answers_with_real_yarp_4_bytes() {
        // Issue 12, from YARP 4.0.0: a status-only method answers
        // `00 01 00 00 01 00 00 00 09 00 00 00 6f 6b 00 00`; an unknown method
        // `09 01 00 00 01 00 00 00 66 61 69 6c`.
        let mut r = Robot::new(Joints::ZERO, 0.0, 1);
        let group = Value::List(vec![Value::Int32(0), Value::Int32(1), Value::Int32(2)]);
        assert_eq!(
            answer(Generation::V4, &mut r, call("stopGroupRPC", vec![group])),
            [
                0x00, 0x01, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x09, 0x00, 0x00, 0x00, 0x6f, 0x6b,
                0x00, 0x00
            ]
        );
        assert_eq!(
            answer(Generation::V4, &mut r, call("noSuchMethodRPC", vec![])),
            [
                0x09, 0x01, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x66, 0x61, 0x69, 0x6c
            ]
        );
        // fakeMotionControl: `checkMotionDoneAllRPC` is `([ok]) [fail]`, `getAxesRPC`
        // `([err6]) 0`.
        r.quirks.never_done = true;
        r.quirks.no_axis_info = true;
        let done = answer(
            Generation::V4,
            &mut r,
            call("checkMotionDoneAllRPC", vec![]),
        );
        assert_eq!(
            decode(&done, Generation::V4).unwrap(),
            vec![ret("ok"), v("fail")]
        );
        let axes = answer(Generation::V4, &mut r, call("getAxesRPC", vec![]));
        assert_eq!(
            decode(&axes, Generation::V4).unwrap(),
            vec![ret("err6"), Value::Int32(0)]
        );
    }

    #[test]
    fn the_peer_answers_as_yarp_3_12() {
        // Issue 12, YARP 3.12.3: `[nak]` to an unknown command; names are strings with no
        // NUL (`04 00 00 00 06 00 00 00 6a 6f 69 6e 74 30`).
        let mut r = Robot::new(Joints::ZERO, 0.0, 1);
        let nak = answer(Generation::V3, &mut r, vec![v("get"), v("xyz")]);
        assert_eq!(decode(&nak, Generation::V3).unwrap(), vec![v("nak")]);
        let name = answer(
            Generation::V3,
            &mut r,
            vec![v("get"), v("name"), Value::Int32(0)],
        );
        let element = [
            0x04, 0x00, 0x00, 0x00, 0x06, 0x00, 0x00, 0x00, 0x6a, 0x6f, 0x69, 0x6e, 0x74, 0x30,
        ];
        assert!(
            name.windows(element.len()).any(|w| w == element),
            "{name:02x?}"
        );
    }

    #[test]
    fn neck_calls_leave_the_eyes_alone() {
        let mut r = Robot::new(Joints::ZERO, 0.0, 1);
        let neck = Value::List(vec![Value::Int32(0), Value::Int32(1), Value::Int32(2)]);
        answer(Generation::V4, &mut r, call("stopGroupRPC", vec![neck]));
        for a in 0..3 {
            answer(
                Generation::V3,
                &mut r,
                vec![v("set"), v("sto"), Value::Int32(a)],
            );
        }
        assert_eq!(r.stops(), [2, 2, 2, 0, 0, 0]);
        answer(Generation::V4, &mut r, call("stopAllRPC", vec![]));
        assert_eq!(r.stops(), [3, 3, 3, 1, 1, 1]);
    }

    /// Little-endian int32 words.
    fn words(ws: &[i32]) -> Vec<u8> {
        ws.iter().flat_map(|w| w.to_le_bytes()).collect()
    }

    /// Every call the link writes to a YARP 4 board, as it writes it, read back by the
    /// reader that follows YARP 4.0.0's (`super::super::wire`): the method and arguments
    /// the link meant, nothing refused.
    #[test]
    fn every_call_the_link_writes_is_read_as_yarp_4_reads_it() {
        use crate::board_v4 as b;
        let cases: Vec<(Vec<Value>, &str, Args)> = vec![
            (b::get_axes(), "getAxesRPC", Args::None),
            (b::get_axis_name(1), "getAxisNameRPC", Args::Axis(1)),
            (b::get_encoders(), "getEncoderAllRPC", Args::None),
            (
                b::set_speed(2, 11.5),
                "setTrajSpeedOneRPC",
                Args::AxisValue(2, 11.5),
            ),
            (
                b::position_move(0, -7.25),
                "positionMoveOneRPC",
                Args::AxisValue(0, -7.25),
            ),
            (
                b::motion_done_group(&[0, 1, 2]),
                "checkMotionDoneGroupRPC",
                Args::Axes(vec![0, 1, 2]),
            ),
            (
                b::stop_group(&[0, 1, 2]),
                "stopGroupRPC",
                Args::Axes(vec![0, 1, 2]),
            ),
            (b::stop_all(), "stopAllRPC", Args::None),
        ];
        for (call, name, args) in cases {
            let bytes = encode(&call, Generation::V4, ListStyle::Wire);
            assert_eq!(
                read_call(&bytes, Generation::V4),
                Ok((name.to_string(), args)),
                "{bytes:02x?}"
            );
        }
    }

    /// The peer's struct replies, byte for byte as YARP 4.0.0's generated writers write
    /// them: `writeListHeader(2)`, the status nested (`ReturnValue::write`: LIST, 1,
    /// VOCAB32, the code), then the field: `return_getEncoderAll::write_val`'s
    /// `writeListBegin(BOTTLE_TAG_FLOAT64, n)` and raw doubles; `writeBool`'s VOCAB32
    /// `ok`/`fail`; `writeString` without NUL.
    #[test]
    fn struct_replies_are_written_as_yarp_4_writes_them() {
        let mut r = Robot::new(Joints::ZERO, 0.0, 1);
        let status = |code: &[u8; 4]| {
            let mut b = words(&[256, 2, 256, 1, 9]);
            b.extend(code);
            b
        };
        let got = answer(Generation::V4, &mut r, call("getEncoderAllRPC", vec![]));
        let mut want = status(b"ok\0\0");
        want.extend(words(&[256 | 20, AXES as i32]));
        for d in r.encoders() {
            want.extend(d.to_le_bytes());
        }
        assert_eq!(got, want);
        let group = || Value::List(vec![Value::Int32(0), Value::Int32(1), Value::Int32(2)]);
        let got = answer(
            Generation::V4,
            &mut r,
            call("checkMotionDoneGroupRPC", vec![group()]),
        );
        let mut want = status(b"ok\0\0");
        want.extend(words(&[9]));
        want.extend(b"ok\0\0");
        assert_eq!(got, want);
        let got = answer(
            Generation::V4,
            &mut r,
            call("getAxisNameRPC", vec![Value::Int32(1)]),
        );
        let mut want = status(b"ok\0\0");
        want.extend(words(&[4, 6]));
        want.extend(b"joint1");
        assert_eq!(got, want);
    }
}
