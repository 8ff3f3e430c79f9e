//! `headcal serve`: the bridge. One port for the console (HTTP) and the protocol
//! (WebSocket `/ws`), driving one robot link.

use super::calibrate::parse_degrees;
use crate::link::HeadLink;
use crate::link::sim::{FaultHandle, SimLink};
use crate::link::yarp::{HeadSpec, YarpConfig, YarpLink};
use crate::robot::RobotConfig;
use crate::server::{Caps, Console, Deadlines, Parting, ServeOptions, Server, TlsFiles};
use anyhow::{Context, bail};
use headcal_core::Joints;
use headcal_core::protocol::SessionLimits;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// The robot links `serve` can drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RobotKind {
    /// The core's simulated head on real time (trajectories, settling, 100 Hz IMU).
    Sim,
    /// An iCub (or the iCub simulator) over YARP 3.x or 4.x: the configuration's `[link]`
    /// section says where (docs/yarp.md).
    Yarp,
}

#[derive(Debug, clap::Args)]
pub struct ServeArgs {
    /// Which robot link to drive.
    #[arg(long, value_enum, default_value = "sim")]
    pub robot: RobotKind,
    /// Address to listen on (port 0: any free port; the bound address is printed).
    #[arg(long, default_value = "127.0.0.1:8030")]
    pub listen: String,
    /// Robot configuration (TOML): `[model] urdf` for the chain (docs/robot-model.md); the
    /// built-in defaults fill what it leaves out. Without it, `--robot sim` simulates the
    /// paper's head, and a real robot's link refuses to start.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The robot's folder of robots-configuration (e.g. robots-configuration/iCubGenova11),
    /// or its main file: the robot's name, URDF (icub-models), IMU, neck joints and YARP
    /// ports from its own files, for what --config does not give (over its `icub_config`).
    #[arg(long)]
    pub icub_config: Option<PathBuf>,
    /// Print the built-in robot configuration as TOML and exit.
    #[arg(long)]
    pub print_config: bool,
    /// Folder for session recordings (JSONL).
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Do not record sessions.
    #[arg(long)]
    pub no_record: bool,
    /// Serve the console's files from this folder (index.html, web/pkg/, assets/) instead
    /// of the ones built into the binary: for development, as scripts/build-web.sh rebuilds
    /// them.
    #[arg(long, value_name = "DIR")]
    pub web: Option<PathBuf>,
    /// The control token (default: a fresh random one).
    #[arg(long)]
    pub token: Option<String>,
    /// Another Origin allowed to open the WebSocket (repeatable), e.g. http://myhost:8030.
    #[arg(long)]
    pub allow_origin: Vec<String>,
    /// Honour `inject` messages (simulator only; for tests and demos).
    #[arg(long)]
    pub allow_faults: bool,
    /// Seconds of silence from the controller during a move before the head is stopped.
    #[arg(long, default_value_t = 1.0)]
    pub watchdog: f64,
    /// Simulator only: robot seconds per wall second (tests run faster).
    #[arg(long, default_value_t = 1.0)]
    pub time_scale: f64,
    /// Simulator only: seed of the truth and of the IMU noise (overrides the config).
    #[arg(long)]
    pub sim_seed: Option<u64>,
    /// Simulator only: true offsets in degrees "tilt,swing,pan" (overrides the config).
    #[arg(long, value_parser = parse_degrees)]
    pub sim_offsets: Option<Joints>,
    /// YARP only: the name server, host:port (overrides `link.name_server`).
    #[arg(long)]
    pub yarp_name_server: Option<String>,
    /// YARP only: the robot prefix, e.g. /icub or /icubSim (overrides `link.robot`).
    #[arg(long)]
    pub yarp_robot: Option<String>,
    /// Serve HTTPS and wss:// with this certificate chain (PEM; needs --tls-key).
    #[arg(long, requires = "tls_key")]
    pub tls_cert: Option<PathBuf>,
    /// The private key of --tls-cert (PEM).
    #[arg(long, requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
    /// Observers served at once; one more is refused at its hello (too_many_clients).
    #[arg(long, default_value_t = 32)]
    pub max_observers: usize,
    /// Connections still waiting for their request head or hello at once; one more takes
    /// the place of the one that has waited longest (which is answered 503).
    #[arg(long, default_value_t = 128)]
    pub max_waiting: usize,
    /// Seconds an observer may send nothing (not even a ping) before it is closed.
    #[arg(long, default_value_t = 60.0)]
    pub observer_idle: f64,
    /// Seconds a connection has for its request head (TLS handshake included), and again
    /// for its WebSocket hello.
    #[arg(long, default_value_t = 5.0)]
    pub handshake_timeout: f64,
}

