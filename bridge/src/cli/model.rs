//! `headcal model`: the chain headcal reads from a URDF, printed for a technician to check
//! by hand: each joint's axis in the base frame at zero, the IMU's mount, where up is, the
//! limits the bridge would use, and (with `--at`) the up direction the IMU should report.
//! With `--icub-config DIR`, first what the robot's own robots-configuration folder
//! declares (its name, IMU, ports, joints, calibrator), each with its file and line, and the
//! URDF that follows from it.

use crate::robot::{ICUB_SPEED_DEG_S, ModelSection, RobotConfig};
use anyhow::{Context, bail};
use headcal_core::Joints;
use headcal_core::urdf::{ChainSpec, Urdf};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct ModelArgs {
    /// The robot's URDF (iCub: share/iCub/robots/<robot>/model.urdf of icub-models); with
    /// --icub-config, instead of the model found for the robot.
    #[arg(long, required_unless_present = "icub_config")]
    pub urdf: Option<PathBuf>,
    /// The robot's folder of robots-configuration (e.g. robots-configuration/iCubGenova11)
    /// or its main file: print what it declares, each with its file and line, then the
    /// chain of its URDF (from the icub-models package, by the robot's name or its head's
    /// generation).
    #[arg(long)]
    pub icub_config: Option<PathBuf>,
    /// With --icub-config: the robot configuration (TOML) whose keys take precedence.
    #[arg(long, requires = "icub_config", conflicts_with = "urdf")]
    pub config: Option<PathBuf>,
    /// The link the neck sits on.
    #[arg(long, default_value = "chest")]
    pub base: String,
    /// The three neck joints in chain order (tilt, swing, pan), comma-separated.
    #[arg(long, default_value = "neck_pitch,neck_roll,neck_yaw")]
    pub joints: String,
    /// The IMU's link (default: head_imu_0, else imu_frame).
    #[arg(long)]
    pub imu: Option<String>,
    /// True joint angles in radians, "tilt,swing,pan": print the up direction the IMU
    /// should report there (the joints between the root and the base at zero).
    #[arg(long, allow_hyphen_values = true)]
    pub at: Option<String>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_radians(s: &str) -> anyhow::Result<Joints> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--at {s:?}: expected \"tilt,swing,pan\" in radians"))?;
    match v.as_slice() {
        [t, sw, p] if v.iter().all(|x| x.is_finite()) => Ok(Joints::new(*t, *sw, *p)),
        _ => bail!("--at {s:?}: expected three finite numbers \"tilt,swing,pan\" in radians"),
    }
}

fn v3<V: Into<[f64; 3]>>(v: V) -> [f64; 3] {
    v.into()
}

