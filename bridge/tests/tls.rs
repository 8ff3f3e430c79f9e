//! `headcal serve --tls-cert --tls-key`: HTTPS and `wss://` on one port, with a certificate
//! this test makes (rcgen), talked to by a real TLS client (rustls under tungstenite) and by
//! headcal's own command-line client.

use headcal_testkit::serve::{Bridge, SECS, temp_dir};
use rustls::pki_types::CertificateDer;
use rustls::pki_types::pem::PemObject;
use rustls::{ClientConfig, ClientConnection, RootCertStore, StreamOwned};
use serde_json::{Value, json};
use std::io::{ErrorKind, Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::Command;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

const BIN: &str = env!("CARGO_BIN_EXE_headcal");

/// A self-signed certificate for 127.0.0.1 and localhost, written as PEM files.
struct Cert {
    cert: PathBuf,
    key: PathBuf,
    der: CertificateDer<'static>,
}

fn make_cert() -> Cert {
    let dir = temp_dir("tls");
    let made =
        rcgen::generate_simple_self_signed(vec!["127.0.0.1".to_string(), "localhost".to_string()])
            .expect("rcgen makes a certificate");
    let (cert, key) = (dir.join("cert.pem"), dir.join("key.pem"));
    std::fs::write(&cert, made.cert.pem()).unwrap();
    std::fs::write(&key, made.signing_key.serialize_pem()).unwrap();
    let der = CertificateDer::from_pem_file(&cert).unwrap();
    Cert { cert, key, der }
}

fn tls_bridge(cert: &Cert, extra: &[&str]) -> Bridge {
    let mut args = vec![
        "--tls-cert",
        cert.cert.to_str().unwrap(),
        "--tls-key",
        cert.key.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    Bridge::start(BIN, &args)
}

#[allow(deprecated)]
fn client_config(trusted: &CertificateDer<'static>) -> Arc<ClientConfig> {
    let mut roots = RootCertStore::empty();
    roots.add(trusted.clone()).unwrap();
    Arc::new(
        ClientConfig::builder_with_provider(Arc::new(rustls::crypto::ring::default_provider()))
            .with_safe_default_protocol_versions()
            .unwrap()
            .with_root_certificates(roots)
            .with_no_client_auth(),
    )
}

type TlsStream = StreamOwned<ClientConnection, TcpStream>;

fn tls_connect(addr: &str, trusted: &CertificateDer<'static>) -> TlsStream {
    let sock = TcpStream::connect(addr).unwrap();
    sock.set_read_timeout(Some(SECS(10))).unwrap();
    let conn =
        ClientConnection::new(client_config(trusted), "127.0.0.1".try_into().unwrap()).unwrap();
    StreamOwned::new(conn, sock)
}

/// One JSON message from the socket (skipping others until `pred`), within 10 s.
fn expect(ws: &mut WebSocket<TlsStream>, what: &str, pred: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + SECS(10);
    while Instant::now() < deadline {
        match ws.read() {
            Ok(Message::Text(t)) => {
                let v: Value = serde_json::from_str(&t).unwrap();
                if pred(&v) {
                    return v;
                }
            }
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(e) => panic!("waiting for {what}: {e}"),
        }
    }
    panic!("no {what} in 10 s");
}

#[test]
fn a_tls_client_says_hello_pings_and_moves_over_wss() {
    let cert = make_cert();
    let bridge = tls_bridge(&cert, &["--time-scale", "20"]);
    let open = bridge.lines.lock().unwrap().join("\n");
    assert!(open.contains("open https://"), "{open}");
    let url = format!("wss://{}/ws", bridge.addr);
    let stream = tls_connect(&bridge.addr, &cert.der);
    let (mut ws, answer) = tungstenite::client(url.into_client_request().unwrap(), stream)
        .expect("the WebSocket upgrade over TLS");
    assert_eq!(answer.status(), 101);
    let send = |ws: &mut WebSocket<TlsStream>, v: Value| ws.send(Message::text(v.to_string()));
    send(
        &mut ws,
        json!({"type":"hello","version":1,"client":"tls-test","role":"control","token":bridge.token}),
    )
    .unwrap();
    let hello = expect(&mut ws, "hello", |v| v["type"] == "hello");
    assert_eq!(hello["role"], "control", "{hello}");
    send(&mut ws, json!({"type":"ping","id":7})).unwrap();
    let pong = expect(&mut ws, "pong", |v| v["type"] == "pong");
    assert_eq!(pong["id"], 7);
    send(
        &mut ws,
        json!({"type":"move","id":8,"target":{"tilt":0.1,"swing":-0.05,"pan":0.2}}),
    )
    .unwrap();
    let done = expect(&mut ws, "move_done", |v| {
        v["type"] == "move_done" || (v["type"] == "error" && v["id"] == 8)
    });
    assert_eq!(done["type"], "move_done", "{done}");
    assert_eq!(done["reached"], true, "{done}");
    ws.close(None).unwrap();
}

#[test]
fn https_serves_the_page_and_plain_http_on_the_tls_port_is_refused_clearly() {
    let cert = make_cert();
    let bridge = tls_bridge(&cert, &[]);
    // HTTPS: an answer from the static side (404 here: no console is built under the test's
    // folder), with the bridge's text.
    let mut s = tls_connect(&bridge.addr, &cert.der);
    write!(
        s,
        "GET /index.html HTTP/1.1\r\nHost: {}\r\n\r\n",
        bridge.addr
    )
    .unwrap();
    let mut answer = Vec::new();
    let _ = s.read_to_end(&mut answer);
    let answer = String::from_utf8_lossy(&answer);
    assert!(answer.starts_with("HTTP/1.1 "), "{answer}");
    assert!(answer.contains("Content-Length"), "{answer}");
    // Plain HTTP to the TLS port: a plain-text 400 that says what to use.
    let mut p = TcpStream::connect(&bridge.addr).unwrap();
    p.set_read_timeout(Some(SECS(5))).unwrap();
    write!(p, "GET / HTTP/1.1\r\nHost: {}\r\n\r\n", bridge.addr).unwrap();
    let mut plain = Vec::new();
    let _ = p.read_to_end(&mut plain);
    let plain = String::from_utf8_lossy(&plain);
    assert!(plain.starts_with("HTTP/1.1 400"), "{plain}");
    assert!(plain.contains("speaks HTTPS"), "{plain}");
    // A ws:// client gets the same refusal as its handshake's answer.
    let ws = tungstenite::client(
        format!("ws://{}/ws", bridge.addr)
            .into_client_request()
            .unwrap(),
        TcpStream::connect(&bridge.addr).unwrap(),
    );
    match ws {
        Err(tungstenite::HandshakeError::Failure(tungstenite::Error::Http(r))) => {
            assert_eq!(r.status(), 400)
        }
        Err(e) => panic!("unexpected failure: {e}"),
        Ok(_) => panic!("a plain WebSocket upgrade succeeded on the TLS port"),
    }
}

/// Writes half a request head through TLS (the handshake done), then reads what the
/// bridge answers until it closes: the answer's text and how long after the connect.
fn half_head_over_tls(addr: &str, trusted: &CertificateDer<'static>) -> (String, Duration) {
    let t0 = Instant::now();
    let mut s = tls_connect(addr, trusted);
    write!(s, "GET /index.html HTTP/1.1\r\nHost: {addr}\r\n").unwrap();
    s.flush().unwrap();
    let mut got = Vec::new();
    let _ = s.read_to_end(&mut got);
    (String::from_utf8_lossy(&got).into_owned(), t0.elapsed())
}

/// A TLS client whose request head is late gets the 408 through TLS, as a plain client does
/// (the thread edge wrote it; the first tokio edge closed the connection without a word),
/// and a TLS client evicted by a newcomer gets its 503 likewise.
#[test]
fn a_late_or_evicted_tls_request_head_is_answered_through_tls() {
    let cert = make_cert();
    let bridge = tls_bridge(&cert, &["--handshake-timeout", "0.6"]);
    let (text, took) = half_head_over_tls(&bridge.addr, &cert.der);
    assert!(
        text.starts_with("HTTP/1.1 408 Request Timeout\r\n"),
        "{text:?}"
    );
    assert!(text.contains("did not come within 600ms"), "{text:?}");
    assert!(
        took >= Duration::from_millis(500) && took < SECS(3),
        "{took:?}"
    );
    // One waiting place: the second TLS client takes the first's, which is told why.
    let bridge = tls_bridge(&cert, &["--max-waiting", "1"]);
    let first = {
        let (addr, der) = (bridge.addr.clone(), cert.der.clone());
        std::thread::spawn(move || half_head_over_tls(&addr, &der))
    };
    std::thread::sleep(Duration::from_millis(500));
    let mut second = tls_connect(&bridge.addr, &cert.der);
    write!(
        second,
        "GET /index.html HTTP/1.1\r\nHost: {}\r\n\r\n",
        bridge.addr
    )
    .unwrap();
    let mut answer = Vec::new();
    let _ = second.read_to_end(&mut answer);
    assert!(answer.starts_with(b"HTTP/1.1 "), "the newcomer is served");
    let (text, took) = first.join().unwrap();
    assert!(text.starts_with("HTTP/1.1 503"), "{text:?}");
    assert!(text.contains("waited longest"), "{text:?}");
    assert!(took < SECS(3), "{took:?}");
}

#[test]
fn the_command_line_client_trusts_tls_ca_and_refuses_an_unknown_certificate() {
    let cert = make_cert();
    let bridge = tls_bridge(&cert, &["--time-scale", "20", "--sim-seed", "3"]);
    let url = format!("wss://{}/ws", bridge.addr);
    // Without --tls-ca the self-signed certificate is not trusted: a clear failure.
    let out = Command::new(BIN)
        .args(["calibrate", "--connect", &url, "--token", &bridge.token])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("certificate") || stderr.contains("TLS"),
        "{stderr}"
    );
    // With it, a whole calibration over wss://.
    let out = Command::new(BIN)
        .args(["calibrate", "--connect", &url, "--token", &bridge.token])
        .args(["--tls-ca", cert.cert.to_str().unwrap()])
        .args(["--method", "designed", "--samples", "10", "--json"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        matches!(out.status.code(), Some(0 | 3)),
        "calibrate over wss failed: {stderr}"
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("a JSON report");
    assert!(v["report"]["offsets"]["tilt"].is_number(), "{v}");
    // The bench over wss:// too (its latency figures include TLS), on a bridge at real
    // time (at 20 times, the IMU streams 2 kHz: more than a loaded test machine delivers).
    let bridge = tls_bridge(&cert, &[]);
    let url = format!("wss://{}/ws", bridge.addr);
    let out = Command::new(BIN)
        .args(["bench", "--connect", &url, "--token", &bridge.token])
        .args(["--tls-ca", cert.cert.to_str().unwrap()])
        .args(["--requests", "50", "--clients", "2", "--seconds", "1"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(stdout.contains("ping -> pong: 50 requests"), "{stdout}");
}

#[test]
fn a_bad_certificate_file_stops_serve_with_a_clear_error() {
    let cert = make_cert();
    let dir = temp_dir("badtls");
    let empty = dir.join("empty.pem");
    std::fs::write(&empty, "not a certificate\n").unwrap();
    let out = Command::new(BIN)
        .args(["serve", "--listen", "127.0.0.1:0", "--no-record"])
        .arg("--tls-cert")
        .arg(&empty)
        .arg("--tls-key")
        .arg(&cert.key)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("certificate chain"), "{stderr}");
    assert!(stderr.contains("empty.pem"), "{stderr}");
    let out = Command::new(BIN)
        .args(["serve", "--listen", "127.0.0.1:0", "--no-record"])
        .arg("--tls-cert")
        .arg(&cert.cert)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "--tls-cert needs --tls-key");
}

/// Waits up to 5 s for a stderr line of `bridge` containing `what`.
fn stderr_says(bridge: &Bridge, what: &str) -> bool {
    let deadline = Instant::now() + SECS(5);
    while Instant::now() < deadline {
        if bridge
            .errors
            .lock()
            .unwrap()
            .iter()
            .any(|l| l.contains(what))
        {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    false
}

#[test]
fn listening_beyond_loopback_without_tls_warns_that_the_token_travels_in_clear() {
    const WARNING: &str = "the control token travels in clear";
    let open = Bridge::start_on(BIN, "0.0.0.0:0", &[]);
    assert!(
        stderr_says(&open, WARNING),
        "no warning on 0.0.0.0 without TLS; stderr: {:?}",
        open.errors.lock().unwrap()
    );
    let cert = make_cert();
    let with_tls = Bridge::start_on(
        BIN,
        "0.0.0.0:0",
        &[
            "--tls-cert",
            cert.cert.to_str().unwrap(),
            "--tls-key",
            cert.key.to_str().unwrap(),
        ],
    );
    let loopback = Bridge::start(BIN, &[]);
    // Both have printed their banner (Bridge::start waited for it): give stderr a moment.
    std::thread::sleep(std::time::Duration::from_millis(300));
    for (what, b) in [("with TLS", &with_tls), ("on loopback", &loopback)] {
        let errors = b.errors.lock().unwrap();
        assert!(
            !errors.iter().any(|l| l.contains(WARNING)),
            "a warning {what}: {errors:?}"
        );
    }
}
