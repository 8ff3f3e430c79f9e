//! `headcal bench-edge --server BIN [--server BIN ...]`: the edge's figures (issue 17.4),
//! one column per server binary, measured in one run on the same machine so that the
//! columns compare. Each binary is started here as `BIN serve --robot sim` on a free
//! loopback port (so its process id is known for its memory), measured, and ended:
//!
//! - `ping` → `pong` and the controller's `stop` → `stopped` latency (p50, p99);
//! - the 100 Hz IMU stream to `--clients` observers, counting samples that never arrived;
//! - new clients (an HTTP GET, a WebSocket hello) among `--slow` slow connections
//!   trickling a byte a second ([`super::bench_slow`]), and a `stop` among them;
//! - memory per idle connection: the server's resident set (`VmRSS` in `/proc/PID/status`)
//!   before and after `--idle` observers that said hello and then stay silent;
//! - with `--src DIR` (one per server, in the same order), the edge's lines of code: every
//!   `.rs` file under DIR (the bridge's `src/server/`) except the robot thread's `hub/`.

use super::bench::{BenchArgs, time_requests};
use crate::client::BridgeClient;
use crate::client_stream::Trust;
use anyhow::{Context, bail};
use headcal_core::protocol::{ClientMessage, Role, ServerMessage};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::Duration;

#[derive(Debug, clap::Args)]
pub struct BenchEdgeArgs {
    /// A `headcal` binary to measure, optionally followed by more arguments for its `serve`
    /// separated by spaces (e.g. "target/debug/headcal --edge tokio"); repeatable: one
    /// column each.
    #[arg(long, required = true)]
    pub server: Vec<String>,
    /// The edge's source folder of each server (its `bridge/src/server`), in the order of
    /// `--server`, for the line counts (optional).
    #[arg(long)]
    pub src: Vec<PathBuf>,
    /// Requests timed per kind (ping, stop).
    #[arg(long, default_value_t = 500)]
    pub requests: usize,
    /// Observers of the IMU stream.
    #[arg(long, default_value_t = 10)]
    pub clients: usize,
    /// How long they listen (seconds).
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Slow connections trickling a byte a second while new clients are timed.
    #[arg(long, default_value_t = 80)]
    pub slow: usize,
    /// Idle observers for the memory per connection.
    #[arg(long, default_value_t = 200)]
    pub idle: usize,
}

/// One server's figures.
#[derive(Default)]
struct Figures {
    ping: (f64, f64),
    stop: (f64, f64),
    imu: String,
    missing: u64,
    new_http: (f64, f64, usize),
    new_ws: (f64, f64, usize),
    slow_stop: (f64, f64),
    slow_open_at_end: usize,
    kib_per_idle: f64,
    threads_idle: String,
    lines: Option<(usize, usize)>,
}

/// The token given to every server started here.
const TOKEN: &str = "bench-edge-token";

pub fn run(args: BenchEdgeArgs) -> anyhow::Result<ExitCode> {
    if !args.src.is_empty() && args.src.len() != args.server.len() {
        bail!("--src must be given once per --server, or not at all");
    }
    if args.requests == 0 || args.clients == 0 || args.idle == 0 || args.idle > 900 {
        bail!("--requests, --clients and --idle must be at least 1 (--idle at most 900)");
    }
    let mut all = Vec::new();
    for (i, bin) in args.server.iter().enumerate() {
        eprintln!("bench-edge: measuring {bin}");
        let mut words = bin.split_whitespace();
        let path = PathBuf::from(words.next().context("an empty --server")?);
        let extra: Vec<&str> = words.collect();
        let mut server = Started::spawn(&path, &extra)?;
        let figures = measure(&args, &server);
        server.end();
        let mut figures = figures.with_context(|| format!("measuring {bin}"))?;
        figures.lines = args.src.get(i).map(|d| count_lines(d)).transpose()?;
        all.push(figures);
    }
    print_table(&args, &all);
    Ok(ExitCode::SUCCESS)
}

/// A server process started for the bench (ended by its own handle, never by name).
struct Started {
    child: Child,
    url: String,
}

