//! `headcal serve`: the bridge. One port for the console (HTTP) and the protocol
//! (WebSocket `/ws`), driving one robot link.

use super::calibrate::parse_degrees;
use crate::link::HeadLink;
use crate::link::sim::{FaultHandle, SimLink};
use crate::link::yarp::{HeadSpec, YarpConfig, YarpLink};
use crate::robot::RobotConfig;
use crate::server::{ServeOptions, Server};
use anyhow::{Context, bail};
use headcal_core::Joints;
use headcal_core::protocol::SessionLimits;
use std::path::PathBuf;
use std::process::ExitCode;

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
    /// Robot configuration (TOML); the iCub defaults fill what it leaves out.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Print the built-in robot configuration as TOML and exit.
    #[arg(long)]
    pub print_config: bool,
    /// Folder for session recordings (JSONL).
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Do not record sessions.
    #[arg(long)]
    pub no_record: bool,
    /// The console's files: index.html, web/pkg/, assets/ under this folder.
    #[arg(long, default_value = ".")]
    pub web: PathBuf,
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
}

pub fn run(args: ServeArgs) -> anyhow::Result<ExitCode> {
    let mut config = match &args.config {
        Some(p) => RobotConfig::load(p)?,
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
        None => crate::server::new_token(),
    };
    let options = ServeOptions {
        listen: args.listen,
        web_dir: args.web,
        data_dir: (!args.no_record).then_some(args.data),
        token: token.clone(),
        allow_origins: args.allow_origin,
        time_scale: args.time_scale,
        allow_faults: args.allow_faults,
        limits: SessionLimits {
            watchdog_s: args.watchdog,
            ..SessionLimits::default()
        },
    };
    let server = Server::start(link, faults, options).context("starting the bridge")?;
    let addr = server.local_addr();
    // These lines are read by people and by the integration tests: keep their shape.
    println!("headcal: robot: {} ({:?})", config.name, args.robot);
    println!("headcal: listening on {addr}");
    println!("headcal: open http://{addr}/?token={token}");
    println!("headcal: control token {token}");
    let stop = server.shutdown_handle();
    // Ctrl-C, SIGTERM and SIGHUP all stop the head before the process ends.
    ctrlc::set_handler(move || stop.shutdown()).context("installing the Ctrl-C handler")?;
    server.wait();
    println!("headcal: stopped; the head is at rest");
    Ok(ExitCode::SUCCESS)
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
                serde_json::json!({ "offsets": truth.offsets, "psi": truth.psi, "seed": config.sim.seed })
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
