//! The bridge's connections at the socket level: WebSocket framing as RFC 6455 has it (read
//! with tungstenite's own frame decoder, not the bridge's), the deadlines and caps that keep
//! slow or idle clients from locking others out.

mod common;

use common::{Bridge, SECS};
use serde_json::{Value, json};
use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};
use tungstenite::protocol::frame::coding::{CloseCode, Control, Data, OpCode};
use tungstenite::protocol::frame::{Frame, FrameSocket};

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
    let bridge = Bridge::start(&["--time-scale", "50"]);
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
    let mut bridge = Bridge::start(&[]);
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
