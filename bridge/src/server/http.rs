//! The HTTP side: reading one request head, serving the console's static files, and the
//! WebSocket upgrade's checks (path, Origin) and answer. Only what a browser loading the
//! console needs: `GET`/`HEAD`, no keep-alive, no ranges.

use super::console::{Console, embedded};
use super::transport::HttpStream;
use std::borrow::Cow;
use std::io::{ErrorKind, Read, Write};
use std::path::{Component, Path, PathBuf};

/// Largest request head read (bytes); a longer one is refused with 431.
const MAX_HEAD: usize = 16 * 1024;

/// One parsed request head.
#[derive(Debug)]
pub struct Request {
    pub method: String,
    /// The path without the query.
    pub path: String,
    /// Header names lower-cased.
    pub headers: Vec<(String, String)>,
    /// Bytes that came after the head (a WebSocket client's first frames, if it did not
    /// wait for the answer).
    pub rest: Vec<u8>,
}

impl Request {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }

    /// Whether this is a WebSocket upgrade request.
    pub fn is_upgrade(&self) -> bool {
        self.header("upgrade")
            .is_some_and(|v| v.eq_ignore_ascii_case("websocket"))
    }
}

/// A request that could not be read; the answer is an HTTP status.
#[derive(Debug)]
pub enum HeadError {
    /// The peer closed (or the connection failed) before a full head: nothing to answer.
    Gone,
    /// The head did not come before the connection's deadline: answer 408.
    TimedOut,
    /// Malformed or too large: answer with this status.
    Bad(u16, &'static str),
}

/// Reads a request head (up to the blank line), within the stream's deadline however the
/// peer trickles it in. Bytes after it are kept in [`Request::rest`].
pub fn read_head(stream: &mut HttpStream) -> Result<Request, HeadError> {
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    loop {
        if buf.len() >= MAX_HEAD {
            return Err(HeadError::Bad(431, "request head too large"));
        }
        let n = match stream.read(&mut chunk) {
            Ok(0) => return Err(HeadError::Gone),
            Err(e) if matches!(e.kind(), ErrorKind::TimedOut | ErrorKind::WouldBlock) => {
                return Err(HeadError::TimedOut);
            }
            Err(_) => return Err(HeadError::Gone),
            Ok(n) => n,
        };
        buf.extend_from_slice(&chunk[..n]);
        let mut headers = [httparse::EMPTY_HEADER; 64];
        let mut req = httparse::Request::new(&mut headers);
        match req.parse(&buf) {
            Ok(httparse::Status::Complete(head_len)) => {
                let path = req.path.unwrap_or("/");
                let path = path.split(['?', '#']).next().unwrap_or("/").to_string();
                return Ok(Request {
                    method: req.method.unwrap_or("").to_string(),
                    path,
                    headers: req
                        .headers
                        .iter()
                        .map(|h| {
                            (
                                h.name.to_ascii_lowercase(),
                                String::from_utf8_lossy(h.value).trim().to_string(),
                            )
                        })
                        .collect(),
                    rest: buf[head_len..].to_vec(),
                });
            }
            Ok(httparse::Status::Partial) => continue,
            Err(_) => return Err(HeadError::Bad(400, "malformed request")),
        }
    }
}

/// Writes a complete response and closes the exchange.
pub fn respond(
    stream: &mut HttpStream,
    status: u16,
    content_type: &str,
    body: &[u8],
    head_only: bool,
) {
    respond_with(stream, status, content_type, &[], body, head_only);
}

/// [`respond`] with extra header lines (`Name: value`, no line ends).
fn respond_with(
    stream: &mut HttpStream,
    status: u16,
    content_type: &str,
    extra: &[String],
    body: &[u8],
    head_only: bool,
) {
    let reason = match status {
        200 => "OK",
        304 => "Not Modified",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        426 => "Upgrade Required",
        431 => "Request Header Fields Too Large",
        503 => "Service Unavailable",
        _ => "Error",
    };
    let mut extra_lines = String::new();
    for line in extra {
        extra_lines.push_str(line);
        extra_lines.push_str("\r\n");
    }
    // A 304 has no body, and its length would have to be the 200's: none is sent.
    let length = if status == 304 {
        String::new()
    } else {
        format!("Content-Length: {}\r\n", body.len())
    };
    let head = format!(
        "HTTP/1.1 {status} {reason}\r\nContent-Type: {content_type}\r\n{length}Cache-Control: no-cache\r\nX-Content-Type-Options: nosniff\r\n{extra_lines}Connection: close\r\n\r\n"
    );
    let _ = stream.write_all(head.as_bytes());
    if !head_only {
        let _ = stream.write_all(body);
    }
    let _ = stream.flush();
}

/// Closes after an error answer without losing it: closing a socket with unread input sends
/// a reset, which can make the peer drop the answer unread. So: end our side, then read and
/// discard what the peer still sends (at most 1 MiB or half a second).
pub fn drain_and_close(stream: &mut HttpStream) {
    stream.shutdown_write();
    stream.set_deadline(std::time::Instant::now() + std::time::Duration::from_millis(500));
    let mut sink = [0u8; 8192];
    let mut total = 0;
    while total < (1 << 20) {
        match stream.read(&mut sink) {
            Ok(0) | Err(_) => break,
            Ok(n) => total += n,
        }
    }
}

/// Answers with a short plain-text error.
pub fn respond_error(stream: &mut HttpStream, status: u16, text: &str) {
    respond(
        stream,
        status,
        "text/plain; charset=utf-8",
        format!("{status}: {text}\n").as_bytes(),
        false,
    );
}

/// The MIME type for a file name. `application/wasm` matters: browsers refuse to stream-
/// compile a module served as anything else.
pub fn mime_type(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()).unwrap_or("") {
        "html" | "htm" => "text/html; charset=utf-8",
        "js" | "mjs" => "text/javascript; charset=utf-8",
        "wasm" => "application/wasm",
        "css" => "text/css; charset=utf-8",
        "json" | "map" => "application/json",
        "svg" => "image/svg+xml",
        "png" => "image/png",
        "jpg" | "jpeg" => "image/jpeg",
        "ico" => "image/x-icon",
        "txt" | "md" => "text/plain; charset=utf-8",
        "ts" => "text/plain; charset=utf-8",
        _ => "application/octet-stream",
    }
}

