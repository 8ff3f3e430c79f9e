//! Bad input against the real bridge: a seeded fuzz-like loop of random and truncated JSON,
//! wrong types, huge numbers, NaN, binary and oversized frames. Every bad message must get
//! an error reply, the process must not crash, and the session must stay usable.

use headcal_testkit::serve::{Bridge, SECS, Ws};
use serde_json::{Value, json};
use std::time::{Duration, Instant};
use tungstenite::Message;

const BIN: &str = env!("CARGO_BIN_EXE_headcal");

/// xorshift64*: deterministic, so a failure replays with the same seed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn pick<'a>(&mut self, v: &'a [&'a str]) -> &'a str {
        v[self.below(v.len())]
    }
}

/// Valid messages, to truncate and mutate.
const VALID: &[&str] = &[
    r#"{"type":"ping","id":1}"#,
    r#"{"type":"move","id":2,"target":{"tilt":0.1,"swing":-0.2,"pan":0.0}}"#,
    r#"{"type":"sample","id":3,"count":5}"#,
    r#"{"type":"subscribe","id":4,"streams":[{"stream":"imu","rate_hz":10}]}"#,
    r#"{"type":"apply_zero","id":5,"offsets":{"tilt":0.1,"swing":0.0,"pan":0.0}}"#,
    r#"{"type":"request_control","id":6,"token":"x"}"#,
];

/// Values of the wrong type or out of any range.
const WEIRD: &[&str] = &[
    "null",
    "true",
    "\"text\"",
    "[]",
    "{}",
    "-1",
    "1e999",
    "-1e999",
    "NaN",
    "Infinity",
    "18446744073709551616",
    "1.5",
    "[1,2,3]",
    "{\"tilt\":\"x\"}",
    "\"\\u0000\"",
    "99999999999999999999999",
];

