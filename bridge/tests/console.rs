//! The console built into `headcal` (bridge/build.rs embeds web/pkg at compile time):
//! served without `--web`, from whatever folder the bridge runs in, with the same bytes as
//! web/pkg, the .wasm gzipped with an ETag; a build without it says how to get it.

use headcal_testkit::serve::Bridge;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::Path;

const BIN: &str = env!("CARGO_BIN_EXE_headcal");

/// A GET with extra header lines (each ending in `\r\n`): (status, head, body).
fn get(addr: &str, path: &str, headers: &str) -> (u16, String, Vec<u8>) {
    let mut s = TcpStream::connect(addr).unwrap();
    write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\n{headers}\r\n").unwrap();
    let mut buf = Vec::new();
    s.read_to_end(&mut buf).unwrap();
    let split = buf.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let head = String::from_utf8_lossy(&buf[..split]).to_string();
    (
        head[9..12].parse().unwrap(),
        head,
        buf[split + 4..].to_vec(),
    )
}

fn etag(head: &str) -> String {
    head.lines()
        // Header names are case-insensitive (the tokio edge writes `Etag`).
        .find_map(|l| {
            l.get(..6)
                .filter(|n| n.eq_ignore_ascii_case("etag: "))
                .map(|_| &l[6..])
        })
        .expect("an ETag")
        .to_string()
}

#[test]
fn the_console_comes_from_the_binary_or_says_how_to_get_it() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let wasm = repo.join("web/pkg/headcal_web_bg.wasm");
    let bridge = Bridge::start(BIN, &[]);
    let console = bridge
        .lines
        .lock()
        .unwrap()
        .iter()
        .find_map(|l| l.strip_prefix("headcal: console: ").map(str::to_string))
        .expect("the banner says where the console comes from");
    let embedded = console.starts_with("embedded");
    let wanted = std::env::var("HEADCAL_EMBED_CONSOLE").as_deref() != Ok("0");
    assert_eq!(
        embedded,
        wanted && wasm.is_file(),
        "web/pkg built: {}; banner: {console}",
        wasm.is_file()
    );
    if !embedded {
        assert!(console.contains("scripts/build-web.sh"), "{console}");
        let (status, _, body) = get(&bridge.addr, "/", "");
        assert_eq!(status, 404);
        let body = String::from_utf8_lossy(&body);
        assert!(body.contains("built without the console"), "{body}");
        assert!(body.contains("--web DIR"), "{body}");
        return;
    }
    let (status, head, body) = get(&bridge.addr, "/", "");
    assert_eq!(status, 200);
    assert!(head.contains("Content-Type: text/html"), "{head}");
    assert_eq!(body, std::fs::read(repo.join("index.html")).unwrap());
    let (status, head, body) = get(&bridge.addr, "/pkg/headcal_web_bg.wasm", "");
    assert_eq!(status, 200);
    assert!(head.contains("Content-Type: application/wasm"), "{head}");
    assert!(!head.contains("Content-Encoding"), "{head}");
    assert!(
        body == std::fs::read(&wasm).unwrap(),
        "the .wasm is web/pkg's"
    );
    let gzip = "Accept-Encoding: gzip, deflate, br\r\n";
    let (status, head, body) = get(&bridge.addr, "/web/pkg/headcal_web_bg.wasm", gzip);
    assert_eq!(status, 200);
    assert!(head.contains("Content-Encoding: gzip"), "{head}");
    assert!(
        head.contains(&format!(
            "X-Decoded-Length: {}",
            wasm.metadata().unwrap().len()
        )),
        "{head}"
    );
    let gz = std::fs::read(format!("{}.gz", wasm.display())).unwrap();
    assert!(body == gz, "the gzip is web/pkg's");
    let tag = etag(&head);
    let (status, _, body) = get(
        &bridge.addr,
        "/web/pkg/headcal_web_bg.wasm",
        &format!("{gzip}If-None-Match: {tag}\r\n"),
    );
    assert_eq!(status, 304, "an unchanged module costs no body");
    assert!(body.is_empty());
    let (status, _, body) = get(&bridge.addr, "/web/pkg/no-such-file.js", "");
    assert_eq!(status, 404);
    assert!(String::from_utf8_lossy(&body).contains("embedded in this binary"));
    for outside in [
        "/Cargo.toml",
        "/bridge/build.rs",
        "/web/pkg/../../Cargo.toml",
    ] {
        assert_eq!(get(&bridge.addr, outside, "").0, 404, "{outside}");
    }
}

#[test]
fn web_dir_overrides_the_embedded_console() {
    let web = headcal_testkit::serve::temp_dir("web-override");
    std::fs::create_dir_all(web.join("web/pkg")).unwrap();
    std::fs::write(web.join("index.html"), b"<p>the development copy</p>").unwrap();
    let bridge = Bridge::start(BIN, &["--web", web.to_str().unwrap()]);
    let banner = bridge.lines.lock().unwrap().join("\n");
    assert!(banner.contains("(--web), but"), "{banner}");
    let (status, _, body) = get(&bridge.addr, "/", "");
    assert_eq!(status, 200);
    assert_eq!(body, b"<p>the development copy</p>");
    let (status, _, body) = get(&bridge.addr, "/pkg/headcal_web_bg.wasm", "");
    assert_eq!(status, 404);
    assert!(String::from_utf8_lossy(&body).contains("scripts/build-web.sh"));
}