/// The path under the console's root (`index.html`, `web/pkg/…`, `assets/…`, with `/`)
/// that a URL path names, or `None`. Only the console's own files are reachable: `/` and
/// `/index.html`, and what lies under `web/pkg/` (also as `/pkg/`) and `assets/`. With
/// `--web DIR` the root usually is the repository, so nothing else of it (the sources,
/// `.git`, the recordings under `data/`) is ever served.
pub fn static_rel(url_path: &str) -> Option<String> {
    let decoded = percent_decode(url_path)?;
    let rel = decoded.trim_start_matches('/');
    let rel = if rel.is_empty() { "index.html" } else { rel };
    let rel = match rel.strip_prefix("pkg/") {
        Some(rest) => format!("web/pkg/{rest}"),
        None => rel.to_string(),
    };
    let allowed = rel == "index.html" || rel.starts_with("web/pkg/") || rel.starts_with("assets/");
    if !allowed {
        return None;
    }
    if Path::new(&rel)
        .components()
        .any(|c| !matches!(c, Component::Normal(_)))
    {
        return None;
    }
    Some(rel)
}

/// Decodes `%XX` escapes; `None` for invalid ones or a NUL.
fn percent_decode(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = s.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    if out.contains(&0) {
        return None;
    }
    String::from_utf8(out).ok()
}

/// One file found for a request: the bytes to send and how.
struct Found {
    /// The plain file's name (its type comes from it).
    name: String,
    body: Cow<'static, [u8]>,
    tag: Cow<'static, str>,
    /// `Some(decoded length)` when `body` is the gzip form.
    gzip: Option<u64>,
}

