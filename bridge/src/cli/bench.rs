//! `headcal bench`: measures a running bridge from outside, over loopback: command-to-reply
//! latency (`ping` → `pong` for any client, `stop` → `stopped` for the controller) and the
//! IMU stream delivered to several observers at once, counting samples that never arrived;
//! with `--slow N`, the same under a crowd of slow connections ([`super::bench_slow`]).

use crate::client::{BridgeClient, ClientError};
use crate::client_stream::Trust;
use anyhow::{Context, bail};
use headcal_core::protocol::{ClientMessage, Role, ServerMessage, StreamKind, Subscription};
use headcal_core::{Joints, Method};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// The bridge's WebSocket URL.
    #[arg(long, default_value = "ws://127.0.0.1:8030/ws")]
    pub connect: String,
    /// The control token (for the `stop` latency; without it only `ping` is measured).
    #[arg(long)]
    pub token: Option<String>,
    /// Requests timed per kind.
    #[arg(long, default_value_t = 2000)]
    pub requests: usize,
    /// Observers subscribed to the IMU stream at once.
    #[arg(long, default_value_t = 10)]
    pub clients: usize,
    /// How long the observers listen (seconds).
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// With a wss:// --connect: trust the certificates in this PEM file.
    #[arg(long)]
    pub tls_ca: Option<PathBuf>,
    /// Then the slow-client probe: this many connections trickling their request (0: none).
    #[arg(long, default_value_t = 0)]
    pub slow: usize,
    /// Seconds between two bytes of a slow connection.
    #[arg(long, default_value_t = 1.0)]
    pub slow_interval: f64,
    /// New clients (an HTTP GET and a WebSocket hello each) timed among the slow ones.
    #[arg(long, default_value_t = 20)]
    pub slow_probes: usize,
    /// Observers pinging at half the rate limit while the controller is timed among the
    /// slow connections.
    #[arg(long, default_value_t = 8)]
    pub busy_observers: usize,
    /// Instead of latency and streams: run this many calibrations through the bridge and
    /// compare each estimate's error with its stated sigma (needs --token and --truth).
    #[arg(long)]
    pub calibrations: Option<usize>,
    /// The simulated head's true offsets in degrees, "tilt,swing,pan" (what `headcal serve
    /// --robot sim --sim-offsets` was given).
    #[arg(long, value_parser = super::calibrate::parse_degrees)]
    pub truth: Option<Joints>,
    /// The method of the calibrations.
    #[arg(long, default_value = "designed")]
    pub method: Method,
    /// IMU samples averaged per pose in the calibrations.
    #[arg(long, default_value_t = 10, value_parser = super::positive)]
    pub samples: usize,
}

pub fn run(args: BenchArgs) -> anyhow::Result<ExitCode> {
    let trust = Trust {
        ca: args.tls_ca.clone(),
    };
    if let Some(calibrations) = args.calibrations {
        let Some(truth) = args.truth else {
            bail!("--calibrations needs --truth (the simulated head's offsets, in degrees)");
        };
        if calibrations == 0 {
            bail!("--calibrations must be at least 1");
        }
        return super::bench_accuracy::run(super::bench_accuracy::AccuracyArgs {
            connect: &args.connect,
            token: args.token.as_deref(),
            calibrations,
            truth,
            method: args.method,
            samples: args.samples,
            trust: &trust,
        });
    }
    if args.requests == 0 || args.clients == 0 || !(args.seconds > 0.0 && args.seconds <= 600.0) {
        bail!("--requests and --clients must be at least 1 and --seconds within (0, 600]");
    }
    if args.slow > 1000 || !(args.slow_interval >= 0.05 && args.slow_interval <= 60.0) {
        bail!("--slow must be at most 1000 and --slow-interval within [0.05, 60] seconds");
    }
    // Requests are paced under the bridge's rate limit, so none is refused.
    let mut ping = BridgeClient::connect(&args.connect, Role::Observe, None, &trust)?;
    let pace = Duration::from_secs_f64(1.5 / ping.session.limits.max_messages_per_s.max(1.0));
    let rtts = time_requests(
        &mut ping,
        args.requests,
        pace,
        |id| ClientMessage::Ping { id },
        |m, id| matches!(m, ServerMessage::Pong { id: d, .. } if *d == id),
    )?;
    print_latency("ping -> pong", &rtts);
    ping.close();
    if let Some(token) = &args.token {
        let mut ctl = BridgeClient::connect(&args.connect, Role::Control, Some(token), &trust)?;
        if ctl.session.role != Role::Control {
            bail!("another client controls the bridge: cannot time `stop`");
        }
        let rtts = time_requests(
            &mut ctl,
            args.requests,
            pace,
            |id| ClientMessage::Stop { id },
            |m, id| matches!(m, ServerMessage::Stopped { id: Some(d), .. } if *d == id),
        )?;
        print_latency("stop -> stopped", &rtts);
        ctl.close();
    }
    let results = stream_to_observers(&args, &trust)?;
    let period = 1.0 / results.first().map_or(100.0, |r| r.rate);
    let (mut got, mut missing) = (0u64, 0u64);
    for r in &results {
        got += r.received;
        missing += r.missing;
    }
    println!(
        "imu stream: {} clients x {:.1} s at {:.0} Hz: {} samples received, {} missing (gaps in the sample times), {:.1} per client per second",
        results.len(),
        args.seconds,
        1.0 / period,
        got,
        missing,
        got as f64 / results.len() as f64 / args.seconds
    );
    if missing > 0 {
        return Ok(ExitCode::from(4));
    }
    if args.slow > 0 {
        let report = super::bench_slow::run(&args, &trust)?;
        if !super::bench_slow::print(&args, &report) {
            println!("a new client waited a second or more among the slow connections");
            return Ok(ExitCode::from(5));
        }
    }
    Ok(ExitCode::SUCCESS)
}

