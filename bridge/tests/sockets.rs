//! The bridge's connections at the socket level: WebSocket framing as RFC 6455 has it (read
//! with tungstenite's own frame decoder, not the bridge's), the deadlines and caps that keep
//! slow or idle clients from locking others out.

use headcal_testkit::serve::{Bridge, SECS};
use serde_json::{Value, json};
use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};
use tungstenite::protocol::frame::coding::{CloseCode, Control, Data, OpCode};
use tungstenite::protocol::frame::{Frame, FrameSocket};

const BIN: &str = env!("CARGO_BIN_EXE_headcal");

/// A WebSocket client that sees every frame: the upgrade done by hand, frames through
/// tungstenite's `FrameSocket` (masked, as a client's must be).
struct RawWs {
    frames: FrameSocket<TcpStream>,
}

impl RawWs {
    fn connect(addr: &str) -> RawWs {
        let mut s = TcpStream::connect(addr).expect("connect");
        s.set_nodelay(true).ok();
        write!(
            s,
            "GET /ws HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n"
        )
        .unwrap();
        // Byte by byte up to the blank line, so that no frame byte is taken with the head.
        let mut head = Vec::new();
        let mut b = [0u8; 1];
        while !head.ends_with(b"\r\n\r\n") {
            s.read_exact(&mut b).expect("the upgrade answer");
            head.push(b[0]);
        }
        let head = String::from_utf8_lossy(&head);
        assert!(head.starts_with("HTTP/1.1 101"), "{head}");
        // RFC 6455 §1.3's example key and its accept value.
        assert!(head.contains("s3pPLMBiTxaQ9kYGzzhZRbK+xOo="), "{head}");
        RawWs {
            frames: FrameSocket::new(s),
        }
    }

    fn send_frame(&mut self, mut frame: Frame) {
        frame.header_mut().mask = Some([0x37, 0xfa, 0x21, 0x3d]);
        self.frames.send(frame).expect("send a frame");
    }

    fn send_json(&mut self, v: Value) {
        self.send_frame(Frame::message(
            v.to_string(),
            OpCode::Data(Data::Text),
            true,
        ));
    }

    /// The next frame, `None` at the end of the stream (or after `timeout`).
    fn next(&mut self, timeout: Duration) -> Option<Frame> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return None;
            }
            self.frames.get_mut().set_read_timeout(Some(left)).ok();
            match self.frames.read(None) {
                Ok(f) => return f,
                Err(tungstenite::Error::Io(e))
                    if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
                Err(e) => panic!("not a valid WebSocket frame from the bridge: {e}"),
            }
        }
    }
}

fn is_close(f: &Frame) -> bool {
    f.header().opcode == OpCode::Control(Control::Close)
}

/// Every frame until the bridge ends the stream (at most `timeout`).
fn frames_to_the_end(ws: &mut RawWs, timeout: Duration) -> Vec<Frame> {
    let deadline = Instant::now() + timeout;
    let mut v = Vec::new();
    while let Some(f) = ws.next(deadline.saturating_duration_since(Instant::now())) {
        v.push(f);
    }
    v
}

/// RFC 6455 §5.5.1: "After sending a Close frame, the endpoint MUST NOT send any further
/// data frames." Here the client closes while the robot thread streams to it (the simulator
/// 50 times faster than real time: thousands of messages a second): the bridge's close
/// reply must be the last frame on the wire.
#[test]
fn no_frame_follows_the_bridges_close_frame() {
    let bridge = Bridge::start(BIN, &["--time-scale", "50"]);
    for round in 0..20 {
        let mut ws = RawWs::connect(&bridge.addr);
        ws.send_json(json!({"type":"hello","version":1,"client":"raw","role":"observe"}));
        ws.send_json(json!({"type":"subscribe","id":1,"streams":[
            {"stream":"imu","rate_hz":100},{"stream":"encoders","rate_hz":100},{"stream":"motion","rate_hz":100}]}));
        let mut imu = 0;
        while imu < 10 {
            let f = ws.next(SECS(5)).expect("stream data");
            if f.to_text().is_ok_and(|t| t.contains("\"imu\"")) {
                imu += 1;
            }
        }
        ws.send_frame(Frame::close(Some(tungstenite::protocol::CloseFrame {
            code: CloseCode::Normal,
            reason: "bye".into(),
        })));
        let rest = frames_to_the_end(&mut ws, SECS(5));
        let closes: Vec<usize> = (0..rest.len()).filter(|&i| is_close(&rest[i])).collect();
        assert_eq!(closes.len(), 1, "round {round}: one close frame back");
        let after = rest.len() - 1 - closes[0];
        assert_eq!(
            after, 0,
            "round {round}: {after} frames after the bridge's close frame"
        );
    }
}

