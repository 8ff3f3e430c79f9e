//! `yarp-peer`: a YARP robot on 127.0.0.1 without YARP installed — a name server, the
//! iCub head's control board (YARP 3.x vocab RPC or 4.x thrift) and an IMU whose
//! accelerometer follows the commanded head pose — to try `headcal serve --robot yarp`
//! without a robot. It runs [`headcal_yarp::peer`] as a program.

use clap::Parser;
use headcal_core::Joints;
use std::path::PathBuf;
use std::time::Duration;

use headcal_core::HeadModel;
use headcal_core::urdf::ChainSpec;
use headcal_yarp::bottle::Generation;
use headcal_yarp::imu::ImuFormat;
use headcal_yarp::peer::{Cameras, EyesScene, Peer, PeerConfig, PeerPort, Quirks, Show, urdf_head};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Gen {
    /// YARP 3.x: /ROBOT/head/rpc:i, vocab RPC.
    V3,
    /// YARP 4.x: /ROBOT/head/nws/rpc:i, thrift RPC.
    V4,
}

/// A YARP robot (name server, iCub head control board, IMU) on 127.0.0.1.
#[derive(Debug, Parser)]
#[command(name = "yarp-peer", version)]
struct Args {
    /// The name server's TCP port (YARP's default is 10000; 0: any free port).
    #[arg(long, default_value_t = 10000)]
    name_server_port: u16,
    /// Which YARP generation to play.
    #[arg(long, value_enum, default_value = "v3")]
    generation: Gen,
    /// The robot prefix.
    #[arg(long, default_value = "/icub")]
    robot: String,
    /// Play the legacy /ROBOT/inertial port instead of the multiple-analog-sensors one.
    #[arg(long)]
    legacy_imu: bool,
    /// The true neck offsets in degrees, "tilt,swing,pan".
    #[arg(long, default_value = "6.9,-4.6,5.7")]
    offsets: String,
    /// Accelerometer noise per component (m/s²).
    #[arg(long, default_value_t = 0.05)]
    accel_std: f64,
    /// Seed of the IMU noise.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Play YARP's fakeMotionControl as issue 12 found it: the board never reports a move
    /// done, ignores stops, reaches targets at once and has no IAxisInfo.
    #[arg(long)]
    fake_motion_control: bool,
    /// The eyes (head axes 3-5) keep moving on their own.
    #[arg(long)]
    eyes_moving: bool,
    /// Open the cameras (`{robot}/cam/left|right`, 320x240 RGB at 30 Hz) showing the iCub's
    /// 8x6 calibration board 0.6 m in front of the head, rendered from the head's pose.
    #[arg(long)]
    cameras: bool,
    /// With --cameras: the eyes' true offsets in degrees, "tilt,version,vergence".
    #[arg(long, default_value = "1.0,-0.8,0.6", requires = "cameras")]
    eye_offsets: String,
    /// 4.x: the board cannot read stopGroupRPC and checkMotionDoneGroupRPC and answers them
    /// with the carrier's ack alone (as YARP 4.0.0 answered a mixed joint list, issue 18).
    #[arg(long)]
    unreadable_group_calls: bool,
    /// The board reports a move done this many ms after the axes arrive (a real board's
    /// reference trajectory ends after the encoders come within the tolerance).
    #[arg(long, value_name = "MS", default_value_t = 0)]
    done_lag_ms: u64,
    /// Simulate the head this URDF describes (an iCub's `model.urdf` of the icub-models
    /// package) instead of the paper's chain: the same file as the bridge's `[model] urdf`.
    #[arg(long, value_name = "FILE")]
    urdf: Option<PathBuf>,
    /// With --urdf: the link the neck sits on, as `[model] base_link`.
    #[arg(long, value_name = "LINK", default_value = "chest", requires = "urdf")]
    base_link: String,
    /// With --urdf: the three neck joints in chain order (tilt, swing, pan), as `[model]
    /// joints`.
    #[arg(
        long,
        value_name = "A,B,C",
        default_value = "neck_pitch,neck_roll,neck_yaw",
        requires = "urdf",
        value_parser = three_names
    )]
    joints: [String; 3],
    /// With --urdf: the IMU's link, as `[model] imu_link` (default: head_imu_0, else
    /// imu_frame).
    #[arg(long, value_name = "LINK", requires = "urdf")]
    imu_link: Option<String>,
}

/// Why `--joints` was refused.
#[derive(Debug, thiserror::Error)]
#[error("three joint names separated by commas (tilt,swing,pan), not {0}")]
struct NotThreeNames(usize);

fn three_names(s: &str) -> Result<[String; 3], NotThreeNames> {
    let v: Vec<String> = s.split(',').map(|x| x.trim().to_string()).collect();
    v.try_into()
        .map_err(|v: Vec<String>| NotThreeNames(v.len()))
}

