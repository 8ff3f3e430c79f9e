//! The tokio edge's connection: TLS (tokio-rustls) when the bridge has a certificate, the
//! request head within the connection's deadline (hyper's HTTP/1 server, no keep-alive),
//! then a static file or the WebSocket upgrade ([`super::ws`]).

use super::super::Shared;
use super::super::admission::Slot;
use super::super::http::{self, Request};
use super::super::hub::ToHub;
use super::ws;
use http_body_util::Full;
use hyper::body::{Bytes, Incoming};
use hyper::header::{HeaderName, HeaderValue};
use hyper::upgrade::OnUpgrade;
use hyper::{Response, StatusCode};
use hyper_util::rt::{TokioIo, TokioTimer};
use std::io::{Read, Write};
use std::net::{Shutdown, TcpStream as StdStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tokio::io::{AsyncRead, AsyncWrite};
use tokio::net::TcpStream;
use tokio_rustls::TlsAcceptor;

/// Largest request head read (bytes); hyper answers a longer one with 431.
const MAX_HEAD: usize = 16 * 1024;

/// Serves connection `id`, accepted at `accepted`, to its end; `raw` is a handle on the same
/// socket (for the answers written outside hyper, and to cut it).
pub async fn serve(
    id: u64,
    stream: TcpStream,
    raw: StdStream,
    accepted: Instant,
    shared: Arc<Shared>,
    hub: Sender<ToHub>,
    tls: Option<TlsAcceptor>,
) {
    let _ = stream.set_nodelay(true);
    let deadline = tokio::time::Instant::from_std(accepted + shared.deadlines.head);
    match tls {
        None => exchange(id, stream, raw, deadline, shared, hub, true).await,
        Some(acceptor) => {
            let mut first = [0u8; 1];
            match tokio::time::timeout_at(deadline, stream.peek(&mut first)).await {
                Ok(Ok(1)) if first[0] != 0x16 => {
                    return answer_raw(
                        &raw,
                        400,
                        "this bridge speaks HTTPS on this port: open https://… (and wss://… for the WebSocket)",
                    )
                    .await;
                }
                Ok(Ok(1)) => {}
                _ => return,
            }
            if let Ok(Ok(tls)) = tokio::time::timeout_at(deadline, acceptor.accept(stream)).await {
                exchange(id, tls, raw, deadline, shared, hub, false).await;
            }
        }
    }
}

/// One request and its answer; an upgrade then goes on as a WebSocket.
async fn exchange<S>(
    id: u64,
    io: S,
    raw: StdStream,
    deadline: tokio::time::Instant,
    shared: Arc<Shared>,
    hub: Sender<ToHub>,
    plain: bool,
) where
    S: AsyncRead + AsyncWrite + Unpin + Send + 'static,
{
    let got_head = Arc::new(AtomicBool::new(false));
    let upgrade: Arc<Mutex<Option<OnUpgrade>>> = Arc::default();
    let service = {
        let (shared, got_head, upgrade) = (shared.clone(), got_head.clone(), upgrade.clone());
        hyper::service::service_fn(move |req| {
            got_head.store(true, Ordering::SeqCst);
            let answer = answer(&shared, req, &upgrade);
            async move { Ok::<_, std::convert::Infallible>(answer) }
        })
    };
    let conn = hyper::server::conn::http1::Builder::new()
        .keep_alive(false)
        // `Content-Type`, as the thread edge writes them (names are case-insensitive, but
        // people and simple clients read them).
        .title_case_headers(true)
        .max_buf_size(MAX_HEAD)
        .timer(TokioTimer::new())
        .header_read_timeout(None)
        .serve_connection(TokioIo::new(io), service)
        .with_upgrades();
    tokio::pin!(conn);
    let ended = tokio::select! {
        r = &mut conn => Some(r),
        _ = tokio::time::sleep_until(deadline) => None,
    };
    let ended = match ended {
        Some(r) => r,
        None if got_head.load(Ordering::SeqCst) => conn.await,
        None => {
            if plain {
                answer_raw(
                    &raw,
                    408,
                    &format!(
                        "the request head did not come within {:?}",
                        shared.deadlines.head
                    ),
                )
                .await;
            }
            return;
        }
    };
    if ended.is_err() && !got_head.load(Ordering::SeqCst) {
        if plain && shared.door().admission.slot(id) == Some(Slot::Evicted) {
            answer_raw(
                &raw,
                503,
                "the bridge has too many connections that have not sent their request; this one waited longest",
            )
            .await;
        }
        return;
    }
    let pending = upgrade.lock().unwrap_or_else(|e| e.into_inner()).take();
    if let Some(on) = pending
        && let Ok(upgraded) = on.await
    {
        ws::serve(id, upgraded, raw, shared, hub).await;
    }
}

/// The answer to one request: a static file, an error, or the upgrade's 101 (whose
/// continuation is left in `upgrade`).
fn answer(
    shared: &Shared,
    mut req: hyper::Request<Incoming>,
    upgrade: &Mutex<Option<OnUpgrade>>,
) -> Response<Full<Bytes>> {
    let ours = Request {
        method: req.method().as_str().to_string(),
        path: req.uri().path().to_string(),
        headers: req
            .headers()
            .iter()
            .map(|(n, v)| {
                (
                    n.as_str().to_string(),
                    String::from_utf8_lossy(v.as_bytes()).into(),
                )
            })
            .collect(),
    };
    if !ours.is_upgrade() {
        let a = http::static_answer(&shared.options.web_dir, &ours);
        let mut r = Response::new(Full::new(Bytes::from(a.body.into_owned())));
        *r.status_mut() = StatusCode::from_u16(a.status).unwrap_or(StatusCode::OK);
        let h = r.headers_mut();
        h.insert("content-type", HeaderValue::from_static(a.content_type));
        h.insert("cache-control", HeaderValue::from_static("no-cache"));
        h.insert(
            "x-content-type-options",
            HeaderValue::from_static("nosniff"),
        );
        for line in &a.extra {
            if let Some((n, v)) = line.split_once(": ")
                && let (Ok(n), Ok(v)) = (
                    HeaderName::from_bytes(n.as_bytes()),
                    HeaderValue::from_str(v),
                )
            {
                h.insert(n, v);
            }
        }
        return r;
    }
    if ours.path != "/ws" {
        return error(404, "the WebSocket endpoint is /ws");
    }
    if !http::origin_allowed(&ours, &shared.allowed_origins) {
        return error(
            403,
            "this Origin may not open the bridge's WebSocket (see --allow-origin)",
        );
    }
    if let Err((status, text)) = http::upgrade_check(&ours) {
        return error(status, text);
    }
    let key = ours.header("sec-websocket-key").unwrap_or_default();
    let accept = tokio_tungstenite::tungstenite::handshake::derive_accept_key(key.as_bytes());
    *upgrade.lock().unwrap_or_else(|e| e.into_inner()) = Some(hyper::upgrade::on(&mut req));
    let mut r = Response::new(Full::new(Bytes::new()));
    *r.status_mut() = StatusCode::SWITCHING_PROTOCOLS;
    let h = r.headers_mut();
    h.insert("upgrade", HeaderValue::from_static("websocket"));
    h.insert("connection", HeaderValue::from_static("Upgrade"));
    if let Ok(v) = HeaderValue::from_str(&accept) {
        h.insert("sec-websocket-accept", v);
    }
    r
}

/// A short plain-text error.
fn error(status: u16, text: &str) -> Response<Full<Bytes>> {
    let mut r = Response::new(Full::new(Bytes::from(format!("{status}: {text}\n"))));
    *r.status_mut() = StatusCode::from_u16(status).unwrap_or(StatusCode::BAD_REQUEST);
    let h = r.headers_mut();
    h.insert(
        "content-type",
        HeaderValue::from_static("text/plain; charset=utf-8"),
    );
    h.insert("cache-control", HeaderValue::from_static("no-cache"));
    r
}

/// An answer written on the plain socket outside hyper (a 408 at the head's deadline, a
/// 503 to an evicted connection, a 400 to plain HTTP on the TLS port), in one small write,
/// then the end of our side; what the peer still sends is read and dropped (at most half a
/// second), so that closing does not reset the connection under the answer.
async fn answer_raw(raw: &StdStream, status: u16, text: &str) {
    let reason = match status {
        400 => "Bad Request",
        408 => "Request Timeout",
        _ => "Service Unavailable",
    };
    let body = format!("{status}: {text}\n");
    let _ = (&*raw).write_all(
        format!(
            "HTTP/1.1 {status} {reason}\r\nContent-Type: text/plain; charset=utf-8\r\nContent-Length: {}\r\nCache-Control: no-cache\r\nConnection: close\r\n\r\n{body}",
            body.len()
        )
        .as_bytes(),
    );
    let _ = raw.shutdown(Shutdown::Write);
    let until = Instant::now() + std::time::Duration::from_millis(500);
    let mut sink = [0u8; 4096];
    while Instant::now() < until {
        match (&*raw).read(&mut sink) {
            Ok(0) => break,
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                tokio::time::sleep(std::time::Duration::from_millis(20)).await;
            }
            Err(_) => break,
        }
    }
}