/// The bridge's own close (Ctrl-C) reaches a client that is being streamed to, and nothing
/// follows it.
#[test]
fn the_shutdown_close_frame_reaches_a_streaming_client_last() {
    let mut bridge = Bridge::start(BIN, &[]);
    let mut ws = RawWs::connect(&bridge.addr);
    ws.send_json(json!({"type":"hello","version":1,"client":"raw","role":"observe"}));
    ws.send_json(json!({"type":"subscribe","id":1,"streams":[{"stream":"imu","rate_hz":100}]}));
    let first = ws.next(SECS(5)).expect("the hello");
    assert!(first.to_text().unwrap().contains("\"hello\""));
    std::thread::sleep(Duration::from_millis(200));
    let pid = bridge.pid();
    std::process::Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status()
        .unwrap();
    // The client answers the close like a browser would, once it sees it.
    let deadline = Instant::now() + SECS(10);
    let mut frames = Vec::new();
    while let Some(f) = ws.next(deadline.saturating_duration_since(Instant::now())) {
        let close = is_close(&f);
        frames.push(f);
        if close {
            ws.send_frame(Frame::close(None));
        }
    }
    let closes: Vec<usize> = (0..frames.len())
        .filter(|&i| is_close(&frames[i]))
        .collect();
    assert_eq!(closes.len(), 1, "one close frame from the bridge");
    assert_eq!(closes[0], frames.len() - 1, "the close frame is the last");
    let payload = frames[closes[0]].payload();
    assert_eq!(u16::from_be_bytes([payload[0], payload[1]]), 1001);
    assert!(bridge.interrupt().success());
}

/// A connection that sends the first `n` bytes of `bytes` one every `every`, in a thread,
/// and reports what the bridge answered and when (from the first byte).
fn trickle(
    addr: &str,
    bytes: Vec<u8>,
    every: Duration,
    upgrade_first: bool,
) -> std::thread::JoinHandle<(Vec<u8>, Duration)> {
    let addr = addr.to_string();
    std::thread::spawn(move || {
        let mut s = if upgrade_first {
            RawWs::connect(&addr).frames.into_inner().0
        } else {
            TcpStream::connect(&addr).unwrap()
        };
        s.set_read_timeout(Some(every)).unwrap();
        let start = Instant::now();
        let mut got = Vec::new();
        let mut buf = [0u8; 1024];
        for b in &bytes[..bytes.len() - 1] {
            if s.write_all(&[*b]).is_err() {
                break;
            }
            match s.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => {
                    got.extend_from_slice(&buf[..n]);
                    break;
                }
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
                Err(_) => break,
            }
        }
        let took = start.elapsed();
        s.set_read_timeout(Some(SECS(2))).unwrap();
        let _ = s.read_to_end(&mut got);
        (got, took)
    })
}

fn head_bytes(addr: &str) -> Vec<u8> {
    format!(
        "GET / HTTP/1.1\r\nHost: {addr}\r\nX-Padding: {}\r\n\r\n",
        "a".repeat(300)
    )
    .into_bytes()
}

fn hello_frame() -> Vec<u8> {
    let mut f = Frame::message(
        r#"{"type":"hello","version":1,"client":"slow","role":"observe"}"#.to_string(),
        OpCode::Data(Data::Text),
        true,
    );
    f.header_mut().mask = Some([1, 2, 3, 4]);
    let mut v = Vec::new();
    f.format(&mut v).unwrap();
    v
}

/// A plain `GET /`: the status, or `None` when the bridge closed without answering.
fn get_status(addr: &str) -> Option<u16> {
    let mut s = TcpStream::connect(addr).ok()?;
    s.set_read_timeout(Some(SECS(5))).ok()?;
    // A path the console never has (with the console built in, `/` is a 200).
    write!(s, "GET /no-such-file HTTP/1.1\r\nHost: {addr}\r\n\r\n").ok()?;
    let mut line = [0u8; 12];
    s.read_exact(&mut line).ok()?;
    std::str::from_utf8(&line[9..12]).ok()?.parse().ok()
}