pub fn run(args: ServeArgs) -> anyhow::Result<ExitCode> {
    let icub = args.icub_config.as_deref();
    let mut config = match &args.config {
        Some(p) => RobotConfig::load_with_icub(p, icub)?,
        None if icub.is_some() => RobotConfig::from_icub(icub.unwrap_or(".".as_ref()))?,
        None if args.robot == RobotKind::Sim => RobotConfig::paper_sim(),
        None => RobotConfig::icub(),
    };
    if args.print_config {
        print!("{}", config.to_toml());
        return Ok(ExitCode::SUCCESS);
    }
    if !(args.watchdog.is_finite() && args.watchdog >= 0.05 && args.watchdog <= 60.0) {
        bail!("--watchdog must be within [0.05, 60] seconds");
    }
    if !(args.time_scale.is_finite() && args.time_scale > 0.0 && args.time_scale <= 100.0) {
        bail!("--time-scale must be within (0, 100]");
    }
    if !(args.observer_idle.is_finite() && (1.0..=86_400.0).contains(&args.observer_idle)) {
        bail!("--observer-idle must be within [1, 86400] seconds");
    }
    if args.observer_idle < 2.0 * args.watchdog {
        bail!("--observer-idle must be at least twice --watchdog (clients ping at a third of it)");
    }
    if !(args.handshake_timeout.is_finite() && (0.1..=60.0).contains(&args.handshake_timeout)) {
        bail!("--handshake-timeout must be within [0.1, 60] seconds");
    }
    if !(1..=1000).contains(&args.max_observers) || !(1..=1000).contains(&args.max_waiting) {
        bail!("--max-observers and --max-waiting must be within [1, 1000]");
    }
    if args.robot != RobotKind::Sim && args.time_scale != 1.0 {
        bail!("--time-scale is for the simulator only");
    }
    if let Some(seed) = args.sim_seed {
        config.sim.seed = seed;
    }
    if let Some(o) = args.sim_offsets {
        config.sim.offsets = Some(o);
    }
    config.validate()?;
    if args.robot != RobotKind::Sim {
        config.check_for_real_robot()?;
    }
    for (key, value) in [
        ("name_server", &args.yarp_name_server),
        ("robot", &args.yarp_robot),
    ] {
        if let Some(v) = value {
            if args.robot != RobotKind::Yarp {
                bail!("--yarp-{} is for --robot yarp only", key.replace('_', "-"));
            }
            config
                .link
                .insert(key.into(), toml::Value::String(v.clone()));
        }
    }
    let (link, faults) = open_link(args.robot, &config)?;
    let token = match args.token {
        Some(t)
            if t.len() >= 8
                && t.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') =>
        {
            t
        }
        Some(_) => bail!("--token must be at least 8 characters of [A-Za-z0-9_-]"),
        None => crate::server::new_token()?,
    };
    let options = ServeOptions {
        listen: args.listen,
        web_dir: Console::choose(args.web),
        data_dir: (!args.no_record).then_some(args.data),
        token: token.clone(),
        allow_origins: args.allow_origin,
        time_scale: args.time_scale,
        allow_faults: args.allow_faults,
        limits: SessionLimits {
            watchdog_s: args.watchdog,
            ..SessionLimits::default()
        },
        tls: match (args.tls_cert, args.tls_key) {
            (Some(cert), Some(key)) => Some(TlsFiles { cert, key }),
            _ => None,
        },
        caps: Caps::with(args.max_waiting, args.max_observers),
        deadlines: Deadlines {
            head: Duration::from_secs_f64(args.handshake_timeout),
            hello: Duration::from_secs_f64(args.handshake_timeout),
            observer_idle: Duration::from_secs_f64(args.observer_idle),
        },
        imu_preset: config.imu.preset,
    };
    let tls = options.tls.is_some();
    let scheme = if tls { "https" } else { "http" };
    let console = options.web_dir.describe();
    let server = Server::start(link, faults, options).context("starting the bridge")?;
    let addr = server.local_addr();
    // These lines are read by people and by the integration tests: keep their shape.
    println!("headcal: robot: {} ({:?})", config.name, args.robot);
    println!("headcal: model: {}", config.provenance());
    if let Some(line) = config.icub_summary() {
        println!("headcal: icub-config: {line}");
    }
    println!("headcal: console: {console}");
    println!("headcal: listening on {addr}");
    if let Some(warning) = crate::server::clear_text_warning(addr, tls) {
        eprintln!("headcal: {warning}");
    }
    println!("headcal: open {scheme}://{addr}/?token={token}");
    println!("headcal: control token {token}");
    let stop = server.shutdown_handle();
    // Ctrl-C, SIGTERM and SIGHUP all stop the head before the process ends.
    ctrlc::set_handler(move || stop.shutdown()).context("installing the Ctrl-C handler")?;
    // Said "at rest" only when the link confirmed the stop (issue 18: a stop that never
    // reached the board was reported so).
    match server.wait() {
        Parting::AtRest => {
            println!("headcal: stopped; the head is at rest");
            Ok(ExitCode::SUCCESS)
        }
        Parting::Unconfirmed(why) => {
            println!("headcal: stopped; the head's stop was NOT confirmed: {why}");
            Ok(ExitCode::FAILURE)
        }
    }
}

