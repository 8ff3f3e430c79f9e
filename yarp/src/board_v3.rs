//! YARP 3.x's classic control-board RPC on `/<robot>/head/rpc:i` (`ControlBoardVocabs.h`,
//! `RPCMessagesParser.cpp`; replies as observed on YARP 3.12.3, issues 5 and 12):
//! `[get] [axes]` -> `[is] [axes] 6 [tsta] n t [ok]`, `[get] [encs]` ->
//! `[is] [encs] (..6 doubles..) [tsta] n t [ok]`, `[get] [name] j` ->
//! `[is] [name] "joint0" [tsta] n t [ok]` (a string without NUL), `[set] [pos] j deg` ->
//! `[ok]`, `[set] [vel] j v`, `[get] [don] j` -> `[is] [don] 0|1 ...`, `[set] [sto] j`.
//! Every call names one axis, so the neck's calls never touch the eyes. A command the
//! board cannot carry out is answered `[fail]`; one it does not know, `[nak]` (3.12).

use super::bottle::{Value, to_text};
use super::error::YarpError;

fn v(s: &str) -> Value {
    Value::vocab(s)
}

/// `[get] [axes]`: how many axes the board has.
pub fn get_axes() -> Vec<Value> {
    vec![v("get"), v("axes")]
}

/// `[get] [encs]`: every axis's encoder (degrees).
pub fn get_encoders() -> Vec<Value> {
    vec![v("get"), v("encs")]
}

/// `[set] [vel] axis deg/s`: the reference speed of `axis`'s position moves.
pub fn set_speed(axis: usize, deg_s: f64) -> Vec<Value> {
    vec![
        v("set"),
        v("vel"),
        Value::Int32(axis as i32),
        Value::Float64(deg_s),
    ]
}

/// `[set] [pos] axis deg`: a position move of `axis`.
pub fn position_move(axis: usize, deg: f64) -> Vec<Value> {
    vec![
        v("set"),
        v("pos"),
        Value::Int32(axis as i32),
        Value::Float64(deg),
    ]
}

/// `[get] [name] axis`: the axis's name (`IAxisInfo`).
pub fn get_name(axis: usize) -> Vec<Value> {
    vec![v("get"), v("name"), Value::Int32(axis as i32)]
}

/// `[get] [don] axis`: whether `axis`'s move is done.
pub fn motion_done(axis: usize) -> Vec<Value> {
    vec![v("get"), v("don"), Value::Int32(axis as i32)]
}

/// `[set] [sto] axis`: stops `axis`.
pub fn stop(axis: usize) -> Vec<Value> {
    vec![v("set"), v("sto"), Value::Int32(axis as i32)]
}

/// Checks that a reply ends in `[ok]`; `[fail]` and `[nak]` are refusals.
pub fn check_ok<'a>(what: &str, reply: &'a [Value]) -> Result<&'a [Value], YarpError> {
    match reply.last() {
        Some(last) if last.is_vocab("ok") => Ok(reply),
        _ if reply.iter().any(|x| x.is_vocab("nak")) => Err(YarpError::Refused {
            what: what.to_string(),
            reply: format!(
                "{} (YARP 3 answers a command it does not know so)",
                to_text(reply)
            ),
        }),
        _ if reply.iter().any(|x| x.is_vocab("fail")) => Err(YarpError::Refused {
            what: what.to_string(),
            reply: to_text(reply),
        }),
        _ => Err(YarpError::protocol(
            what,
            format!("reply ({}) does not end in [ok]", to_text(reply)),
        )),
    }
}

/// The value of a `[get]` reply: `[is] [<what>] value ... [ok]`.
fn get_value<'a>(what: &str, reply: &'a [Value], key: &str) -> Result<&'a Value, YarpError> {
    let reply = check_ok(what, reply)?;
    match reply {
        [is, k, value, ..] if is.is_vocab("is") && k.is_vocab(key) => Ok(value),
        _ => Err(YarpError::protocol(
            what,
            format!("expected [is] [{key}] ..., got ({})", to_text(reply)),
        )),
    }
}

/// The axis count in the reply to [`get_axes`] (`what` names the port in errors).
pub fn parse_axes(what: &str, reply: &[Value]) -> Result<usize, YarpError> {
    get_value(what, reply, "axes")?
        .as_int()
        .filter(|&n| (0..=1024).contains(&n))
        .map(|n| n as usize)
        .ok_or_else(|| YarpError::protocol(what, "axis count is not a small integer"))
}

/// The encoders (degrees) in the reply to [`get_encoders`].
pub fn parse_encoders(what: &str, reply: &[Value]) -> Result<Vec<f64>, YarpError> {
    numbers(what, get_value(what, reply, "encs")?)
}

/// The axis name in the reply to [`get_name`].
pub fn parse_name(what: &str, reply: &[Value]) -> Result<String, YarpError> {
    get_value(what, reply, "name")?
        .as_str()
        .map(str::to_string)
        .ok_or_else(|| YarpError::protocol(what, "axis name is not a string"))
}

