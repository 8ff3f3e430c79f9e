//! The release tarball (scripts/dist.sh) installs as one file: unpacked into an empty
//! folder outside the repository, `./headcal serve --robot sim --listen 127.0.0.1:0` serves
//! the console built into the binary (the same bytes as web/pkg, the .wasm also gzipped),
//! and headless Chromium loads it and connects.
//!
//! Runs when HEADCAL_DIST_TARBALL names a tarball (scripts/test.sh makes one with
//! `scripts/dist.sh --debug`; `HEADCAL_DIST_TARBALL=dist/headcal-….tar.gz cargo test -p
//! headcal-tests --test dist_tarball` checks a release one); skipped with a message
//! otherwise. The browser part runs where the end-to-end tests run (HEADCAL_E2E=1 or
//! HEADCAL_E2E_REQUIRED=1).

use headcal_tests::e2e::*;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What the tarball must hold, under its one top folder.
const CONTENTS: &[&str] = &[
    "headcal",
    "README.md",
    "LICENSE-MIT",
    "LICENSE-APACHE",
    "examples/sim.toml",
    "examples/icub-eth.toml",
    "headcal.xml",
    "headcal.service",
    "completions/headcal.bash",
    "completions/_headcal",
    "completions/headcal.fish",
    "man/man1/headcal.1",
    "man/man1/headcal-serve.1",
];

fn tarball() -> Option<PathBuf> {
    let t = std::env::var_os("HEADCAL_DIST_TARBALL")?;
    let t = PathBuf::from(t);
    Some(if t.is_absolute() { t } else { root().join(t) })
}

/// A plain HTTP/1.1 GET (the bridge closes after each answer): status, headers, body.
fn get(addr: &str, path: &str, gzip: bool) -> (u16, Vec<(String, String)>, Vec<u8>) {
    let mut s = TcpStream::connect(addr).expect("connect to the bridge");
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    let enc = if gzip {
        "Accept-Encoding: gzip\r\n"
    } else {
        ""
    };
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: {addr}\r\n{enc}Connection: close\r\n\r\n"
    )
    .unwrap();
    let mut all = Vec::new();
    s.read_to_end(&mut all).expect("read the answer");
    let end = all
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("a complete head");
    let head = String::from_utf8_lossy(&all[..end]).to_string();
    let mut lines = head.lines();
    let status = lines
        .next()
        .unwrap()
        .split(' ')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    let headers = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    (status, headers, all[end + 4..].to_vec())
}

fn header<'a>(headers: &'a [(String, String)], name: &str) -> Option<&'a str> {
    headers
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, v)| v.as_str())
}

/// Unpacks `tarball` into a fresh folder under the system's temp folder; returns the
/// tarball's top folder in it.
fn unpack(tarball: &Path) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("headcal-dist-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    assert!(
        !dir.starts_with(root()),
        "the test folder must be outside the repository"
    );
    let ok = Command::new("tar")
        .arg("-xzf")
        .arg(tarball)
        .arg("-C")
        .arg(&dir)
        .status()
        .expect("run tar");
    assert!(ok.success(), "tar -xzf {} failed", tarball.display());
    let tops: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
    assert_eq!(tops.len(), 1, "one top folder in the tarball");
    tops[0].path()
}