/// The answer to one static-file request, before it is written.
pub struct Answer {
    pub status: u16,
    pub content_type: &'static str,
    /// Extra header lines (`Name: value`).
    pub extra: Vec<String>,
    pub body: Cow<'static, [u8]>,
    /// A `HEAD` or a 304: the head only.
    pub head_only: bool,
}

impl Answer {
    fn error(status: u16, text: &str) -> Answer {
        Answer {
            status,
            content_type: "text/plain; charset=utf-8",
            extra: Vec::new(),
            body: Cow::Owned(format!("{status}: {text}\n").into_bytes()),
            head_only: false,
        }
    }
}

/// Serves one static-file request from the console's files (embedded or `--web DIR`).
pub fn serve_static(stream: &mut HttpStream, console: &Console, req: &Request) {
    let a = static_answer(console, req);
    respond_with(
        stream,
        a.status,
        a.content_type,
        &a.extra,
        &a.body,
        a.head_only,
    );
}

/// What a static-file request is answered (either edge writes it).
pub fn static_answer(console: &Console, req: &Request) -> Answer {
    let head_only = req.method == "HEAD";
    if req.method != "GET" && !head_only {
        return Answer::error(405, "only GET and HEAD are served");
    }
    if req.path == "/ws" {
        return Answer::error(426, "/ws is the WebSocket endpoint");
    }
    let found = static_rel(&req.path).and_then(|rel| match console {
        Console::Embedded => find_embedded(&rel, req),
        Console::Dir(root) => find_in_dir(root, &rel, req),
        Console::Missing => None,
    });
    let Some(found) = found else {
        let from = match console {
            Console::Embedded => "embedded in this binary".to_string(),
            Console::Dir(root) => format!(
                "from {}; build the console with scripts/build-web.sh",
                root.display()
            ),
            Console::Missing => super::console::HOW_TO_GET.to_string(),
        };
        return Answer::error(
            404,
            &format!(
                "{} not found (the console serves /, /index.html, /web/pkg/…, /pkg/… and /assets/…; {from})",
                req.path
            ),
        );
    };
    let content_type = mime_type(Path::new(&found.name));
    // The browser revalidates (no-cache) and an unchanged file costs a 304 and no body.
    let tag = found.tag;
    let mut extra = vec![format!("ETag: {tag}"), "Vary: Accept-Encoding".to_string()];
    if let Some(decoded) = found.gzip {
        extra.push("Content-Encoding: gzip".into());
        // The decoded size, for the page's progress bar (Content-Length is the gzip's).
        extra.push(format!("X-Decoded-Length: {decoded}"));
    }
    if req
        .header("if-none-match")
        .is_some_and(|v| v.split(',').any(|t| t.trim() == tag))
    {
        return Answer {
            status: 304,
            content_type,
            extra,
            body: Cow::Borrowed(&[]),
            head_only: true,
        };
    }
    Answer {
        status: 200,
        content_type,
        extra,
        body: found.body,
        head_only,
    }
}

/// The embedded file at `rel`, compressed when it has a gzip form the browser takes.
fn find_embedded(rel: &str, req: &Request) -> Option<Found> {
    let file = embedded(rel)?;
    let gz = file.gz.filter(|_| accepts_gzip(req));
    Some(Found {
        name: rel.to_string(),
        body: Cow::Borrowed(gz.unwrap_or(file.bytes)),
        tag: Cow::Borrowed(file.etag(gz.is_some())),
        gzip: gz.map(|_| file.bytes.len() as u64),
    })
}

/// The file at `rel` under `root`, or its precompressed sibling (`x.wasm.gz`,
/// scripts/build-web.sh) when the browser takes gzip and the sibling is not older.
fn find_in_dir(root: &Path, rel: &str, req: &Request) -> Option<Found> {
    let path = root.join(rel);
    let meta = std::fs::metadata(&path).ok()?;
    let gz = PathBuf::from(format!("{}.gz", path.display()));
    let fresh_gz = accepts_gzip(req)
        && std::fs::metadata(&gz)
            .and_then(|g| Ok(g.modified()? >= meta.modified()?))
            .unwrap_or(false);
    let body = std::fs::read(if fresh_gz { &gz } else { &path }).ok()?;
    Some(Found {
        name: rel.to_string(),
        tag: Cow::Owned(etag(&body)),
        body: Cow::Owned(body),
        gzip: fresh_gz.then_some(meta.len()),
    })
}