/// Opens the robot link of `kind`; the simulator also yields its fault injector.
fn open_link(
    kind: RobotKind,
    config: &RobotConfig,
) -> anyhow::Result<(Box<dyn HeadLink>, Option<FaultHandle>)> {
    match kind {
        RobotKind::Sim => {
            let (link, faults, truth) = SimLink::new(config);
            // The simulator's truth, for tests and demos (no secret: it is a simulation).
            println!(
                "headcal: sim truth {}",
                serde_json::json!({ "offsets": truth.offsets, "psi": truth.psi, "seed": config.sim.seed, "sources": truth.sources, "chest": truth.chest })
            );
            Ok((Box::new(link), Some(faults)))
        }
        RobotKind::Yarp => {
            let yarp: YarpConfig = toml::Value::Table(config.link.clone())
                .try_into()
                .context("the robot configuration's [link] section (YARP, docs/yarp.md)")?;
            let spec = HeadSpec {
                name: config.name.clone(),
                head: config.head(),
                axes: config.joints.indices,
                limits: config.limits,
                speed_limit: config.speed_limit,
                settle_s: config.settle_s,
                imu_rate_hz: config.imu.rate_hz,
                noise: config.imu.noise,
                joint_names: config.joint_names(),
                max_offset: config.model.max_offset,
            };
            println!(
                "headcal: yarp: name server {}, robot {}, looking for the head's ports",
                yarp.name_server, yarp.robot
            );
            let imu = yarp.port(&yarp.imu_port);
            let mut link = YarpLink::connect(yarp, spec)
                .context("connecting to the robot over YARP (docs/yarp.md)")?;
            link.set_notice_sink(Box::new(|m| eprintln!("headcal: yarp: {m}")));
            println!(
                "headcal: yarp: connected, YARP {:?}, IMU {imu}",
                link.generation()
            );
            Ok((Box::new(link), None))
        }
    }
}