#[test]
fn the_tarball_serves_its_console_from_an_empty_folder() {
    let Some(tarball) = tarball() else {
        eprintln!("SKIPPED the tarball test: set HEADCAL_DIST_TARBALL (scripts/dist.sh makes one)");
        return;
    };
    // The checksum beside it is right.
    let sums = PathBuf::from(format!("{}.sha256", tarball.display()));
    let ok = Command::new("sha256sum")
        .args(["--check", "--strict"])
        .arg(sums.file_name().unwrap())
        .current_dir(tarball.parent().unwrap())
        .stdout(Stdio::null())
        .status()
        .expect("run sha256sum");
    assert!(ok.success(), "{} does not match", sums.display());

    let top = unpack(&tarball);
    for f in CONTENTS {
        assert!(top.join(f).is_file(), "the tarball has no {f}");
    }
    let page = std::fs::read_to_string(top.join("man/man1/headcal.1")).unwrap();
    assert!(page.contains("serve"), "the man page names the subcommands");

    let mut child = Command::new("./headcal")
        .args(["serve", "--robot", "sim", "--listen", "127.0.0.1:0"])
        .current_dir(&top)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start ./headcal serve from the unpacked tarball");
    let out = BufReader::new(child.stdout.take().unwrap());
    let _reaper = Reaper(child);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in out.lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let (mut addr, mut token, mut console) = (None, None, None);
    let deadline = Instant::now() + Duration::from_secs(60);
    while addr.is_none() || token.is_none() || console.is_none() {
        let line = rx
            .recv_timeout(deadline.saturating_duration_since(Instant::now()))
            .expect("headcal serve printed its console, address and token");
        if let Some(c) = line.strip_prefix("headcal: console: ") {
            console = Some(c.to_string());
        } else if let Some(a) = line.strip_prefix("headcal: listening on ") {
            addr = Some(a.trim().to_string());
        } else if let Some(t) = line.strip_prefix("headcal: control token ") {
            token = Some(t.trim().to_string());
        }
    }
    let (addr, token, console) = (addr.unwrap(), token.unwrap(), console.unwrap());
    assert!(
        console.starts_with("embedded"),
        "headcal: console: {console}"
    );

    // The page and the module are web/pkg's bytes; the module also comes gzipped.
    let (status, headers, body) = get(&addr, "/", false);
    assert_eq!(status, 200);
    assert_eq!(
        header(&headers, "content-type"),
        Some("text/html; charset=utf-8")
    );
    assert_eq!(
        body,
        std::fs::read(root().join("index.html")).unwrap(),
        "/ is index.html"
    );
    let wasm = root().join("web/pkg/headcal_web_bg.wasm");
    let (status, headers, body) = get(&addr, "/web/pkg/headcal_web_bg.wasm", false);
    assert_eq!(status, 200);
    assert_eq!(header(&headers, "content-type"), Some("application/wasm"));
    assert!(
        body == std::fs::read(&wasm).unwrap(),
        "the .wasm is web/pkg's"
    );
    let (status, headers, gz) = get(&addr, "/web/pkg/headcal_web_bg.wasm", true);
    assert_eq!(status, 200);
    assert_eq!(header(&headers, "content-encoding"), Some("gzip"));
    assert!(header(&headers, "etag").is_some());
    let gz_file = PathBuf::from(format!("{}.gz", wasm.display()));
    assert!(
        gz == std::fs::read(&gz_file).unwrap(),
        "the gzip is web/pkg's"
    );
    let (status, _, _) = get(&addr, "/Cargo.toml", false);
    assert_eq!(status, 404);

    if should_run("the tarball's console in headless Chromium") {
        let rt = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(load_in_chromium(&addr, &token));
    }
    let _ = std::fs::remove_dir_all(top.parent().unwrap());
}

/// Loads the console in headless Chromium and connects it to its bridge.
async fn load_in_chromium(addr: &str, token: &str) {
    let _one = one_browser_at_a_time().await;
    let downloads = artifacts().join("downloads-dist");
    std::fs::create_dir_all(&downloads).unwrap();
    let (_driver, c) = browser(&["--disable-gpu"], &downloads).await;
    c.goto(&format!("http://{addr}/?token={token}"))
        .await
        .unwrap();
    let s = wait_state(&c, "the console from the tarball", 60, |s| !s.is_null()).await;
    assert_eq!(s["mode"], "live");
    click(&c, "connect").await;
    wait_state(&c, "the tarball's bridge", 30, |s| s["connected"] == true).await;
    shot(&c, "console-dist").await;
    c.close().await.unwrap();
}