/// The request head and the hello each have an overall deadline, however slowly the bytes
/// trickle in (on main, only each read had a 5 s timeout: a byte every second lived on).
#[test]
fn trickled_heads_and_hellos_are_cut_at_their_deadline() {
    let bridge = Bridge::start(BIN, &["--handshake-timeout", "0.6"]);
    let every = Duration::from_millis(100);
    let head = trickle(&bridge.addr, head_bytes(&bridge.addr), every, false);
    let hello = trickle(&bridge.addr, hello_frame(), every, true);
    let (got, took) = head.join().unwrap();
    let text = String::from_utf8_lossy(&got);
    assert!(text.starts_with("HTTP/1.1 408"), "{text}");
    assert!(text.contains("did not come within"), "{text}");
    assert!(
        took >= Duration::from_millis(500) && took < SECS(2),
        "{took:?}"
    );
    let (got, took) = hello.join().unwrap();
    // A close frame (0x88) with 1008 (policy) and the reason.
    assert_eq!(got.first(), Some(&0x88), "{got:?}");
    assert_eq!(u16::from_be_bytes([got[2], got[3]]), 1008);
    assert!(String::from_utf8_lossy(&got).contains("no hello within"));
    assert!(
        took >= Duration::from_millis(400) && took < SECS(2),
        "{took:?}"
    );
}

/// More slow connections than the bridge keeps waiting: each newcomer takes the place of
/// the longest waiting one, which is told so with a 503; a new client is served at once.
#[test]
fn a_newcomer_takes_the_place_of_the_longest_waiting_connection() {
    let bridge = Bridge::start(BIN, &["--max-waiting", "4"]);
    let every = Duration::from_millis(200);
    let first = trickle(&bridge.addr, head_bytes(&bridge.addr), every, false);
    std::thread::sleep(Duration::from_millis(300));
    let others: Vec<_> = (0..3)
        .map(|_| trickle(&bridge.addr, head_bytes(&bridge.addr), every, false))
        .collect();
    std::thread::sleep(Duration::from_millis(300));
    let t0 = Instant::now();
    assert_eq!(
        get_status(&bridge.addr),
        Some(404),
        "a new client is served"
    );
    assert!(t0.elapsed() < SECS(1));
    let (got, took) = first.join().unwrap();
    let text = String::from_utf8_lossy(&got);
    assert!(text.starts_with("HTTP/1.1 503"), "{text}");
    assert!(text.contains("waited longest"), "{text}");
    assert!(took < SECS(2), "{took:?}");
    for o in others {
        // Cut at their deadline (5 s) or evicted by the next one: never left waiting.
        let (got, _) = o.join().unwrap();
        assert!(String::from_utf8_lossy(&got).starts_with("HTTP/1.1 "));
    }
}

