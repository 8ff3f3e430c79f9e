//! A robot that sends garbage: the link answers with a clear error, never a panic or a
//! hang. And the text-level parsers, fuzzed.

use super::super::bottle::{Generation, Value};
use super::super::carrier::split_command;
use super::super::imu::{ImuFormat, accelerometer};
use super::super::name::parse_reply;
use super::super::{HeadSpec, YarpConfig, YarpLink};
use crate::LinkError;
use proptest::prelude::*;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpListener};
use std::time::{Duration, Instant};

/// A name server that sends every name to one port, which completes the handshake and
/// then answers anything with `reply` and an ack.
fn fake_robot(reply: Vec<u8>) -> SocketAddr {
    let port = TcpListener::bind("127.0.0.1:0").unwrap();
    let port_addr = port.local_addr().unwrap();
    std::thread::spawn(move || {
        for s in port.incoming().flatten() {
            let reply = reply.clone();
            std::thread::spawn(move || {
                let mut s = s;
                let _ = s.set_read_timeout(Some(Duration::from_secs(3)));
                let mut head = [0u8; 12];
                if s.read_exact(&mut head).is_err() {
                    return;
                }
                let len = i32::from_le_bytes([head[8], head[9], head[10], head[11]]).clamp(0, 1000);
                let mut name = vec![0u8; len as usize];
                let _ = s.read_exact(&mut name);
                let _ = s.write_all(b"YA\x00\x00\x00\x00RP");
                // Every request (each read, near enough) gets `reply` and an ack.
                let mut buf = [0u8; 512];
                while matches!(s.read(&mut buf), Ok(n) if n > 0) {
                    let _ = s.write_all(&reply);
                    let _ = s.write_all(b"YA\x00\x00\x00\x00RP"); // the ack
                }
            });
        }
    });
    let ns = TcpListener::bind("127.0.0.1:0").unwrap();
    let ns_addr = ns.local_addr().unwrap();
    std::thread::spawn(move || {
        for s in ns.incoming().flatten() {
            let mut line = String::new();
            let _ = BufReader::new(&s).read_line(&mut line);
            let name = line.split_whitespace().nth(2).unwrap_or("/x").to_string();
            let mut w = &s;
            let _ = write!(
                w,
                "registration name {name} ip 127.0.0.1 port {} type tcp\r\n*** end of message\r\n",
                port_addr.port()
            );
        }
    });
    ns_addr
}

fn connect_to_garbage(reply: Vec<u8>, generation: Generation) -> LinkError {
    let config = YarpConfig {
        name_server: fake_robot(reply).to_string(),
        generation: Some(generation),
        reply_timeout_s: 1.0,
        connect_timeout_s: 0.5,
        ..YarpConfig::default()
    };
    let t = Instant::now();
    let e = match YarpLink::connect(config, HeadSpec::icub()) {
        Err(e) => e,
        Ok(_) => panic!("connected to garbage"),
    };
    assert!(t.elapsed() < Duration::from_secs(5), "gave up in time");
    e
}

#[test]
fn garbage_replies_are_protocol_errors() {
    let words = |ws: &[i32]| ws.iter().flat_map(|w| w.to_le_bytes()).collect::<Vec<u8>>();
    for (reply, g) in [
        (words(&[99, 0]), Generation::V3),                 // not a list
        (words(&[256, 1, 77, 0]), Generation::V3),         // unknown tag
        (words(&[256, 1, 4, -5]), Generation::V4),         // negative string length
        (words(&[256, 1, 9, 0x6c696166]), Generation::V3), // `[fail]` to getAxes: refused
        (words(&[256, 2, 1, 6, 1, 6]), Generation::V4),    // no return value
    ] {
        match connect_to_garbage(reply.clone(), g) {
            LinkError::Protocol(_) | LinkError::Refused(_) => {}
            e => panic!("{reply:?}: wrong error {e}"),
        }
    }
}

#[test]
fn an_incomplete_reply_times_out() {
    let e = connect_to_garbage(vec![0, 1, 0, 0, 200, 0, 0, 0, 1, 0], Generation::V3);
    assert!(matches!(e, LinkError::Timeout(_)), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn random_replies_never_panic(reply in proptest::collection::vec(any::<u8>(), 0..64),
                                  v4 in any::<bool>()) {
        let g = if v4 { Generation::V4 } else { Generation::V3 };
        let _ = connect_to_garbage(reply, g);
    }
}

proptest! {
    #[test]
    fn port_commands_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..64)) {
        let _ = split_command(&bytes);
    }

    #[test]
    fn name_replies_never_panic(text in "[ -~\r\n]{0,200}") {
        let _ = parse_reply(&text);
    }

    #[test]
    fn imu_layouts_never_panic(items in proptest::collection::vec(
                                   prop_oneof![Just(Value::Int32(1)), Just(Value::Float64(9.8)),
                                               Just(Value::List(vec![])),
                                               Just(Value::List(vec![Value::List(vec![
                                                   Value::List(vec![Value::Float64(1.0); 3]),
                                                   Value::Float64(0.0)])]))], 0..14),
                               sensor in 0usize..3) {
        let _ = accelerometer(&items, ImuFormat::Legacy);
        let _ = accelerometer(&items, ImuFormat::MultipleAnalogSensors { sensor });
    }
}
