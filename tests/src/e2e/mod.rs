//! What the end-to-end tests share: the real `headcal serve` and headless Chromium under
//! ChromeDriver, the page's state and clicks, and an independent observer on the bridge.

pub mod audit;
pub mod static_files;

use headcal_testkit::banner::Banner;

use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{Value, json};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

pub fn artifacts() -> PathBuf {
    let d = root().join("tests/artifacts");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Kills the child when the test ends, however it ends.
pub struct Reaper(pub Child);
impl Drop for Reaper {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Kills a whole process group when the test ends: ChromeDriver and the Chromium it
/// started (which a failed test never closes, and which would otherwise live on, burning
/// the CPU the next runs are timed on).
pub struct GroupReaper(Child);
impl Drop for GroupReaper {
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .args(["-KILL", "--", &format!("-{}", self.0.id())])
            .status();
        let _ = self.0.wait();
    }
}

/// The `headcal` binary these tests run, built by cargo for this very run (once per test
/// binary; a no-op when it is up to date), never a leftover `target/debug/headcal`.
pub fn headcal_binary() -> PathBuf {
    headcal_testkit::workspace_bin("headcal-bridge", "headcal")
}

/// A running `headcal serve --robot sim` with a fixed truth (offsets 14, -9, 12 degrees).
pub struct Bridge {
    child: Reaper,
    pub addr: String,
    pub token: String,
    pub truth: Value,
}

impl Bridge {
    /// Starts one on `listen` (`127.0.0.1:0` for any port) with `token` (or a fresh one).
    pub fn start(listen: &str, token: Option<&str>) -> Bridge {
        Bridge::start_with(listen, token, None, &[])
    }

    /// [`Bridge::start`], recording its sessions under `data` when given.
    pub fn start_recording(listen: &str, token: Option<&str>, data: Option<&Path>) -> Bridge {
        Bridge::start_with(listen, token, data, &[])
    }

    /// [`Bridge::start`], recording under `data` when given, with more arguments for
    /// `headcal serve` (`--tls-cert`, …).
    pub fn start_with(
        listen: &str,
        token: Option<&str>,
        data: Option<&Path>,
        extra: &[&str],
    ) -> Bridge {
        let mut cmd = Command::new(headcal_binary());
        cmd.args(["serve", "--robot", "sim", "--listen", listen]);
        match data {
            Some(d) => cmd.arg("--data").arg(d),
            None => cmd.arg("--no-record"),
        };
        // No `--web`: the console built into the binary is what is served (bridge/build.rs
        // embeds web/pkg; cargo rebuilds headcal when web/pkg changes).
        cmd.args(["--time-scale", "3"])
            .args(["--sim-offsets", "14,-9,12", "--sim-seed", "5"])
            .args(extra);
        if let Some(t) = token {
            cmd.args(["--token", t]);
        }
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start headcal serve");
        let out = BufReader::new(child.stdout.take().unwrap());
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in out.lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let banner = Banner::wait(&rx, Duration::from_secs(20));
        Bridge {
            child: Reaper(child),
            addr: banner.addr,
            token: banner.token,
            truth: banner.truth,
        }
    }

    /// The simulator's true offsets (radians): tilt, swing, pan.
    pub fn truth(&self) -> [f64; 3] {
        let t = &self.truth["offsets"];
        ["tilt", "swing", "pan"].map(|j| t[j].as_f64().unwrap())
    }

    /// Kills the process (no goodbye to its clients, as a crash or a pulled cable).
    pub fn kill(self) {
        drop(self.child);
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Chromium's flags for WebGPU and WebGL2 on SwiftShader (TOOLCHAIN.md, web/webdriver.json).
pub const GPU_FLAGS: &[&str] = &[
    "--enable-unsafe-webgpu",
    "--enable-features=Vulkan",
    "--use-vulkan=swiftshader",
    "--use-angle=swiftshader",
];

/// Headless Chromium under a fresh ChromeDriver, downloads going to `downloads`.
pub async fn browser(extra_args: &[&str], downloads: &Path) -> (GroupReaper, Client) {
    use std::os::unix::process::CommandExt;
    let port = free_port();
    let driver = Command::new("chromedriver")
        .arg(format!("--port={port}"))
        .process_group(0)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start chromedriver");
    let driver = GroupReaper(driver);
    let deadline = Instant::now() + Duration::from_secs(20);
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(Instant::now() < deadline, "chromedriver did not start");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let mut args = vec![
        "--headless",
        "--no-sandbox",
        "--disable-dev-shm-usage",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--disable-quic",
        "--window-size=1600,1900",
    ];
    args.extend_from_slice(extra_args);
    let caps = json!({
        "goog:chromeOptions": {
            "binary": "/usr/bin/chromium",
            "args": args,
            "prefs": {
                "download.default_directory": downloads,
                "download.prompt_for_download": false,
            },
        },
        // The page's console and network errors, read back by `audit::browser_log`.
        "goog:loggingPrefs": { "browser": "ALL" },
    });
    let caps = caps.as_object().unwrap().clone().into_iter().collect();
    let client = ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new())
        .capabilities(caps)
        .connect(&format!("http://127.0.0.1:{port}"))
        .await
        .expect("a WebDriver session");
    (driver, client)
}

pub async fn js(c: &Client, script: &str) -> Value {
    c.execute(script, vec![])
        .await
        .unwrap_or_else(|e| panic!("{script}: {e}"))
}

pub async fn state(c: &Client) -> Value {
    let s = js(c, "return window.headcal ? window.headcal.state() : 'null'").await;
    serde_json::from_str(s.as_str().unwrap_or("null")).unwrap()
}

pub async fn stats(c: &Client) -> Value {
    let s = js(c, "return window.headcal ? window.headcal.stats() : 'null'").await;
    serde_json::from_str(s.as_str().unwrap_or("null")).unwrap()
}

/// Polls `cond` on the console's state until it holds.
pub async fn wait_state(c: &Client, what: &str, secs: u64, cond: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + Duration::from_secs(secs);
    loop {
        let s = state(c).await;
        if cond(&s) {
            return s;
        }
        if Instant::now() > deadline {
            let _ = shot(c, &format!("failed-{}", what.replace(' ', "-"))).await;
            panic!("timed out waiting for {what}: {s}");
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// The page's start-up marks (index.html and the console's): name -> ms after navigation.
pub async fn marks(c: &Client) -> Value {
    js(
        c,
        "return Object.fromEntries(performance.getEntriesByType('mark').filter(m => m.name.startsWith('headcal:')).map(m => [m.name.slice(8), Math.round(m.startTime)]))",
    )
    .await
}

/// The page's first drawn frame: (ms after navigation, backend name).
pub async fn first_frame(c: &Client) -> (f64, Value) {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let st = stats(c).await;
        if let Some(ms) = st["first_frame_ms"].as_f64() {
            return (ms, st["backend"].clone());
        }
        assert!(
            Instant::now() < deadline,
            "no frame drawn: {st} {}",
            state(c).await
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

pub async fn enabled(c: &Client, id: &str) -> bool {
    js(
        c,
        &format!("return !document.getElementById('{id}').disabled"),
    )
    .await
        == json!(true)
}

pub async fn wait_enabled(c: &Client, id: &str, secs: u64) {
    let deadline = Instant::now() + Duration::from_secs(secs);
    while !enabled(c, id).await {
        if Instant::now() > deadline {
            let title = js(c, &format!("return document.getElementById('{id}').title")).await;
            let _ = shot(c, &format!("failed-enable-{id}")).await;
            panic!(
                "#{id} stayed disabled: {title}; {}; {}",
                state(c).await,
                stats(c).await
            );
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

pub async fn click(c: &Client, id: &str) {
    c.find(Locator::Id(id))
        .await
        .unwrap_or_else(|e| panic!("#{id}: {e}"))
        .click()
        .await
        .unwrap();
}

/// Sets a field's text as typing would end (one `input` event, as the console listens to).
pub async fn set_value(c: &Client, id: &str, text: &str) {
    c.execute(
        "const e = document.getElementById(arguments[0]); e.value = arguments[1]; e.dispatchEvent(new Event('input', {bubbles: true})); return 0",
        vec![json!(id), json!(text)],
    )
    .await
    .unwrap_or_else(|e| panic!("#{id}: {e}"));
}

pub async fn checked(c: &Client, id: &str) -> bool {
    js(
        c,
        &format!("return document.getElementById('{id}').checked"),
    )
    .await
        == json!(true)
}

/// Ticks both confirmations the way a technician does, where they are not ticked.
pub async fn confirm(c: &Client) {
    for id in ["ws-clear", "limits-ok"] {
        if !checked(c, id).await {
            click(c, id).await;
        }
    }
}

/// The text of an element.
pub async fn text_of(c: &Client, id: &str) -> String {
    js(
        c,
        &format!("const e = document.getElementById('{id}'); return e ? e.textContent : null"),
    )
    .await
    .as_str()
    .unwrap_or("")
    .to_string()
}

pub async fn type_into(c: &Client, id: &str, text: &str) {
    c.find(Locator::Id(id))
        .await
        .unwrap_or_else(|e| panic!("#{id}: {e}"))
        .send_keys(text)
        .await
        .unwrap();
}

pub async fn shot(c: &Client, name: &str) -> PathBuf {
    let png = c.screenshot().await.unwrap();
    let p = artifacts().join(format!("{name}.png"));
    std::fs::write(&p, png).unwrap();
    p
}

/// The last `n` frame intervals (ms) as the page's own requestAnimationFrame sees them.
pub async fn raf_intervals(c: &Client, n: usize) -> Vec<f64> {
    let script = format!(
        r#"const done = arguments[arguments.length - 1]; const t = [];
        const f = (now) => {{ t.push(now); if (t.length > {n}) done(t.slice(1).map((x, i) => x - t[i])); else requestAnimationFrame(f); }};
        requestAnimationFrame(f);"#
    );
    let v = c
        .execute_async(&script, vec![])
        .await
        .expect("frame intervals");
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// The calibration's estimate, its sigma and the truth the page shows, per joint (radians).
pub async fn displayed(c: &Client) -> Vec<(f64, f64, Option<f64>)> {
    // The state may be a keep-alive tick ahead of the page: wait for the drawn result.
    let deadline = Instant::now() + Duration::from_secs(5);
    while js(
        c,
        "const s = document.getElementById('result-status'); return !!s && s.textContent !== 'running' && s.textContent !== 'no result yet'",
    )
    .await
        != json!(true)
    {
        assert!(Instant::now() < deadline, "the result was never drawn");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let v = js(
        c,
        r#"return ['tilt','swing','pan'].map(j => {
        const e = document.getElementById('est-' + j), t = document.getElementById('truth-' + j);
        return [e.dataset.rad, e.dataset.sigma, t ? t.dataset.rad : null, e.textContent];
    })"#,
    )
    .await;
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let f = |x: &Value| x.as_str().and_then(|s| s.parse::<f64>().ok());
            assert!(
                r[3].as_str().unwrap().contains('±'),
                "the uncertainty is displayed: {r}"
            );
            (
                f(&r[0]).expect("estimate shown"),
                f(&r[1]).expect("sigma shown"),
                f(&r[2]),
            )
        })
        .collect()
}

/// How many displayed sigmas an estimate may be from the truth. A 1-sigma band is missed
/// by chance one time in three, 3 sigmas once in 370: with six joints checked per run that
/// failed a correct console about once in 60 runs. 4 sigmas fail by chance once in 16 000
/// per joint, so a failure here means a wrong estimate or a dishonest sigma.
pub const SIGMAS: f64 = 4.0;

/// Each estimate within [`SIGMAS`] of its displayed sigmas of the truth, and every sigma usable.
pub fn check_within(shown: &[(f64, f64, Option<f64>)], truth: [f64; 3], what: &str) {
    for (k, (est, sigma, _)) in shown.iter().enumerate() {
        let err = (est - truth[k]).abs();
        assert!(
            err <= SIGMAS * sigma + 1e-4,
            "{what} joint {k}: estimate {est} truth {} sigma {sigma}",
            truth[k]
        );
        assert!(
            *sigma < 0.05,
            "{what} joint {k}: sigma {sigma} rad is not a usable result"
        );
    }
}

/// What an independent observer on the bridge saw: motion samples and status messages.
#[derive(Clone, Debug, Default)]
pub struct Seen {
    /// (when, moving, encoders [tilt, swing, pan] in radians).
    pub motion: Vec<(Instant, bool, [f64; 3])>,
    /// (when, state) of every `status` message.
    pub status: Vec<(Instant, String)>,
}

/// Connects an observer to the bridge at `addr` and records what it is sent.
pub fn observe(addr: &str) -> Arc<Mutex<Seen>> {
    let log = Arc::new(Mutex::new(Seen::default()));
    let sink = log.clone();
    let url = format!("ws://{addr}/ws");
    // A few tries: the bridge may be busy closing the page's previous connections.
    let mut ws = None;
    for _ in 0..20 {
        match tungstenite::connect(url.as_str()) {
            Ok((w, _)) => {
                ws = Some(w);
                break;
            }
            Err(e) => {
                eprintln!("observer: {e}; retrying");
                std::thread::sleep(Duration::from_millis(250));
            }
        }
    }
    let mut ws = ws.expect("the observer connects to the bridge");
    let hello = json!({"type":"hello","version":1,"client":"e2e observer","role":"observe"});
    ws.send(tungstenite::Message::text(hello.to_string()))
        .unwrap();
    let sub = json!({"type":"subscribe","id":1,"streams":[{"stream":"motion","rate_hz":20.0}]});
    ws.send(tungstenite::Message::text(sub.to_string()))
        .unwrap();
    // The bridge closes observers that stay silent (`--observer-idle`, 60 s): this one pings
    // as a console does, from the reading thread between reads.
    if let tungstenite::stream::MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_millis(500)))
            .unwrap();
    }
    std::thread::spawn(move || {
        let mut last_ping = Instant::now();
        let mut id = 100u64;
        loop {
            if last_ping.elapsed() > Duration::from_secs(5) {
                id += 1;
                let ping = json!({"type":"ping","id":id});
                if ws
                    .send(tungstenite::Message::text(ping.to_string()))
                    .is_err()
                {
                    break;
                }
                last_ping = Instant::now();
            }
            let m = match ws.read() {
                Ok(m) => m,
                Err(tungstenite::Error::Io(e))
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    continue;
                }
                Err(_) => break,
            };
            let Some(v) = m
                .to_text()
                .ok()
                .and_then(|t| serde_json::from_str::<Value>(t).ok())
            else {
                continue;
            };
            let now = Instant::now();
            let mut seen = sink.lock().unwrap();
            match v["type"].as_str() {
                Some("motion") => {
                    let e = &v["encoders"];
                    let enc = ["tilt", "swing", "pan"].map(|j| e[j].as_f64().unwrap_or(f64::NAN));
                    seen.motion.push((now, v["moving"] == json!(true), enc));
                }
                Some("status") => {
                    seen.status
                        .push((now, v["state"].as_str().unwrap_or("").to_string()));
                }
                _ => {}
            }
        }
    });
    log
}

/// Held by each browser test of a test binary for its whole run: the tests of one binary
/// run on parallel threads, and two bridges and two Chromiums at once on a 2-core machine
/// make every wait in them a race with the other test. (An async lock: each test has its
/// own runtime, and tokio's lock needs none.)
pub async fn one_browser_at_a_time() -> tokio::sync::MutexGuard<'static, ()> {
    static ONE: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());
    ONE.lock().await
}

/// Why the end-to-end tests cannot run here, if they cannot.
pub fn prerequisites() -> Result<(), String> {
    if !root().join("web/pkg/headcal_web_bg.wasm").exists() {
        return Err("the console is not built (scripts/build-web.sh)".into());
    }
    for b in ["/usr/bin/chromium", "/usr/bin/chromedriver"] {
        if !Path::new(b).exists() {
            return Err(format!("{b} is missing (scripts/setup.sh)"));
        }
    }
    Ok(())
}

/// Whether to run: HEADCAL_E2E_REQUIRED=1 fails on a missing piece, HEADCAL_E2E=1 skips.
pub fn should_run(name: &str) -> bool {
    let required = std::env::var("HEADCAL_E2E_REQUIRED").as_deref() == Ok("1");
    if !required && std::env::var("HEADCAL_E2E").as_deref() != Ok("1") {
        eprintln!("SKIPPED {name}: set HEADCAL_E2E=1 or run scripts/test-web.sh");
        return false;
    }
    match prerequisites() {
        Ok(()) => true,
        Err(why) if required => panic!("{name} cannot run: {why}"),
        Err(why) => {
            eprintln!("SKIPPED {name}: {why}");
            false
        }
    }
}

/// A Chrome DevTools Protocol command through ChromeDriver's `goog/cdp/execute`.
#[derive(Debug)]
struct Cdp {
    cmd: &'static str,
    params: Value,
}

impl fantoccini::wd::WebDriverCompatibleCommand for Cdp {
    fn endpoint(
        &self,
        base_url: &url::Url,
        session_id: Option<&str>,
    ) -> Result<url::Url, url::ParseError> {
        base_url.join(&format!(
            "session/{}/goog/cdp/execute",
            session_id.unwrap_or_default()
        ))
    }

    fn method_and_body(&self, _: &url::Url) -> (http::Method, Option<String>) {
        let body = json!({ "cmd": self.cmd, "params": self.params });
        (http::Method::POST, Some(body.to_string()))
    }
}

/// Runs a Chrome DevTools Protocol command on the current page.
pub async fn cdp(c: &Client, cmd: &'static str, params: Value) -> Value {
    c.issue_cmd(Cdp { cmd, params })
        .await
        .unwrap_or_else(|e| panic!("{cmd}: {e}"))
}

/// Lets pages from `origin` write and read the system clipboard, as a technician's browser
/// does once the page is allowed to (headless Chromium asks no one, so it must be granted).
pub async fn grant_clipboard(c: &Client, origin: &str) {
    c.issue_cmd(Cdp {
        cmd: "Browser.grantPermissions",
        params: json!({
            "origin": origin,
            "permissions": ["clipboardReadWrite", "clipboardSanitizedWrite"],
        }),
    })
    .await
    .expect("grant the clipboard");
}
