//! The harness of the bridge's integration tests: the real `headcal serve` process on an
//! ephemeral port, and a real WebSocket client. Every call names the `headcal` binary to
//! run (the bridge's tests pass `env!("CARGO_BIN_EXE_headcal")`, which cargo builds for
//! them; other crates get a fresh one from [`crate::workspace_bin`]).

use crate::banner::Banner;

use serde_json::{Value, json};
use std::io::{BufRead, BufReader, ErrorKind};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A fresh empty folder under the system's temp dir.
pub fn temp_dir(tag: &str) -> PathBuf {
    let n = COUNTER.fetch_add(1, Ordering::SeqCst);
    let dir = std::env::temp_dir().join(format!("headcal-{tag}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// A running `headcal serve --robot sim`, killed (and its data folder removed) when
/// dropped.
pub struct Bridge {
    child: Child,
    /// The `headcal` binary it runs, for the clients it starts.
    pub bin: PathBuf,
    /// Its address, `127.0.0.1:<port>`.
    pub addr: String,
    /// The control token it printed.
    pub token: String,
    /// The simulator's truth: `{"offsets":{…},"psi":…,"seed":…}`.
    pub truth: Value,
    /// Where it records sessions (a fresh temp folder).
    pub data: PathBuf,
    /// Its stdout and stderr, line by line.
    pub lines: Arc<Mutex<Vec<String>>>,
    /// Its stderr, line by line.
    pub errors: Arc<Mutex<Vec<String>>>,
}

impl Bridge {
    /// Starts the bridge (the binary `bin`) with `extra` arguments and waits for its
    /// address.
    pub fn start(bin: impl AsRef<Path>, extra: &[&str]) -> Bridge {
        Bridge::start_on(bin, "127.0.0.1:0", extra)
    }

    /// [`Bridge::start`] listening on `listen` (e.g. `0.0.0.0:0`) instead of loopback.
    pub fn start_on(bin: impl AsRef<Path>, listen: &str, extra: &[&str]) -> Bridge {
        let bin = bin.as_ref().to_path_buf();
        let data = temp_dir("data");
        let mut child = Command::new(&bin)
            .args(["serve", "--robot", "sim", "--listen", listen, "--data"])
            .arg(&data)
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start headcal serve");
        let stdout = child.stdout.take().expect("stdout");
        let stderr = child.stderr.take().expect("stderr");
        let errors = Arc::new(Mutex::new(Vec::new()));
        let err_sink = errors.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines() {
                let Ok(line) = line else { break };
                // HEADCAL_TEST_STDERR=1: the bridge's stderr live, for debugging a test.
                if std::env::var_os("HEADCAL_TEST_STDERR").is_some() {
                    eprintln!("bridge: {line}");
                }
                err_sink.lock().unwrap().push(line);
            }
        });
        let lines = Arc::new(Mutex::new(Vec::new()));
        let (tx, rx) = std::sync::mpsc::channel();
        let sink = lines.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                sink.lock().unwrap().push(line.clone());
                let _ = tx.send(line);
            }
        });
        let banner = Banner::wait(&rx, Duration::from_secs(20));
        Bridge {
            child,
            bin,
            addr: banner.addr,
            token: banner.token,
            truth: banner.truth,
            data,
            lines,
            errors,
        }
    }

    /// Its WebSocket endpoint, `ws://<addr>/ws`.
    pub fn url(&self) -> String {
        format!("ws://{}/ws", self.addr)
    }

    /// A WebSocket connection, optionally with an Origin header.
    pub fn connect_with(&self, origin: Option<&str>) -> Result<Ws, tungstenite::Error> {
        let mut req = self.url().into_client_request()?;
        if let Some(o) = origin {
            req.headers_mut().insert("Origin", o.parse().unwrap());
        }
        let stream = TcpStream::connect(&self.addr).map_err(tungstenite::Error::Io)?;
        stream.set_nodelay(true).ok();
        let (ws, _) = tungstenite::client(req, stream).map_err(|e| match e {
            tungstenite::HandshakeError::Failure(e) => e,
            tungstenite::HandshakeError::Interrupted(_) => {
                tungstenite::Error::Io(std::io::Error::other("handshake interrupted"))
            }
        })?;
        Ok(Ws { ws, next_id: 1000 })
    }

    /// A WebSocket connection (panics if it cannot be made).
    pub fn connect(&self) -> Ws {
        self.connect_with(None).expect("connect")
    }

    /// A connection that said hello as controller.
    pub fn controller(&self) -> Ws {
        let mut ws = self.connect();
        let hello = ws.hello("control", Some(&self.token));
        assert_eq!(hello["role"], "control", "{hello}");
        ws
    }

    /// A connection that said hello as observer.
    pub fn observer(&self) -> Ws {
        let mut ws = self.connect();
        let hello = ws.hello("observe", None);
        assert_eq!(hello["role"], "observe");
        ws
    }

    /// Runs `headcal calibrate` against this bridge with its token, plus `args`.
    pub fn calibrate(&self, args: &[&str]) -> Output {
        self.calibrate_with_token(&self.token, args)
    }

    /// Runs `headcal calibrate` against this bridge with `token`, plus `args`.
    pub fn calibrate_with_token(&self, token: &str, args: &[&str]) -> Output {
        Command::new(&self.bin)
            .args(["calibrate", "--connect", &self.url(), "--token", token])
            .args(args)
            .output()
            .expect("run headcal calibrate")
    }

    /// The simulator's true offsets (radians): tilt, swing, pan.
    pub fn truth_offsets(&self) -> [f64; 3] {
        let o = &self.truth["offsets"];
        ["tilt", "swing", "pan"].map(|k| o[k].as_f64().unwrap())
    }

    /// Sends SIGINT (Ctrl-C) and waits for the process to end.
    pub fn interrupt(&mut self) -> ExitStatus {
        let pid = self.child.id().to_string();
        Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .expect("kill -INT");
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            if let Some(s) = self.child.try_wait().expect("wait") {
                return s;
            }
            assert!(Instant::now() < deadline, "bridge did not stop on SIGINT");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The bridge process's id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Whether the process is still running.
    pub fn is_running(&mut self) -> bool {
        self.child.try_wait().expect("wait").is_none()
    }

    /// Recordings written so far.
    pub fn recordings(&self) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(&self.data)
            .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
            .unwrap_or_default();
        v.sort();
        v
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.data);
    }
}