fn main() -> std::process::ExitCode {
    let args = Args::parse();
    let offsets = match Joints::parse_degrees(&args.offsets) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("yarp-peer: --offsets: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    let head = match &args.urdf {
        None => HeadModel::icub(),
        Some(path) => {
            let spec = ChainSpec {
                base_link: args.base_link.clone(),
                joints: args.joints.clone(),
                imu_link: args.imu_link.clone(),
                base_angles: Vec::new(),
            };
            match urdf_head(path, &spec) {
                Ok(h) => {
                    println!(
                        "yarp-peer: model: chain from {} ({} -> {} -> {} -> {}, IMU {})",
                        path.display(),
                        h.base_link,
                        h.joints[0].name,
                        h.joints[1].name,
                        h.joints[2].name,
                        h.imu_link
                    );
                    h.model
                }
                Err(e) => {
                    eprintln!("yarp-peer: --urdf: {e}");
                    return std::process::ExitCode::from(2);
                }
            }
        }
    };
    let (imu_format, imu_port) = if args.legacy_imu {
        (ImuFormat::Legacy, "{robot}/inertial".to_string())
    } else {
        (
            ImuFormat::MultipleAnalogSensors { sensor: 0 },
            "{robot}/head/inertials/measures:o".to_string(),
        )
    };
    let config = PeerConfig {
        generation: match args.generation {
            Gen::V3 => Generation::V3,
            Gen::V4 => Generation::V4,
        },
        robot: args.robot,
        head,
        imu_format,
        imu_port,
        offsets,
        accel_std: args.accel_std,
        seed: args.seed,
        name_server_port: args.name_server_port,
        quirks: Quirks {
            never_done: args.fake_motion_control,
            ignores_stop: args.fake_motion_control,
            instant: args.fake_motion_control,
            no_axis_info: args.fake_motion_control,
            unreadable_group_calls: args.unreadable_group_calls,
            done_lag_ms: args.done_lag_ms,
            ..Quirks::default()
        },
        eyes_moving: args.eyes_moving,
        cameras: match args.cameras.then(|| eye_offsets(&args.eye_offsets)) {
            None => None,
            Some(Ok(eye_offsets)) => Some(Cameras {
                show: Show::Board(Box::new(EyesScene {
                    eye_offsets,
                    ..EyesScene::default()
                })),
                ..Cameras::default()
            }),
            Some(Err(e)) => {
                eprintln!("yarp-peer: --eye-offsets: {e}");
                return std::process::ExitCode::from(2);
            }
        },
        ..PeerConfig::default()
    };
    let peer = match Peer::start(config) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("yarp-peer: cannot start: {e}");
            return std::process::ExitCode::from(1);
        }
    };
    // These lines are read by people and by the integration tests: keep their shape.
    println!("yarp-peer: name server {}", peer.name_server());
    let mut truth = serde_json::json!({ "offsets": peer.true_offsets() });
    if let Some(t) = peer.scene_truth() {
        truth["eye_offsets_deg"] = serde_json::json!(t.offsets.map(f64::to_degrees));
    }
    println!("yarp-peer: truth {truth}");
    println!(
        "yarp-peer: commands on stdin: vanish rpc|state|imu, restore rpc|state|imu, delay MS, \
         silent imu|state on|off"
    );
    control(peer)
}

/// Three comma-separated angles in degrees, returned in radians.
fn eye_offsets(text: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = text
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{text:?}: {e}"))?;
    match v[..] {
        [a, b, c] if v.iter().all(|x| x.is_finite()) => {
            Ok([a.to_radians(), b.to_radians(), c.to_radians()])
        }
        _ => Err(format!(
            "{text:?}: three finite numbers, tilt,version,vergence"
        )),
    }
}

/// Fault injection from stdin, one command a line; at end of input the peer runs on.
fn control(mut peer: Peer) -> std::process::ExitCode {
    let port = |w: &str| match w {
        "rpc" => Some(PeerPort::Rpc),
        "state" => Some(PeerPort::State),
        "imu" => Some(PeerPort::Imu),
        _ => None,
    };
    for line in std::io::stdin().lines() {
        let Ok(line) = line else { break };
        let words: Vec<&str> = line.split_whitespace().collect();
        let done = match words.as_slice() {
            ["vanish", p] => port(p).map(|p| peer.vanish(p)),
            ["restore", p] => port(p).and_then(|p| peer.restore(p).ok()),
            ["delay", ms] => ms
                .parse::<u64>()
                .ok()
                .map(|ms| peer.set_reply_delay(Duration::from_millis(ms))),
            ["silent", p, on] => port(p).map(|p| peer.set_silent(p, *on == "on")),
            [] => Some(()),
            _ => None,
        };
        match done {
            Some(()) => println!("yarp-peer: ok {line}"),
            None => println!("yarp-peer: unknown command {line:?}"),
        }
    }
    loop {
        std::thread::sleep(Duration::from_secs(3600));
    }
}