pub fn run(args: ModelArgs) -> anyhow::Result<ExitCode> {
    let joints: Vec<String> = args
        .joints
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let Ok(joints) = <[String; 3]>::try_from(joints) else {
        bail!("--joints needs three names, comma-separated (tilt, swing, pan)");
    };
    let at = args.at.as_deref().map(parse_radians).transpose()?;
    let mut spec = ChainSpec {
        base_link: args.base.clone(),
        joints,
        imu_link: args.imu.clone(),
        base_angles: Vec::new(),
    };
    let mut facts = Vec::new();
    let urdf = match &args.icub_config {
        Some(icub) => {
            let config = match (&args.config, &args.urdf) {
                (Some(c), _) => RobotConfig::load_with_icub(c, Some(icub))?,
                (None, Some(u)) => {
                    let u = std::path::absolute(u).unwrap_or(u.clone());
                    let text = format!(
                        "[model]\nurdf = {}\n",
                        toml::Value::String(u.display().to_string())
                    );
                    RobotConfig::parse_with_icub(
                        &text,
                        "--urdf",
                        std::path::Path::new("."),
                        Some(icub),
                    )?
                }
                (None, None) => RobotConfig::from_icub(icub)?,
            };
            let from = config.resolved.icub.as_ref().context("no robot facts")?;
            facts = from.facts.describe(&config.model.joints);
            let path = config.model.urdf.clone().context("no URDF")?;
            facts.push(format!(
                "URDF {} ({})",
                path.display(),
                from.urdf_why
                    .as_deref()
                    .unwrap_or("the configuration's [model] urdf")
            ));
            facts.push(format!(
                "limits headcal uses (encoder displacement: the URDF's shrunk, within the boards' \
                 jntPosMin/jntPosMax less {:.0} deg): min {:.2}, max {:.2} deg",
                config.model.limit_margin.to_degrees(),
                config.limits.min.to_degrees(),
                config.limits.max.to_degrees()
            ));
            if args.config.is_some() {
                spec = config.model.chain_spec();
            }
            path
        }
        None => args.urdf.clone().context("--urdf or --icub-config")?,
    };
    let text =
        std::fs::read_to_string(&urdf).with_context(|| format!("reading {}", urdf.display()))?;
    let head = Urdf::parse(&text)
        .and_then(|u| u.head_chain(&spec))
        .with_context(|| format!("the URDF {}", urdf.display()))?;
    let section = ModelSection::default();
    let limits = head.calibration_limits(section.limit_margin, section.max_offset);
    let speed = head.speed_limit(ICUB_SPEED_DEG_S.to_radians());
    let model = head.model;
    let paper_form = model.paper_form();
    let up = at.map(|q| model.up_in_sensor(q));
    if args.json {
        let out = json!({
            "up": up.map(v3),
            "at": at,
            "robot": head.robot,
            "root_link": head.root_link,
            "base_link": head.base_link,
            "imu_link": head.imu_link,
            "joints": head.joints.iter().map(|j| json!({
                "name": j.name,
                "axis": v3(j.axis.unit()),
                "urdf_limit": j.limit,
            })).collect::<Vec<_>>(),
            "base_joints": head.base_joints,
            "head": model,
            "up_in_base": v3(model.up_in_base()),
            "up_in_sensor_at_zero": v3(model.upright_up_in_sensor()),
            "limits": limits.as_ref().ok(),
            "limits_error": limits.as_ref().err().map(|e| e.to_string()),
            "limit_margin": section.limit_margin,
            "max_offset": section.max_offset,
            "speed_limit": speed,
            "paper_form": paper_form.as_ref().err().map(|e| e.to_string()),
            "icub_config": facts,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(ExitCode::SUCCESS);
    }
    for line in &facts {
        println!("{line}");
    }
    println!("robot {:?}: {}", head.robot, urdf.display());
    let torso: Vec<&str> = head.base_joints.iter().map(|(n, _)| n.as_str()).collect();
    println!(
        "up: {} +z (REP 103), carried to {} through {} at zero: up in {} = {:+.6?}",
        head.root_link,
        head.base_link,
        if torso.is_empty() {
            "no joints".to_string()
        } else {
            torso.join(", ")
        },
        head.base_link,
        v3(model.up_in_base())
    );
    for (i, j) in head.joints.iter().enumerate() {
        let limit = j.limit.map_or("no <limit>".to_string(), |l| {
            format!(
                "URDF range [{:.1}, {:.1}] deg",
                l.lower.to_degrees(),
                l.upper.to_degrees()
            )
        });
        println!(
            "{:<5} {:<12} axis in {} at zero {:>8}  {limit}",
            Joints::NAMES[i],
            j.name,
            head.base_link,
            j.axis.describe()
        );
    }
    println!(
        "IMU {}: mount (its orientation in {} at zero), rows:",
        head.imu_link, head.base_link
    );
    for row in model.mount {
        println!("  [{:+.6}, {:+.6}, {:+.6}]", row[0], row[1], row[2]);
    }
    println!(
        "at zero the IMU reads up = {:+.6?} (an accelerometer at rest: g times that)",
        v3(model.upright_up_in_sensor())
    );
    match &limits {
        Ok(l) => println!(
            "limits (encoder displacement, the URDF's shrunk by {:.0} deg margin and {:.0} deg start-up offset): min {:.2}, max {:.2} deg",
            section.limit_margin.to_degrees(),
            section.max_offset.to_degrees(),
            l.min.to_degrees(),
            l.max.to_degrees()
        ),
        Err(e) => println!("limits: {e}"),
    }
    println!("speed limit: {:.1} deg/s", speed.to_degrees());
    match &paper_form {
        Ok(()) => {
            println!("chain: three orthogonal joints, pan vertical at zero: every method applies")
        }
        Err(e) => println!("chain: {e}"),
    }
    if let (Some(q), Some(up)) = (at, up) {
        println!(
            "at tilt {:.4}, swing {:.4}, pan {:.4} rad: up in the IMU frame = {:+.6?}",
            q.tilt,
            q.swing,
            q.pan,
            v3(up)
        );
    }
    Ok(ExitCode::SUCCESS)
}