/// A test's WebSocket client speaking raw JSON.
pub struct Ws {
    /// The connection itself, for what the helpers do not cover.
    pub ws: WebSocket<TcpStream>,
    next_id: u64,
}

impl Ws {
    /// A fresh request id.
    pub fn id(&mut self) -> u64 {
        self.next_id += 1;
        self.next_id
    }

    /// Sends `v` as a text message.
    pub fn send(&mut self, v: Value) {
        self.send_text(&v.to_string());
    }

    /// Sends `s` as a text message, as it is (malformed on purpose, say).
    pub fn send_text(&mut self, s: &str) {
        self.ws.send(Message::text(s)).expect("send");
    }

    /// The next text message as JSON, or `None` after `timeout` (or when closed).
    pub fn recv(&mut self, timeout: Duration) -> Option<Value> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return None;
            }
            self.ws.get_mut().set_read_timeout(Some(left)).ok();
            match self.ws.read() {
                Ok(Message::Text(t)) => {
                    return Some(serde_json::from_str(&t).expect("JSON from the bridge"));
                }
                Ok(_) => {}
                Err(tungstenite::Error::Io(e))
                    if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
                Err(_) => return None,
            }
        }
    }

    /// Skips messages until one matches `pred`; panics (listing what came) after `timeout`.
    pub fn expect(
        &mut self,
        timeout: Duration,
        what: &str,
        pred: impl Fn(&Value) -> bool,
    ) -> Value {
        let deadline = Instant::now() + timeout;
        let mut seen = Vec::new();
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.recv(left) {
                Some(v) if pred(&v) => return v,
                Some(v) => {
                    if seen.len() < 20 {
                        seen.push(v.to_string());
                    }
                }
                None => panic!("waiting for {what}: not received in {timeout:?}; saw {seen:#?}"),
            }
        }
    }

    /// The reply (any type) carrying `id`.
    pub fn reply(&mut self, id: u64) -> Value {
        self.expect(Duration::from_secs(10), &format!("reply to {id}"), |v| {
            v["id"] == id
        })
    }

    /// Sends a request built around a fresh id and returns its first reply.
    pub fn request(&mut self, mut v: Value) -> Value {
        let id = self.id();
        v["id"] = json!(id);
        self.send(v);
        self.reply(id)
    }

    /// Says hello as `role` (with `token` when given) and returns the answer (a hello or
    /// an error).
    pub fn hello(&mut self, role: &str, token: Option<&str>) -> Value {
        let mut h = json!({"type":"hello","version":1,"client":"test","role":role});
        if let Some(t) = token {
            h["token"] = json!(t);
        }
        self.send(h);
        self.expect(Duration::from_secs(10), "hello", |v| {
            v["type"] == "hello" || v["type"] == "error"
        })
    }

    /// Whether the connection still answers a ping.
    pub fn alive(&mut self) -> bool {
        let id = self.id();
        self.send(json!({"type":"ping","id":id}));
        let deadline = Instant::now() + Duration::from_secs(5);
        while let Some(v) = self.recv(deadline.saturating_duration_since(Instant::now())) {
            if v["type"] == "pong" && v["id"] == id {
                return true;
            }
        }
        false
    }
}

/// Runs `headcal replay <recording> --json` plus `args` with the binary `bin`: whether it
/// succeeded (a replay that stops early fails), and its JSON output.
pub fn replay(bin: impl AsRef<Path>, recording: &Path, args: &[&str]) -> (bool, Value) {
    let out = Command::new(bin.as_ref())
        .arg("replay")
        .arg(recording)
        .args(args)
        .arg("--json")
        .output()
        .expect("run headcal replay");
    let json = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "no JSON from replay ({e}): {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status.success(), json)
}

/// A protocol `Joints` object (`{"tilt":…,"swing":…,"pan":…}`) as an array; NaN where a
/// joint is missing.
pub fn joints(v: &Value) -> [f64; 3] {
    ["tilt", "swing", "pan"].map(|k| v[k].as_f64().unwrap_or(f64::NAN))
}

/// Asserts that a report's offsets lie within `k_sigma` of its own σ (plus `slack_rad`, e.g.
/// an encoder tick) of `truth` (radians), joint by joint, naming the joint that does not.
pub fn assert_offsets_within(report: &Value, truth: [f64; 3], k_sigma: f64, slack_rad: f64) {
    let (found, sigma) = (joints(&report["offsets"]), joints(&report["sigma"]));
    for k in 0..3 {
        let e = (found[k] - truth[k]).abs();
        assert!(
            e <= k_sigma * sigma[k] + slack_rad,
            "joint {k}: error {:.4}° sigma {:.4}° (allowed {k_sigma}σ + {:.4}°)",
            e.to_degrees(),
            sigma[k].to_degrees(),
            slack_rad.to_degrees()
        );
    }
}

/// `Duration::from_secs`, short for the tests' timeouts.
pub const SECS: fn(u64) -> Duration = Duration::from_secs;