/// `headcal bench --slow 80`: with 80 connections trickling a byte a second (half request
/// heads, half hellos), new clients are served within a second (on main, the 64-connection
/// cap closed them unanswered) and the controller is answered.
#[test]
fn the_slow_client_probe_finds_new_clients_served_among_80_slow_ones() {
    let bridge = Bridge::start(BIN, &[]);
    let out = std::process::Command::new(BIN)
        .args([
            "bench",
            "--connect",
            &bridge.url(),
            "--token",
            &bridge.token,
        ])
        .args(["--requests", "100", "--clients", "1", "--seconds", "1"])
        .args([
            "--slow",
            "80",
            "--slow-probes",
            "5",
            "--busy-observers",
            "4",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("slow clients: 80 connections"), "{stdout}");
    assert!(stdout.contains("5 HTTP GETs (0 unanswered)"), "{stdout}");
    assert!(
        stdout.contains("5 WebSocket hellos (0 unanswered)"),
        "{stdout}"
    );
    assert!(
        stdout
            .contains("stop -> stopped among the slow clients, 4 observers pinging: 100 requests"),
        "{stdout}"
    );
}

/// Observers have a budget of their own: one too many is refused at its hello with
/// `too_many_clients` and close code 1013, and a controller still gets in.
#[test]
fn observers_beyond_their_cap_are_refused_and_a_controller_still_joins() {
    let bridge = Bridge::start(BIN, &["--max-observers", "2"]);
    let mut a = bridge.observer();
    let mut b = bridge.observer();
    let mut c = RawWs::connect(&bridge.addr);
    c.send_json(json!({"type":"hello","version":1,"client":"third","role":"observe"}));
    let err = c.next(SECS(5)).expect("an answer");
    let err: Value = serde_json::from_str(err.to_text().unwrap()).unwrap();
    assert_eq!(err["type"], "error", "{err}");
    assert_eq!(err["code"], "too_many_clients", "{err}");
    let close = c.next(SECS(5)).expect("a close frame");
    assert!(is_close(&close));
    assert_eq!(
        u16::from_be_bytes([close.payload()[0], close.payload()[1]]),
        1013
    );
    let mut ctl = bridge.controller();
    assert!(ctl.alive() && a.alive() && b.alive());
}

/// An observer that says nothing for `--observer-idle` is closed (1008, and why); one that
/// pings stays.
#[test]
fn a_silent_observer_is_closed_at_its_idle_timeout() {
    let bridge = Bridge::start(BIN, &["--observer-idle", "1.5", "--watchdog", "0.5"]);
    let mut silent = RawWs::connect(&bridge.addr);
    silent.send_json(json!({"type":"hello","version":1,"client":"silent","role":"observe"}));
    let mut talker = bridge.observer();
    let start = Instant::now();
    let mut close = None;
    while start.elapsed() < SECS(5) && close.is_none() {
        assert!(talker.alive());
        if let Some(f) = silent.next(Duration::from_millis(300))
            && is_close(&f)
        {
            close = Some((f, start.elapsed()));
        }
    }
    let (f, at) = close.expect("the silent observer was closed");
    assert!(at >= SECS(1) && at < Duration::from_millis(2500), "{at:?}");
    assert_eq!(u16::from_be_bytes([f.payload()[0], f.payload()[1]]), 1008);
    assert!(String::from_utf8_lossy(&f.payload()[2..]).contains("silent for 1.5 s"));
    assert!(talker.alive(), "the observer that pings stays");
}

/// A controller that stops reading (its socket and outbox full of stream data) is still
/// heard: its `stop` reaches the robot thread at once, since no thread waits on its socket
/// while holding its WebSocket. (Had the writer held the WebSocket while blocked on the full
/// socket, the stop would wait for the write timeout and the connection's end.)
#[test]
fn a_controller_with_a_stuck_downlink_still_gets_its_stop_through() {
    let mut bridge = Bridge::start(BIN, &["--time-scale", "50"]);
    let mut observer = bridge.observer();
    let mut ctl = bridge.controller();
    let r = ctl.request(json!({"type":"subscribe","streams":[
        {"stream":"imu","rate_hz":100},{"stream":"encoders","rate_hz":100},{"stream":"motion","rate_hz":100}]}));
    assert_eq!(r["type"], "ack");
    // Thousands of messages a second that the controller does not read: the socket's
    // buffers fill, then the bridge's writer for it blocks.
    std::thread::sleep(SECS(4));
    let t0 = Instant::now();
    ctl.send(json!({"type":"stop","id":4242}));
    let stopped = observer.expect(SECS(10), "the stop's broadcast", |m| {
        m["type"] == "stopped" && (m["id"] == 4242 || m["id"].is_null())
    });
    let took = t0.elapsed();
    // Other clients' copies carry no id (the id is the sender's); the reason tells the
    // controller's own stop from the release of a cut connection.
    assert_eq!(
        stopped["reason"], "stop requested",
        "the stop itself, not a disconnect: {stopped}"
    );
    assert!(took < SECS(1), "{took:?}");
    drop(ctl);
    drop(observer);
    assert!(bridge.interrupt().success());
    let errors = bridge.errors.lock().unwrap().join("\n");
    assert!(
        errors.contains("stream messages dropped"),
        "the controller's outbox did fill: {errors}"
    );
}

/// Issue 17.4: connections are tasks, not threads. Fifty observers that said hello leave
/// the bridge's thread count where it was (the thread edge had two threads each).
#[test]
fn idle_observers_cost_no_thread() {
    let bridge = Bridge::start(BIN, &["--max-observers", "100"]);
    let threads = || -> usize {
        let status = std::fs::read_to_string(format!("/proc/{}/status", bridge.pid())).unwrap();
        status
            .lines()
            .find_map(|l| l.strip_prefix("Threads:"))
            .and_then(|v| v.trim().parse().ok())
            .expect("a thread count")
    };
    let mut first = bridge.observer();
    assert!(first.alive());
    let before = threads();
    let observers: Vec<_> = (0..50).map(|_| bridge.observer()).collect();
    let during = threads();
    assert!(
        during <= before,
        "{before} threads before, {during} with 50 more observers"
    );
    drop(observers);
}