/// Whether the request's Accept-Encoding takes gzip (and does not refuse it with `q=0`).
fn accepts_gzip(req: &Request) -> bool {
    req.header("accept-encoding").is_some_and(|v| {
        v.split(',').any(|e| {
            let mut parts = e.split(';').map(str::trim);
            let name = parts.next().unwrap_or("");
            let q0 = parts.any(|p| p.replace(' ', "") == "q=0");
            name.eq_ignore_ascii_case("gzip") && !q0
        })
    })
}

/// A strong ETag from the bytes served (64-bit FNV-1a, quoted).
pub fn etag(body: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in body {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("\"{h:016x}-{}\"", body.len())
}

/// Whether the upgrade's Origin is acceptable: absent (not a browser), or one of ours.
pub fn origin_allowed(req: &Request, allowed: &[String]) -> bool {
    match req.header("origin") {
        None => true,
        Some(o) => {
            let o = o.trim_end_matches('/');
            allowed.iter().any(|a| a.eq_ignore_ascii_case(o))
        }
    }
}

/// The 101 answer to a valid upgrade request, or the status to refuse it with.
pub fn upgrade_response(req: &Request) -> Result<String, (u16, &'static str)> {
    if req.method != "GET" {
        return Err((405, "the WebSocket handshake is a GET"));
    }
    if req.header("sec-websocket-version") != Some("13") {
        return Err((400, "Sec-WebSocket-Version 13 is required"));
    }
    let Some(key) = req.header("sec-websocket-key") else {
        return Err((400, "Sec-WebSocket-Key is missing"));
    };
    let accept = tungstenite::handshake::derive_accept_key(key.as_bytes());
    Ok(format!(
        "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Accept: {accept}\r\n\r\n"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_console_files_are_reachable() {
        assert_eq!(static_rel("/").as_deref(), Some("index.html"));
        assert_eq!(
            static_rel("/pkg/headcal_web_bg.wasm").as_deref(),
            Some("web/pkg/headcal_web_bg.wasm")
        );
        assert_eq!(
            static_rel("/web/pkg/snippets/a%20b.js").as_deref(),
            Some("web/pkg/snippets/a b.js")
        );
        assert_eq!(static_rel("/web/pkg/../../Cargo.toml"), None);
        assert_eq!(static_rel("/web/pkg/%2e%2e/x"), None);
        assert_eq!(static_rel("/Cargo.toml"), None);
        assert_eq!(static_rel("/.git/config"), None);
        assert_eq!(static_rel("/data/session.jsonl"), None);
        assert_eq!(static_rel("/web/pkg/%00"), None);
        assert_eq!(mime_type(Path::new("a.wasm")), "application/wasm");
    }

    fn request(headers: &[(&str, &str)]) -> Request {
        Request {
            method: "GET".into(),
            path: "/".into(),
            headers: headers
                .iter()
                .map(|(n, v)| (n.to_string(), v.to_string()))
                .collect(),
            rest: Vec::new(),
        }
    }

    #[test]
    fn gzip_is_taken_unless_refused() {
        assert!(accepts_gzip(&request(&[(
            "accept-encoding",
            "gzip, deflate, br, zstd"
        )])));
        assert!(!accepts_gzip(&request(&[(
            "accept-encoding",
            "gzip;q=0, br"
        )])));
        assert!(!accepts_gzip(&request(&[("accept-encoding", "identity")])));
        assert!(!accepts_gzip(&request(&[])));
        assert_ne!(etag(b"a"), etag(b"b"));
        assert_eq!(etag(b""), "\"cbf29ce484222325-0\"");
    }
}
