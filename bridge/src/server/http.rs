//! The HTTP rules, with no I/O (hyper reads and writes, [`super::edge`]): the console's
//! static files, and the WebSocket upgrade's checks (Origin, version, key). Only what a
//! browser loading the console needs: `GET`/`HEAD`, no keep-alive, no ranges.

use super::console::{Console, embedded};
use std::borrow::Cow;
use std::path::{Component, Path, PathBuf};

/// One parsed request head.
#[derive(Debug)]
pub struct Request {
    pub method: String,
    /// The path without the query.
    pub path: String,
    /// Header names lower-cased.
    pub headers: Vec<(String, String)>,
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
    /// The body (hyper sends none for a `HEAD`).
    pub body: Cow<'static, [u8]>,
}

impl Answer {
    fn error(status: u16, text: &str) -> Answer {
        Answer {
            status,
            content_type: "text/plain; charset=utf-8",
            extra: Vec::new(),
            body: Cow::Owned(format!("{status}: {text}\n").into_bytes()),
        }
    }
}

/// What a static-file request is answered.
pub fn static_answer(console: &Console, req: &Request) -> Answer {
    if req.method != "GET" && req.method != "HEAD" {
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
        };
    }
    Answer {
        status: 200,
        content_type,
        extra,
        body: found.body,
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

/// Whether an upgrade request is a valid WebSocket handshake, or the status to refuse it
/// with.
pub fn upgrade_check(req: &Request) -> Result<(), (u16, &'static str)> {
    if req.method != "GET" {
        return Err((405, "the WebSocket handshake is a GET"));
    }
    if req.header("sec-websocket-version") != Some("13") {
        return Err((400, "Sec-WebSocket-Version 13 is required"));
    }
    if req.header("sec-websocket-key").is_none() {
        return Err((400, "Sec-WebSocket-Key is missing"));
    }
    Ok(())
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
