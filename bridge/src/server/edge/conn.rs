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
use std::net::TcpStream as StdStream;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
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
        None => exchange(id, stream, raw, deadline, shared, hub).await,
        Some(acceptor) => {
            let mut first = [0u8; 1];
            match tokio::time::timeout_at(deadline, stream.peek(&mut first)).await {
                Ok(Ok(1)) if first[0] != 0x16 => {
                    return answer_on(
                        stream,
                        400,
                        "this bridge speaks HTTPS on this port: open https://… (and wss://… for the WebSocket)",
                    )
                    .await;
                }
                Ok(Ok(1)) => {}
                _ => return,
            }
            if let Ok(Ok(tls)) = tokio::time::timeout_at(deadline, acceptor.accept(stream)).await {
                exchange(id, tls, raw, deadline, shared, hub).await;
            }
        }
    }
}

/// One request and its answer; an upgrade then goes on as a WebSocket. A head that does not
/// come by `deadline` is answered 408, and one evicted by a newcomer 503, on the connection
/// itself: through TLS when the client speaks TLS (hyper hands the stream back for it).
async fn exchange<S>(
    id: u64,
    io: S,
    raw: StdStream,
    deadline: tokio::time::Instant,
    shared: Arc<Shared>,
    hub: Sender<ToHub>,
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
    let mut conn = hyper::server::conn::http1::Builder::new()
        .keep_alive(false)
        // `Content-Type`, as the thread edge writes them (names are case-insensitive, but
        // people and simple clients read them).
        .title_case_headers(true)
        .max_buf_size(MAX_HEAD)
        .timer(TokioTimer::new())
        .header_read_timeout(None)
        .serve_connection(TokioIo::new(io), service)
        .with_upgrades();
    let ended = tokio::select! {
        r = &mut conn => Some(r),
        _ = tokio::time::sleep_until(deadline) => None,
    };
    let ended = match ended {
        Some(r) => r,
        None if got_head.load(Ordering::SeqCst) => (&mut conn).await,
        None => {
            // No head yet: hyper has written nothing, so the stream is ours to answer on.
            if let Some(parts) = conn.into_parts() {
                let text = format!(
                    "the request head did not come within {:?}",
                    shared.deadlines.head
                );
                answer_on(parts.io.into_inner(), 408, &text).await;
            }
            return;
        }
    };
    if ended.is_err() && !got_head.load(Ordering::SeqCst) {
        if shared.door().admission.slot(id) == Some(Slot::Evicted)
            && let Some(parts) = conn.into_parts()
        {
            answer_on(
                parts.io.into_inner(),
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

/// An answer written outside hyper (a 408 at the head's deadline, a 503 to an evicted
/// connection, a 400 to plain HTTP on the TLS port) on `io`, the connection's stream (TLS
/// when it speaks TLS), then the end of our side (TLS's close_notify, then the TCP FIN); what
/// the peer still sends is read and dropped (at most half a second), so that closing does
/// not reset the connection under the answer.
async fn answer_on<S: AsyncRead + AsyncWrite + Unpin>(mut io: S, status: u16, text: &str) {
    let reason = match status {
        400 => "Bad Request",
        408 => "Request Timeout",
        _ => "Service Unavailable",
    };
    let body = format!("{status}: {text}\n");
    let answer = format!(
        "HTTP/1.1 {status} {reason}\r\nContent-Type: text/plain; charset=utf-8\r\nContent-Length: {}\r\nCache-Control: no-cache\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    let linger = std::time::Duration::from_millis(500);
    let written = tokio::time::timeout(linger, async {
        io.write_all(answer.as_bytes()).await?;
        io.shutdown().await
    })
    .await;
    if !matches!(written, Ok(Ok(()))) {
        return;
    }
    let until = tokio::time::Instant::now() + linger;
    let mut sink = [0u8; 4096];
    while let Ok(Ok(n)) = tokio::time::timeout_at(until, io.read(&mut sink)).await {
        if n == 0 {
            break;
        }
    }
}