impl Started {
    fn spawn(bin: &Path, extra: &[&str]) -> anyhow::Result<Started> {
        let mut child = Command::new(bin)
            .args([
                "serve",
                "--robot",
                "sim",
                "--listen",
                "127.0.0.1:0",
                "--no-record",
                "--token",
                TOKEN,
                "--max-observers",
                "1000",
                "--observer-idle",
                "600",
            ])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .with_context(|| format!("starting {}", bin.display()))?;
        let out = child.stdout.take().context("the server's stdout")?;
        let mut lines = BufReader::new(out).lines();
        let addr = loop {
            match lines.next() {
                Some(Ok(l)) => {
                    if let Some(a) = l.strip_prefix("headcal: listening on ") {
                        break a.trim().to_string();
                    }
                }
                _ => {
                    let _ = child.kill();
                    let _ = child.wait();
                    bail!("{} ended before it said where it listens", bin.display());
                }
            }
        };
        // Keep reading its stdout so that it never blocks on a full pipe.
        std::thread::spawn(move || for _ in lines {});
        Ok(Started {
            child,
            url: format!("ws://{addr}/ws"),
        })
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    fn end(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn measure(args: &BenchEdgeArgs, server: &Started) -> anyhow::Result<Figures> {
    let trust = Trust { ca: None };
    let bench = BenchArgs {
        connect: server.url.clone(),
        token: Some(TOKEN.into()),
        requests: args.requests,
        clients: args.clients,
        seconds: args.seconds,
        tls_ca: None,
        slow: args.slow,
        slow_interval: 1.0,
        slow_probes: 20,
        busy_observers: 8,
        calibrations: None,
        truth: None,
        method: headcal_core::Method::Designed,
        samples: 10,
    };
    let mut f = Figures::default();
    let mut ping = BridgeClient::connect(&server.url, Role::Observe, None, &trust)?;
    let pace = Duration::from_secs_f64(1.5 / ping.session.limits.max_messages_per_s.max(1.0));
    let rtts = time_requests(
        &mut ping,
        args.requests,
        pace,
        |id| ClientMessage::Ping { id },
        |m, id| matches!(m, ServerMessage::Pong { id: d, .. } if *d == id),
    )?;
    f.ping = p50_p99(&rtts);
    ping.close();
    let mut ctl = BridgeClient::connect(&server.url, Role::Control, Some(TOKEN), &trust)?;
    let rtts = time_requests(
        &mut ctl,
        args.requests,
        pace,
        |id| ClientMessage::Stop { id },
        |m, id| matches!(m, ServerMessage::Stopped { id: Some(d), .. } if *d == id),
    )?;
    f.stop = p50_p99(&rtts);
    ctl.close();

    let streams = super::bench::stream_to_observers(&bench, &trust)?;
    let got: u64 = streams.iter().map(|s| s.received).sum();
    f.missing = streams.iter().map(|s| s.missing).sum();
    f.imu = format!(
        "{} x {:.0} s at {:.0} Hz: {} received",
        streams.len(),
        args.seconds,
        streams.first().map_or(0.0, |s| s.rate),
        got
    );

    let slow = super::bench_slow::run(&bench, &trust)?;
    let served = |v: &[f64]| {
        let finite: Vec<f64> = v.iter().copied().filter(|t| t.is_finite()).collect();
        let (p50, _) = p50_p99(&finite.iter().map(|t| t * 1e3).collect::<Vec<_>>());
        let max = finite.iter().copied().fold(0.0, f64::max) * 1e3;
        (p50, max, v.len() - finite.len())
    };
    f.new_http = served(&slow.http);
    f.new_ws = served(&slow.ws);
    f.slow_stop = p50_p99(&slow.stop_ms);
    f.slow_open_at_end = slow.open_at_end;
    // Let the slow connections' places go before the memory is read.
    std::thread::sleep(Duration::from_secs(2));

    let (rss0, threads0) = rss_kib(server.pid())?;
    let mut idle = Vec::with_capacity(args.idle);
    for _ in 0..args.idle {
        idle.push(BridgeClient::connect(
            &server.url,
            Role::Observe,
            None,
            &trust,
        )?);
    }
    std::thread::sleep(Duration::from_secs(1));
    let (rss1, threads1) = rss_kib(server.pid())?;
    f.kib_per_idle = (rss1 as f64 - rss0 as f64) / args.idle as f64;
    f.threads_idle = format!("{threads0} -> {threads1}");
    drop(idle);
    Ok(f)
}

/// The process's resident set (KiB) and thread count, from `/proc/PID/status`.
fn rss_kib(pid: u32) -> anyhow::Result<(u64, u64)> {
    let path = format!("/proc/{pid}/status");
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {path}"))?;
    let field = |name: &str| -> anyhow::Result<u64> {
        let line = text
            .lines()
            .find(|l| l.starts_with(name))
            .with_context(|| format!("{path} has no {name}"))?;
        line[name.len()..]
            .split_whitespace()
            .next()
            .and_then(|v| v.parse().ok())
            .with_context(|| format!("{path}: unreadable {name}"))
    };
    Ok((field("VmRSS:")?, field("Threads:")?))
}

/// Lines of every `.rs` file under `dir` except its `hub/` (the robot thread): (all lines,
/// code lines, i.e. neither blank nor a comment).
fn count_lines(dir: &Path) -> anyhow::Result<(usize, usize)> {
    let (mut all, mut code) = (0, 0);
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).with_context(|| format!("reading {}", d.display()))? {
            let path = entry?.path();
            if path.is_dir() {
                if path.file_name().is_some_and(|n| n != "hub") {
                    stack.push(path);
                }
            } else if path.extension().is_some_and(|e| e == "rs") {
                let text = std::fs::read_to_string(&path)?;
                for l in text.lines() {
                    all += 1;
                    let t = l.trim();
                    if !t.is_empty() && !t.starts_with("//") {
                        code += 1;
                    }
                }
            }
        }
    }
    Ok((all, code))
}

fn p50_p99(ms: &[f64]) -> (f64, f64) {
    if ms.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mut v = ms.to_vec();
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    (q(0.5), q(0.99))
}

fn print_table(args: &BenchEdgeArgs, all: &[Figures]) {
    let head = &args.server;
    println!("| figure | {} |", head.join(" | "));
    println!("| --- |{}", " --- |".repeat(all.len()));
    let row = |name: &str, cell: &dyn Fn(&Figures) -> String| {
        let cells: Vec<String> = all.iter().map(cell).collect();
        println!("| {name} | {} |", cells.join(" | "));
    };
    let ms = |(a, b): (f64, f64)| format!("{a:.3} / {b:.3}");
    row(
        &format!("ping -> pong p50 / p99 ms ({} requests)", args.requests),
        &|f| ms(f.ping),
    );
    row(
        &format!("stop -> stopped p50 / p99 ms ({} requests)", args.requests),
        &|f| ms(f.stop),
    );
    row("IMU stream to observers", &|f| f.imu.clone());
    row("IMU samples missing", &|f| f.missing.to_string());
    let new = |(p50, max, lost): (f64, f64, usize)| {
        format!("p50 {p50:.2} ms, max {max:.2} ms, {lost} unserved")
    };
    row(
        &format!("new HTTP GET among {} slow clients", args.slow),
        &|f| new(f.new_http),
    );
    row(
        &format!("new WebSocket hello among {} slow clients", args.slow),
        &|f| new(f.new_ws),
    );
    row(
        "stop p50 / p99 ms among slow clients, 8 observers pinging",
        &|f| ms(f.slow_stop),
    );
    row("slow clients still open at the end", &|f| {
        f.slow_open_at_end.to_string()
    });
    row(
        &format!("RSS per idle observer, KiB ({} idle)", args.idle),
        &|f| format!("{:.1}", f.kib_per_idle),
    );
    row("server threads before -> with the idle ones", &|f| {
        f.threads_idle.clone()
    });
    row("edge lines (all / code)", &|f| match f.lines {
        Some((a, c)) => format!("{a} / {c}"),
        None => "-".into(),
    });
}