/// One bad message and whether the bridge must answer it with `bad_message`.
fn bad_message(rng: &mut Rng) -> String {
    match rng.below(8) {
        // A valid message cut short (never empty, never whole).
        0 => {
            let v = rng.pick(VALID);
            let cut = 1 + rng.below(v.len() - 1);
            v[..cut].to_string()
        }
        // Random printable bytes.
        1 => (0..1 + rng.below(60))
            .map(|_| (32 + rng.below(95)) as u8 as char)
            .collect(),
        // A required field with a value of the wrong type (extra fields are ignored, so
        // the field must be one the type needs).
        2 => {
            let pairs = [
                ("move", "target"),
                ("sample", "count"),
                ("subscribe", "streams"),
                ("apply_zero", "offsets"),
                ("request_control", "token"),
                ("stop", "id"),
            ];
            let (ty, field) = pairs[rng.below(pairs.len())];
            let mut weird = rng.pick(WEIRD);
            // The few weird values that are valid for a field: a string token, no streams.
            if (field == "token" && weird.starts_with('"')) || (field == "streams" && weird == "[]")
            {
                weird = "{}";
            }
            if field == "id" {
                format!(r#"{{"type":"{ty}","id":{weird}}}"#)
            } else {
                format!(r#"{{"type":"{ty}","id":7,"{field}":{weird}}}"#)
            }
        }
        // Huge or non-finite numbers where joints go.
        3 => {
            let w = rng.pick(&["1e999", "-1e999", "NaN", "Infinity", "\"0.1\"", "null"]);
            format!(r#"{{"type":"move","id":8,"target":{{"tilt":{w},"swing":0,"pan":0}}}}"#)
        }
        // Unknown or missing type.
        4 => rng
            .pick(&[
                r#"{"type":"dance","id":9}"#,
                r#"{"id":9}"#,
                r#"{"type":null}"#,
                r#"{"type":1}"#,
            ])
            .to_string(),
        // Not an object.
        5 => rng.pick(WEIRD).to_string(),
        // Deep nesting (past serde_json's recursion limit).
        6 => format!("{}{}", "[".repeat(200 + rng.below(800)), "]".repeat(10)),
        // A negative or fractional id.
        _ => rng
            .pick(&[
                r#"{"type":"ping","id":-1}"#,
                r#"{"type":"ping","id":1.5}"#,
                r#"{"type":"ping","id":1e30}"#,
            ])
            .to_string(),
    }
}

/// The error reply to a bad frame (skipping status and stream messages).
fn error_reply(ws: &mut Ws, what: &str) -> Value {
    ws.expect(SECS(5), what, |v| v["type"] == "error")
}

#[test]
fn random_and_malformed_messages_get_an_error_each_and_the_session_survives() {
    let mut bridge = Bridge::start(BIN, &["--time-scale", "10"]);
    let mut ws = bridge.controller();
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    for round in 0..300 {
        let msg = bad_message(&mut rng);
        ws.send_text(&msg);
        let e = error_reply(&mut ws, &format!("error for {msg:?}"));
        assert_eq!(e["code"], "bad_message", "round {round}: {msg:?} → {e}");
        if round % 50 == 49 {
            assert!(ws.alive(), "session intact after round {round}");
        }
    }
    // Values valid as JSON but out of range are refused by the bridge's own checks.
    for (msg, code) in [
        (json!({"type":"sample","id":20,"count":0}), "bad_message"),
        (
            json!({"type":"sample","id":21,"count":1_000_000}),
            "bad_message",
        ),
        (
            json!({"type":"subscribe","id":22,"streams":[{"stream":"imu","rate_hz":-5}]}),
            "bad_message",
        ),
        (
            json!({"type":"subscribe","id":23,"streams":[{"stream":"imu","rate_hz":0}]}),
            "bad_message",
        ),
        (
            json!({"type":"apply_zero","id":24,"offsets":{"tilt":1e300,"swing":0,"pan":0}}),
            "limit_exceeded",
        ),
        (
            json!({"type":"inject","id":25,"fault":{"kind":"imu_stall","seconds":1}}),
            "unsupported",
        ),
    ] {
        let id = msg["id"].as_u64().unwrap();
        ws.send(msg);
        let e = ws.reply(id);
        assert_eq!(e["code"], code, "{e}");
    }
    // A binary frame.
    ws.ws
        .send(Message::binary(vec![0u8, 159, 146, 150]))
        .unwrap();
    assert_eq!(error_reply(&mut ws, "binary")["code"], "bad_message");
    // An oversized (but not huge) frame: too_large, and the connection stays.
    let big = format!(
        r#"{{"type":"ping","id":1,"pad":"{}"}}"#,
        "x".repeat(70 * 1024)
    );
    ws.send_text(&big);
    assert_eq!(error_reply(&mut ws, "too_large")["code"], "too_large");
    assert!(ws.alive(), "session intact after an oversized frame");
    // A frame over the hard limit closes this connection only.
    let mut victim = bridge.observer();
    let huge = "y".repeat(2 * 1024 * 1024);
    let _ = victim.ws.send(Message::text(huge));
    assert!(victim.recv(Duration::from_secs(5)).is_none() || !victim.alive());
    assert!(ws.alive(), "other sessions are untouched");
    assert!(bridge.is_running(), "the bridge did not crash");
    let mut fresh = bridge.observer();
    assert!(fresh.alive());
}

#[test]
fn a_flood_is_rate_limited_and_the_connection_kept() {
    let bridge = Bridge::start(BIN, &[]);
    let mut ws = bridge.observer();
    for i in 0..1000u64 {
        ws.send(json!({"type":"ping","id":i}));
    }
    let (mut pongs, mut limited) = (0, 0);
    while let Some(v) = ws.recv(Duration::from_millis(500)) {
        match (v["type"].as_str(), v["code"].as_str()) {
            (Some("pong"), _) => pongs += 1,
            (Some("error"), Some("rate_limited")) => limited += 1,
            _ => {}
        }
    }
    assert_eq!(pongs + limited, 1000, "every message answered");
    assert!(
        limited > 0 && pongs >= 400,
        "pongs {pongs}, rate_limited {limited}"
    );
    std::thread::sleep(Duration::from_millis(500));
    assert!(ws.alive());
}

/// A `stop` is exempt from the rate limit: a client (controller or observer) that has just
/// sent three times the rate in pings still gets its `stop` carried out, and answered
/// within 100 ms. (The rate used to be checked before the message was parsed, so such a
/// stop was answered `rate_limited` and never reached the robot.)
#[test]
fn a_stop_over_the_rate_is_carried_out_for_a_controller_and_an_observer() {
    let bridge = Bridge::start(BIN, &[]);
    let mut ctl = bridge.controller();
    let mut observer = bridge.observer();
    for (who, sender) in ["controller", "observer"].into_iter().enumerate() {
        // A long move (0.8 rad at 0.5 rad/s): it is in progress when the stop comes.
        let target = if who == 0 { 0.8 } else { -0.8 };
        let id = ctl.id();
        ctl.send(json!({"type":"move","id":id,"target":{"tilt":target,"swing":0.0,"pan":0.0}}));
        let ack = ctl.reply(id);
        assert_eq!(ack["type"], "ack", "{ack}");
        let ws = if who == 0 { &mut ctl } else { &mut observer };
        // Three times the sustained rate (200/s) at once: over the burst of 400.
        for i in 0..600u64 {
            ws.send(json!({"type":"ping","id":i}));
        }
        let stop_id = 9000 + who as u64;
        let sent = Instant::now();
        ws.send(json!({"type":"stop","id":stop_id}));
        let answer = ws.expect(SECS(5), "the stop's answer", |m| m["id"] == stop_id);
        let took = sent.elapsed();
        assert_eq!(answer["type"], "stopped", "{sender}: {answer}");
        assert!(
            took < Duration::from_millis(100),
            "{sender}: answered after {took:?}"
        );
        // The move ends short of its target: the head was stopped.
        let done = ctl.expect(SECS(5), "move_done", |m| m["type"] == "move_done");
        assert_eq!(done["reached"], false, "{sender}: {done}");
        // Let both buckets refill before the next round.
        std::thread::sleep(SECS(3));
        while ctl.recv(Duration::from_millis(50)).is_some() {}
        while observer.recv(Duration::from_millis(50)).is_some() {}
    }
}
