//! `headcal bench --slow N`: the slow-client probe. N connections trickle their request
//! (half an HTTP request head, half a WebSocket hello after the upgrade; under `wss://` a TLS
//! record) one byte every `--slow-interval` seconds, and reopen when the bridge cuts them,
//! as an attacker would. Meanwhile the probe times new clients (an HTTP `GET /` to its
//! status line, a WebSocket connect to the bridge's hello) and a controller's `stop` →
//! `stopped` with busy observers pinging beside it.

use super::bench::{BenchArgs, print_latency, time_requests};
use crate::client::{BridgeClient, ClientError};
use crate::client_stream::Trust;
use anyhow::{Context, bail};
use headcal_core::protocol::{ClientMessage, Role, ServerMessage};
use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tungstenite::protocol::frame::Frame;
use tungstenite::protocol::frame::coding::{Data, OpCode};

/// What the probe measured.
pub struct SlowReport {
    /// Slow connections opened at the start (of `--slow`).
    pub opened: usize,
    /// Seconds from connect to the answer's status line, per new HTTP client.
    pub http: Vec<f64>,
    /// Seconds from connect to the bridge's hello, per new WebSocket client.
    pub ws: Vec<f64>,
    /// The controller's stop → stopped round trips (ms).
    pub stop_ms: Vec<f64>,
    /// Slow connections the bridge cut, and how: (408, 503, a close frame, other).
    pub cut: [u64; 4],
    /// Slow connections open at the end.
    pub open_at_end: usize,
}

/// How a slow connection trickles.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Head,
    Hello,
}

struct Slow {
    sock: TcpStream,
    kind: Kind,
    bytes: Arc<Vec<u8>>,
    pos: usize,
}

