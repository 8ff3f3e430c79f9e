//! The peer's control-board RPC, in both generations: what a YARP 3.x
//! `controlBoard_nws_yarp`/wrapper answers on `/<robot>/head/rpc:i` (vocab RPC) and what a
//! 4.x one answers on `/<robot>/head/nws/rpc:i` (thrift), as observed (issue 5).

use super::super::bottle::{Generation, Value, vocab};
use super::robot::{AXES, Robot};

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
    x?.as_int().and_then(|i| usize::try_from(i).ok())
}

/// Answers one request.
pub fn handle(
    generation: Generation,
    req: &[Value],
    robot: &mut Robot,
    counter: i32,
) -> Vec<Value> {
    match generation {
        Generation::V3 => v3(req, robot, counter),
        Generation::V4 => v4(req, robot),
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
        ("get", "don") => match axis(req.get(2)) {
            Some(a) if a < AXES => get("don", Value::Int32(i32::from(robot.is_done()))),
            _ => ok(false),
        },
        ("get", "prot") => vec![
            v("prot"),
            Value::Int32(1),
            Value::Int32(9),
            Value::Int32(0),
            v("ok"),
        ],
        ("set", "pos") => match (axis(req.get(2)), req.get(3).and_then(Value::as_f64)) {
            (Some(a), Some(deg)) => ok(robot.move_to(a, deg)),
            _ => ok(false),
        },
        ("set", "vel") => match (axis(req.get(2)), req.get(3).and_then(Value::as_f64)) {
            (Some(a), Some(s)) => ok(robot.set_speed(a, s)),
            _ => ok(false),
        },
        ("set", "sto") => match axis(req.get(2)) {
            Some(a) => ok(robot.stop(a)),
            None => ok(false),
        },
        _ => ok(false),
    }
}

fn v4(req: &[Value], robot: &mut Robot) -> Vec<Value> {
    let ret = |ok: bool| {
        let word = if ok { "ok" } else { "fail" };
        Value::List(vec![Value::Vocab64(u64::from(vocab(word)))])
    };
    let name = req.first().and_then(Value::as_str).unwrap_or_default();
    let arg_axis = axis(req.get(1));
    let arg_f64 = req.get(2).and_then(Value::as_f64);
    match name {
        "getAxesRPC" => vec![ret(true), Value::Int32(AXES as i32)],
        "getEncoderAllRPC" => vec![
            ret(true),
            Value::List(
                robot
                    .encoders()
                    .iter()
                    .map(|&d| Value::Float64(d))
                    .collect(),
            ),
        ],
        "positionMoveOneRPC" => match (arg_axis, arg_f64) {
            (Some(a), Some(deg)) => vec![ret(robot.move_to(a, deg))],
            _ => vec![ret(false)],
        },
        "setTrajSpeedOneRPC" => match (arg_axis, arg_f64) {
            (Some(a), Some(s)) => vec![ret(robot.set_speed(a, s))],
            _ => vec![ret(false)],
        },
        "checkMotionDoneAllRPC" => {
            let done = robot.is_done();
            vec![ret(true), v(if done { "ok" } else { "fail" })]
        }
        "stopAllRPC" => {
            let all = (0..AXES).all(|a| robot.stop(a));
            vec![ret(all)]
        }
        "setControlModeAllRPC" => vec![ret(true)],
        _ => vec![ret(false)],
    }
}