pub(super) fn time_requests(
    client: &mut BridgeClient,
    n: usize,
    pace: Duration,
    make: impl Fn(u64) -> ClientMessage,
    is_reply: impl Fn(&ServerMessage, u64) -> bool,
) -> Result<Vec<f64>, ClientError> {
    let mut rtts = Vec::with_capacity(n);
    for _ in 0..n {
        let id = client.id();
        let t0 = Instant::now();
        client.send(&make(id))?;
        client.wait_for(id, Duration::from_secs(5), None, |m| {
            is_reply(m, id).then_some(())
        })?;
        let rtt = t0.elapsed();
        rtts.push(rtt.as_secs_f64() * 1e3);
        if let Some(rest) = pace.checked_sub(rtt) {
            std::thread::sleep(rest);
        }
    }
    Ok(rtts)
}

pub(super) fn print_latency(what: &str, ms: &[f64]) {
    let mut v = ms.to_vec();
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    println!(
        "{what}: {} requests, p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        v.len(),
        q(0.5),
        q(0.99),
        v[v.len() - 1]
    );
}

/// What one observer of the IMU stream got.
pub(super) struct StreamResult {
    /// The stream's rate (the robot's IMU rate in the hello), Hz.
    pub rate: f64,
    /// Samples received.
    pub received: u64,
    /// Samples that never arrived (gaps in the sample times).
    pub missing: u64,
}

/// `args.clients` observers subscribed to the IMU stream for `args.seconds`, at once.
pub(super) fn stream_to_observers(
    args: &BenchArgs,
    trust: &Trust,
) -> anyhow::Result<Vec<StreamResult>> {
    let handles: Vec<_> = (0..args.clients)
        .map(|_| {
            let url = args.connect.clone();
            let seconds = args.seconds;
            let trust = trust.clone();
            std::thread::spawn(move || -> Result<StreamResult, ClientError> {
                let mut c = BridgeClient::connect(&url, Role::Observe, None, &trust)?;
                let rate = c.session.robot.imu_rate_hz;
                let period = 1.0 / rate;
                let id = c.id();
                c.send(&ClientMessage::Subscribe {
                    id,
                    streams: vec![Subscription {
                        stream: StreamKind::Imu,
                        rate_hz: rate,
                    }],
                })?;
                let end = Instant::now() + Duration::from_secs_f64(seconds);
                let (mut received, mut missing, mut last) = (0u64, 0u64, None::<f64>);
                while Instant::now() < end {
                    match c.recv_until(end) {
                        Ok(ServerMessage::Imu { time, .. }) => {
                            received += 1;
                            if let Some(l) = last {
                                let steps = ((time - l) / period).round() as i64;
                                missing += (steps - 1).max(0) as u64;
                            }
                            last = Some(time);
                        }
                        Ok(_) => {}
                        Err(ClientError::Timeout(_)) => break,
                        Err(e) => return Err(e),
                    }
                }
                c.close();
                Ok(StreamResult {
                    rate,
                    received,
                    missing,
                })
            })
        })
        .collect();
    handles
        .into_iter()
        .map(|h| {
            h.join()
                .map_err(|_| anyhow::anyhow!("an observer thread panicked"))?
                .context("an observer failed")
        })
        .collect()
}