/// Runs the probe against the bridge at `args.connect`.
pub fn run(args: &BenchArgs, trust: &Trust) -> anyhow::Result<SlowReport> {
    let url = tungstenite::http::Uri::try_from(args.connect.as_str()).context("--connect")?;
    let tls = url.scheme_str() == Some("wss");
    let host = url.host().context("--connect needs a host")?.to_string();
    let port = url.port_u16().unwrap_or(if tls { 443 } else { 80 });
    let addr = (host.trim_matches(['[', ']']), port)
        .to_socket_addrs()?
        .next()
        .context("the host has no address")?;
    let interval = Duration::from_secs_f64(args.slow_interval);
    let opener = Opener {
        addr,
        port,
        tls,
        head: Arc::new(
            format!("GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUser-Agent: headcal-bench-slow\r\nAccept: */*\r\nX-Padding: {}\r\n\r\n", "a".repeat(200))
                .into_bytes(),
        ),
        hello: Arc::new(masked_text(
            r#"{"type":"hello","version":1,"client":"headcal-bench-slow","role":"observe"}"#,
        )),
        // Under TLS a record header announcing 512 bytes, then padding: the bridge waits
        // for the rest of the ClientHello.
        tls_prefix: Arc::new({
            let mut v = vec![0x16, 0x03, 0x01, 0x02, 0x00];
            v.extend(std::iter::repeat_n(0u8, 512));
            v
        }),
        host: host.clone(),
    };
    let stop = Arc::new(AtomicBool::new(false));
    let cut: Arc<[AtomicU64; 4]> = Arc::new(Default::default());
    let mut slow: Vec<Slow> = (0..args.slow)
        .filter_map(|i| opener.open(if i % 2 == 0 { Kind::Head } else { Kind::Hello }))
        .collect();
    let opened = slow.len();
    let trickler = {
        let (stop, cut, opener) = (stop.clone(), cut.clone(), opener);
        std::thread::spawn(move || {
            let mut next_byte = Instant::now();
            while !stop.load(Ordering::SeqCst) {
                let byte_due = Instant::now() >= next_byte;
                if byte_due {
                    next_byte += interval;
                }
                for s in slow.iter_mut() {
                    if let Some(how) = cut_by_bridge(s, byte_due) {
                        cut[how].fetch_add(1, Ordering::Relaxed);
                        if let Some(fresh) = opener.open(s.kind) {
                            *s = fresh;
                        }
                    }
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            slow.iter_mut()
                .filter_map(|s| cut_by_bridge(s, false).is_none().then_some(()))
                .count()
        })
    };
    // Let the crowd settle in (every slow connection open and trickling).
    std::thread::sleep(Duration::from_secs(1));
    let mut http = Vec::new();
    let mut ws = Vec::new();
    // A new client that is not served counts as served in infinite time.
    for _ in 0..args.slow_probes {
        http.push(time_http(addr, &host, port, tls, trust).unwrap_or(f64::INFINITY));
        let t0 = Instant::now();
        match BridgeClient::connect(&args.connect, Role::Observe, None, trust) {
            Ok(c) => {
                ws.push(t0.elapsed().as_secs_f64());
                c.close();
            }
            Err(_) => ws.push(f64::INFINITY),
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let served = http.iter().chain(&ws).all(|t| t.is_finite());
    let stop_ms = match &args.token {
        Some(token) if served => controller_under_load(args, trust, token)?,
        _ => Vec::new(),
    };
    stop.store(true, Ordering::SeqCst);
    let open_at_end = trickler
        .join()
        .map_err(|_| anyhow::anyhow!("the trickling thread panicked"))?;
    let cut = [0, 1, 2, 3].map(|i| cut[i].load(Ordering::Relaxed));
    Ok(SlowReport {
        opened,
        http,
        ws,
        stop_ms,
        cut,
        open_at_end,
    })
}

/// Opens slow connections of either kind.
struct Opener {
    addr: SocketAddr,
    host: String,
    port: u16,
    tls: bool,
    head: Arc<Vec<u8>>,
    hello: Arc<Vec<u8>>,
    tls_prefix: Arc<Vec<u8>>,
}

impl Opener {
    fn open(&self, kind: Kind) -> Option<Slow> {
        let sock = TcpStream::connect_timeout(&self.addr, Duration::from_secs(2)).ok()?;
        let _ = sock.set_nodelay(true);
        let bytes = match (self.tls, kind) {
            (true, _) => self.tls_prefix.clone(),
            (false, Kind::Head) => self.head.clone(),
            (false, Kind::Hello) => {
                upgrade(&sock, &self.host, self.port).ok()?;
                self.hello.clone()
            }
        };
        sock.set_nonblocking(true).ok()?;
        Some(Slow {
            sock,
            kind,
            bytes,
            pos: 0,
        })
    }
}

/// Writes the next byte when due; whether (and how) the bridge has cut the connection:
/// 0 a 408, 1 a 503, 2 a WebSocket close frame, 3 anything else (a reset, a plain close).
fn cut_by_bridge(s: &mut Slow, write: bool) -> Option<usize> {
    let mut buf = [0u8; 512];
    match s.sock.read(&mut buf) {
        Ok(0) => return Some(3),
        Ok(n) => {
            let text = String::from_utf8_lossy(&buf[..n]);
            return Some(if text.starts_with("HTTP/1.1 408") {
                0
            } else if text.starts_with("HTTP/1.1 503") {
                1
            } else if buf[0] == 0x88 {
                2
            } else {
                3
            });
        }
        Err(e) if e.kind() == ErrorKind::WouldBlock => {}
        Err(_) => return Some(3),
    }
    if write {
        if s.pos >= s.bytes.len() - 1 {
            // Never complete: the last byte is held back.
            return None;
        }
        match s.sock.write(&s.bytes[s.pos..s.pos + 1]) {
            Ok(1) => s.pos += 1,
            Ok(_) => {}
            Err(e) if e.kind() == ErrorKind::WouldBlock => {}
            Err(_) => return Some(3),
        }
    }
    None
}

/// A client's text frame (masked, as RFC 6455 requires of clients).
fn masked_text(text: &str) -> Vec<u8> {
    let mut f = Frame::message(text.to_string(), OpCode::Data(Data::Text), true);
    f.header_mut().mask = Some([0x12, 0x34, 0x56, 0x78]);
    let mut v = Vec::new();
    let _ = f.format(&mut v);
    v
}

/// The WebSocket upgrade, quickly (the slow part comes after).
fn upgrade(mut sock: &TcpStream, host: &str, port: u16) -> std::io::Result<()> {
    sock.set_read_timeout(Some(Duration::from_secs(2)))?;
    write!(
        sock,
        "GET /ws HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n"
    )?;
    let mut head = Vec::new();
    let mut b = [0u8; 1];
    while !head.ends_with(b"\r\n\r\n") {
        sock.read_exact(&mut b)?;
        head.push(b[0]);
    }
    if !head.starts_with(b"HTTP/1.1 101") {
        return Err(std::io::Error::other("upgrade refused"));
    }
    Ok(())
}

/// Seconds from connect to the status line of a `GET /` (through TLS under `wss://`).
fn time_http(
    addr: SocketAddr,
    host: &str,
    port: u16,
    tls: bool,
    trust: &Trust,
) -> anyhow::Result<f64> {
    let t0 = Instant::now();
    let sock = TcpStream::connect_timeout(&addr, Duration::from_secs(5))?;
    sock.set_read_timeout(Some(Duration::from_secs(10)))?;
    let mut stream = if tls {
        crate::client_stream::ClientStream::tls(sock, host, trust.config()?)?
    } else {
        crate::client_stream::ClientStream::Plain(sock)
    };
    write!(
        stream,
        "GET / HTTP/1.1\r\nHost: {host}:{port}\r\nConnection: close\r\n\r\n"
    )?;
    stream.flush()?;
    let mut line = [0u8; 12];
    stream
        .read_exact(&mut line)
        .context("a new HTTP client among the slow ones got no answer")?;
    if !line.starts_with(b"HTTP/1.1 ") {
        bail!("not an HTTP answer: {:?}", String::from_utf8_lossy(&line));
    }
    Ok(t0.elapsed().as_secs_f64())
}

/// The controller's `stop` → `stopped`, with `--busy-observers` observers pinging at half
/// the bridge's rate limit each meanwhile.
fn controller_under_load(args: &BenchArgs, trust: &Trust, token: &str) -> anyhow::Result<Vec<f64>> {
    let done = Arc::new(AtomicBool::new(false));
    let observers: Vec<_> = (0..args.busy_observers)
        .map(|_| {
            let (url, trust, done) = (args.connect.clone(), trust.clone(), done.clone());
            std::thread::spawn(move || -> Result<u64, ClientError> {
                let mut c = BridgeClient::connect(&url, Role::Observe, None, &trust)?;
                let pace = Duration::from_secs_f64(2.0 / c.session.limits.max_messages_per_s);
                let mut pongs = 0;
                while !done.load(Ordering::SeqCst) {
                    let id = c.id();
                    c.send(&ClientMessage::Ping { id })?;
                    c.wait_for(id, Duration::from_secs(5), None, |m| {
                        matches!(m, ServerMessage::Pong { id: d, .. } if *d == id).then_some(())
                    })?;
                    pongs += 1;
                    std::thread::sleep(pace);
                }
                c.close();
                Ok(pongs)
            })
        })
        .collect();
    std::thread::sleep(Duration::from_millis(300));
    let mut ctl = BridgeClient::connect(&args.connect, Role::Control, Some(token), trust)?;
    if ctl.session.role != Role::Control {
        bail!("another client controls the bridge: cannot time `stop`");
    }
    let pace = Duration::from_secs_f64(1.5 / ctl.session.limits.max_messages_per_s.max(1.0));
    let rtts = time_requests(
        &mut ctl,
        args.requests,
        pace,
        |id| ClientMessage::Stop { id },
        |m, id| matches!(m, ServerMessage::Stopped { id: Some(d), .. } if *d == id),
    );
    ctl.close();
    done.store(true, Ordering::SeqCst);
    for o in observers {
        o.join()
            .map_err(|_| anyhow::anyhow!("an observer thread panicked"))?
            .context("a busy observer failed")?;
    }
    Ok(rtts?)
}

/// Prints the probe's figures; whether every new client was served within a second.
pub fn print(args: &BenchArgs, r: &SlowReport) -> bool {
    let worst = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let median = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    let unserved = |v: &[f64]| v.iter().filter(|t| !t.is_finite()).count();
    println!(
        "slow clients: {} connections ({} opened at first) trickling a byte every {:.1} s (half HTTP heads, half hellos), reopened when cut; cut by the bridge: {} with 408, {} with 503, {} with a close frame, {} otherwise; {} open at the end",
        args.slow,
        r.opened,
        args.slow_interval,
        r.cut[0],
        r.cut[1],
        r.cut[2],
        r.cut[3],
        r.open_at_end
    );
    println!(
        "new clients among them: {} HTTP GETs ({} unanswered) answered in p50 {:.2} ms, max {:.2} ms; {} WebSocket hellos ({} unanswered) in p50 {:.2} ms, max {:.2} ms",
        r.http.len(),
        unserved(&r.http),
        median(&r.http) * 1e3,
        worst(&r.http) * 1e3,
        r.ws.len(),
        unserved(&r.ws),
        median(&r.ws) * 1e3,
        worst(&r.ws) * 1e3
    );
    if !r.stop_ms.is_empty() {
        print_latency(
            &format!(
                "stop -> stopped among the slow clients, {} observers pinging",
                args.busy_observers
            ),
            &r.stop_ms,
        );
    }
    worst(&r.http) < 1.0 && worst(&r.ws) < 1.0
}