/// The done flag in the reply to [`motion_done`].
pub fn parse_flag(what: &str, reply: &[Value]) -> Result<bool, YarpError> {
    flag(get_value(what, reply, "don")?)
        .ok_or_else(|| YarpError::protocol(what, "motion-done flag is not a boolean"))
}

/// A list of finite numbers.
pub fn numbers(what: &str, v: &Value) -> Result<Vec<f64>, YarpError> {
    let list = v
        .as_list()
        .ok_or_else(|| YarpError::protocol(what, format!("expected a list, got {v}")))?;
    list.iter()
        .map(|x| x.as_f64().filter(|f| f.is_finite()))
        .collect::<Option<Vec<f64>>>()
        .ok_or_else(|| YarpError::protocol(what, "list holds a non-number or a non-finite value"))
}

/// A boolean as YARP writes one: an int (0 or 1) or the vocab `[ok]` / `[fail]`.
pub fn flag(v: &Value) -> Option<bool> {
    match v {
        Value::Int32(_) | Value::Int64(_) => v.as_int().map(|i| i != 0),
        _ if v.is_vocab("ok") => Some(true),
        _ if v.is_vocab("fail") => Some(false),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tsta_ok() -> Vec<Value> {
        vec![v("tsta"), Value::Int32(3), Value::Float64(17.5), v("ok")]
    }

    #[test]
    fn replies_as_observed_on_3_12() {
        // Issue 5: `[is] [axes] 6 [tsta] n t [ok]`.
        let mut r = vec![v("is"), v("axes"), Value::Int32(6)];
        r.extend(tsta_ok());
        assert_eq!(parse_axes("t", &r).unwrap(), 6);
        // `[is] [encs] (..6 doubles..) [tsta] n t [ok]`.
        let mut r = vec![
            v("is"),
            v("encs"),
            Value::List((0..6).map(|i| Value::Float64(f64::from(i))).collect()),
        ];
        r.extend(tsta_ok());
        assert_eq!(
            parse_encoders("t", &r).unwrap(),
            vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
        );
        assert!(check_ok("t", &[v("ok")]).is_ok());
    }

    #[test]
    fn motion_done_as_fake_motion_control_answers() {
        // Issue 12, YARP 3.12.3 with fakeMotionControl: `[get] [don] j` is always
        // `[is] [don] 0 [tsta] n t [ok]`.
        let mut r = vec![v("is"), v("don"), Value::Int32(0)];
        r.extend(tsta_ok());
        assert!(!parse_flag("t", &r).unwrap());
        r[2] = Value::Int32(1);
        assert!(parse_flag("t", &r).unwrap());
    }

    #[test]
    fn axis_names_are_strings_without_nul() {
        // Issue 12, from YARP 3.12.3: in the reply to `[get] [name] 0` the name is
        // `04 00 00 00 06 00 00 00 6a 6f 69 6e 74 30` (STRING, length 6, no NUL).
        use super::super::bottle::{Generation, decode};
        let name = [
            0x04, 0x00, 0x00, 0x00, 0x06, 0x00, 0x00, 0x00, 0x6a, 0x6f, 0x69, 0x6e, 0x74, 0x30,
        ];
        let mut bytes: Vec<u8> = [256i32, 7, 9]
            .iter()
            .flat_map(|w| w.to_le_bytes())
            .collect();
        bytes.extend(b"is\0\0");
        bytes.extend(9i32.to_le_bytes());
        bytes.extend(b"name");
        bytes.extend(name);
        for w in [9i32, 0x61747374, 1, 3, 10] {
            bytes.extend(w.to_le_bytes());
        }
        bytes.extend(17.5f64.to_le_bytes());
        bytes.extend(9i32.to_le_bytes());
        bytes.extend(b"ok\0\0");
        let reply = decode(&bytes, Generation::V3).unwrap();
        assert_eq!(parse_name("t", &reply).unwrap(), "joint0");
    }

    #[test]
    fn nak_is_a_refusal() {
        // Issue 12: YARP 3.12.3 answers an unknown command `[nak]`.
        match check_ok("/icub/head/rpc:i ([get] [xyz])", &[v("nak")]) {
            Err(e @ YarpError::Refused { .. }) => {
                assert!(e.to_string().contains("answered [nak]"), "{e}")
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            parse_flag("t", &[v("nak")]),
            Err(YarpError::Refused { .. })
        ));
    }

    #[test]
    fn fail_is_a_refusal_and_garbage_a_protocol_error() {
        assert!(matches!(
            check_ok("t", &[v("fail")]),
            Err(YarpError::Refused { .. })
        ));
        assert!(matches!(
            parse_axes("t", &[v("is"), v("encs"), Value::Int32(6), v("ok")]),
            Err(YarpError::Protocol { .. })
        ));
        assert!(parse_encoders("t", &[v("is"), v("encs"), Value::Int32(1), v("ok")]).is_err());
        let nan = Value::List(vec![Value::Float64(f64::NAN)]);
        assert!(parse_encoders("t", &[v("is"), v("encs"), nan, v("ok")]).is_err());
        assert!(parse_flag("t", &[v("is"), v("don"), Value::Int32(1), v("ok")]).unwrap());
        assert!(check_ok("t", &[]).is_err());
    }
}
