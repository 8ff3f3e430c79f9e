//! `headcal calibrate --eyes`: the eyes' zero after the neck's (issue 21), on a robot over
//! YARP (a real iCub, or `yarp-peer --cameras`). The neck's result (offsets and sigma) is
//! an input; the head moves through the designed poses (neck and eyes, through the link's
//! safety rules), each camera's frame is grabbed, the board's corners found, the offsets
//! fitted with their sigma; the report says in words what the eyes' zero is relative to
//! and what the run cannot know. With `--icub-config DIR` the eye limits are the robot's
//! own (`jntPosMin`/`jntPosMax`), and `--export` writes them through `headcal export icub
//! --eye-offsets`' path.

use super::export::IcubArgs;
use crate::robot::icub_config::IcubFacts;
use anyhow::{Context, bail};
use headcal_core::Joints;
use headcal_core::eyes::chain::HeadAngles;
use headcal_core::eyes::design::{EyesDesignOptions, design_eyes_poses};
use headcal_core::eyes::detect::DetectOptions;
use headcal_core::eyes::estimate::{EyesEstimate, EyesOptions, EyesPrior};
use headcal_core::eyes::model::{Layout, Rig};
use headcal_core::eyes::procedure::EyesRun;
use headcal_core::eyes::sim::{EyesTruth, board_in_front_at};
use headcal_core::eyes::{BoardSpec, HeadVersion, Intrinsics};
use headcal_yarp::eyes::EyesSpec;
use headcal_yarp::eyes_drive::{EyesCameraStreams, EyesDrive, drive_eyes};
use headcal_yarp::stream::StreamReader;
use headcal_yarp::{HeadSpec, YarpConfig, YarpLink, name};
use std::net::ToSocketAddrs;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

const NAMES: [&str; 3] = ["tilt", "version", "vergence"];

/// The eyes' step's options (with `--eyes`).
#[derive(Debug, Clone, clap::Args)]
pub struct EyesCalibArgs {
    /// The YARP name server (host:port) of the robot.
    #[arg(long, value_name = "HOST:PORT", default_value = "127.0.0.1:10000")]
    pub yarp: String,
    /// The robot's YARP prefix.
    #[arg(long, default_value = "/icub")]
    pub yarp_robot: String,
    /// The neck's offsets from its calibration, degrees "pitch,roll,yaw" (required: the
    /// eyes are calibrated after the neck).
    #[arg(long, value_name = "P,R,Y", allow_hyphen_values = true)]
    pub neck_offsets_deg: Option<String>,
    /// The neck calibration's 1-sigma per joint, degrees.
    #[arg(long, value_name = "DEG")]
    pub neck_sigma_deg: Option<f64>,
    /// The eye joints' limits, degrees "lo,hi;lo,hi;lo,hi" (tilt, version, vergence), when
    /// no --icub-config gives them.
    #[arg(long, value_name = "LIMITS", allow_hyphen_values = true)]
    pub eye_limits_deg: Option<String>,
    /// The robot's folder of robots-configuration: the eye joints' limits from its
    /// boards' jntPosMin/jntPosMax, and where --export writes.
    #[arg(long, value_name = "DIR")]
    pub icub_config: Option<PathBuf>,
    /// The eye joints' speed for headcal's moves, deg/s (no default: the robot's files
    /// are not read for it yet).
    #[arg(long, value_name = "DEG_S")]
    pub eye_speed_deg_s: Option<f64>,
    /// The board's distance in front of the eyes at the head's home, m.
    #[arg(long, default_value_t = 0.6)]
    pub board_distance: f64,
    /// With --icub-config: write the eyes' offsets into its head calibrator (the path of
    /// `headcal export icub --eye-offsets`; the patched file to standard output).
    #[arg(long, requires = "icub_config")]
    pub export: bool,
}

fn three(text: &str, what: &str) -> anyhow::Result<[f64; 3]> {
    let v: Vec<f64> = text
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{what} {text:?}"))?;
    match v[..] {
        [a, b, c] if v.iter().all(|x| x.is_finite()) => Ok([a, b, c]),
        _ => bail!("{what} {text:?}: three finite numbers"),
    }
}

/// The eye joints' limits and speed, from the robot's files or the flags; gaps stay gaps
/// (the link refuses to move while any is unknown).
fn eyes_spec(a: &EyesCalibArgs) -> anyhow::Result<(EyesSpec, String)> {
    let mut spec = EyesSpec::icub_unknown();
    let mut from = String::new();
    if let Some(dir) = &a.icub_config {
        let facts = IcubFacts::read(dir).with_context(|| format!("reading {}", dir.display()))?;
        let eyes = facts.eyes()?;
        spec.axes = eyes.indices;
        for (k, name) in NAMES.iter().enumerate() {
            if let Some(l) = facts
                .motor
                .joints
                .get(eyes.indices[k])
                .and_then(|j| j.limits.as_ref())
            {
                spec.limits_deg[k] = Some((l.value[0], l.value[1]));
                from.push_str(&format!("{name} limits from {}; ", l.at));
            }
        }
    }
    if let Some(text) = &a.eye_limits_deg {
        let parts: Vec<&str> = text.split(';').collect();
        if parts.len() != 3 {
            bail!("--eye-limits-deg {text:?}: three lo,hi pairs separated by ';'");
        }
        for (k, p) in parts.iter().enumerate() {
            let (lo, hi) = p
                .split_once(',')
                .with_context(|| format!("--eye-limits-deg: {p:?} is not lo,hi"))?;
            let (lo, hi): (f64, f64) = (lo.trim().parse()?, hi.trim().parse()?);
            if spec.limits_deg[k].is_some() {
                bail!(
                    "--eye-limits-deg and --icub-config both give the {} limits",
                    NAMES[k]
                );
            }
            spec.limits_deg[k] = Some((lo, hi));
        }
        from.push_str("limits from --eye-limits-deg; ");
    }
    if let Some(v) = a.eye_speed_deg_s {
        spec.speed_deg_s = [Some(v); 3];
        from.push_str(&format!("speed {v} deg/s from --eye-speed-deg-s"));
    }
    if let Some(why) = spec.refusal([0.0; 3]).filter(|w| !w.contains("outside")) {
        bail!("{why}: give --icub-config DIR or --eye-limits-deg, and --eye-speed-deg-s");
    }
    Ok((spec, from))
}

/// `headcal calibrate --eyes`.
pub fn run(a: &EyesCalibArgs, json: bool) -> anyhow::Result<ExitCode> {
    let neck_deg = three(
        a.neck_offsets_deg
            .as_deref()
            .context("--eyes needs the neck's result: --neck-offsets-deg P,R,Y")?,
        "--neck-offsets-deg",
    )?;
    let neck_sigma = a
        .neck_sigma_deg
        .filter(|s| s.is_finite() && *s > 0.0)
        .context("--eyes needs the neck's sigma: --neck-sigma-deg DEG (positive)")?;
    let (spec, spec_from) = eyes_spec(a)?;
    let server = a
        .yarp
        .to_socket_addrs()
        .ok()
        .and_then(|mut s| s.next())
        .with_context(|| format!("--yarp {:?} is not host:port", a.yarp))?;
    let config = YarpConfig {
        name_server: a.yarp.clone(),
        robot: a.yarp_robot.clone(),
        ..YarpConfig::default()
    };
    let head = HeadSpec::icub();
    let neck_speed = head.speed_limit;
    let mut link = YarpLink::connect(config, head).context("connecting to the robot")?;
    link.set_eyes(spec);
    let generation = link.generation();
    let camera = |side: &str| -> anyhow::Result<StreamReader<headcal_yarp::image::Image>> {
        let port = format!("{}/cam/{side}", a.yarp_robot);
        let contact = name::query(server, &port, Duration::from_secs(2))?
            .with_context(|| format!("{port} is not registered with the name server"))?;
        Ok(StreamReader::open_camera(
            &contact,
            &format!("/headcal/eyes/{side}"),
            generation,
            Duration::from_secs(2),
            Duration::from_secs(5),
        )?)
    };
    let cameras = EyesCameraStreams {
        left: camera("left")?,
        right: camera("right")?,
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .context("installing the Ctrl-C handler")?;
    }
    let origin = Instant::now();
    let wait = Instant::now();
    while link.eye_encoders().is_none() {
        link.poll(origin.elapsed().as_secs_f64())?;
        if wait.elapsed() > Duration::from_secs(5) {
            bail!("no eye encoders from the robot in 5 s");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let d = std::f64::consts::PI / 180.0;
    let prior = EyesPrior {
        neck_offsets: neck_deg.map(|v| v * d),
        neck_sigma: [neck_sigma * d; 3],
        pixel_sigma: 0.2,
    };
    let rig = Rig::new(
        HeadVersion::V2,
        Intrinsics::icub_genova11_left(),
        Intrinsics::icub_genova11_right(),
        BoardSpec::icub(),
    );
    let home = HeadAngles {
        neck: prior.neck_offsets,
        ..HeadAngles::default()
    };
    let nominal = EyesTruth {
        offsets: [0.0; 3],
        neck: prior.neck_offsets,
        board: board_in_front_at(&rig, &home, a.board_distance),
        mounts: [(0.0, 0.0); 2],
    };
    let poses = design_eyes_poses(
        &rig,
        &nominal,
        &prior,
        Layout { mount: false },
        &EyesDesignOptions {
            margin_px: 14.0,
            ..EyesDesignOptions::default()
        },
    );
    let mut run = EyesRun::new(poses);
    eprintln!(
        "eyes: {} poses, both cameras at each; {spec_from}",
        run.poses().len()
    );
    drive_eyes(
        &mut link,
        &cameras,
        &mut run,
        &EyesDrive {
            board: BoardSpec::icub(),
            detect: DetectOptions::default(),
            neck_speed,
            step_timeout: Duration::from_secs(30),
            origin,
        },
        &stop,
    )?;
    // Home again before the fit (the link stops a head still moving when it is dropped).
    go_home(&mut link, neck_speed, &stop, origin)?;
    let fit = run.finish(&rig, &prior, &EyesOptions::default());
    let (e, pixel) = match fit {
        Ok(f) => f,
        Err(err) => {
            println!("eyes: no estimate: {err}");
            for l in run.lost() {
                println!("  lost: {l}");
            }
            return Ok(ExitCode::FAILURE);
        }
    };
    report(&e, pixel, &run, json);
    if a.export {
        let dir = a.icub_config.clone().expect("clap requires it");
        let facts = IcubFacts::read(&dir)?;
        let offsets = e.offsets.map(f64::to_degrees);
        let args = IcubArgs {
            calib: None,
            icub_config: Some(dir),
            report: None,
            output: None,
            in_place: false,
            joints: None,
            signs: None,
            config: None,
            any_device: false,
            eye_offsets: Some(offsets),
        };
        return super::export_eyes::eyes(&args, &facts, offsets);
    }
    Ok(ExitCode::SUCCESS)
}

/// Moves the neck, then the eyes, back to zero and waits for both; a STOP ends it.
fn go_home(
    link: &mut YarpLink,
    neck_speed: Joints,
    stop: &AtomicBool,
    origin: Instant,
) -> anyhow::Result<()> {
    let now = || origin.elapsed().as_secs_f64();
    let wait = |link: &mut YarpLink, moving: fn(&YarpLink) -> bool| -> anyhow::Result<()> {
        let begun = Instant::now();
        while moving(link) {
            if stop.load(Ordering::SeqCst) {
                let _ = link.stop();
                bail!("stopped by the operator on the way home (the head was stopped)");
            }
            if begun.elapsed() > Duration::from_secs(30) {
                let _ = link.stop();
                bail!("the way home took more than 30 s (the head was stopped)");
            }
            std::thread::sleep(Duration::from_millis(5));
            link.poll(now())?;
        }
        Ok(())
    };
    link.poll(now())?;
    link.start_move(Joints::ZERO, neck_speed)?;
    wait(link, YarpLink::is_moving)?;
    link.start_eye_move([0.0; 3])?;
    wait(link, YarpLink::eyes_moving)
}

fn report(e: &EyesEstimate, pixel: f64, run: &EyesRun, json: bool) {
    let deg = |v: f64| v.to_degrees();
    let cannot = [
        "the eyes' zero is relative to the head frame the neck's calibration defines (iKin's \
         chain after the neck yaw, at the neck's estimated zero): an error in the neck's \
         offsets moves it, and its sigma includes the neck's"
            .to_string(),
        "each camera is assumed mounted as iKin's model says (its pitch and roll on the eye \
         are not estimated): a camera tilted in its socket reads as a tilt offset"
            .to_string(),
        "the cameras' intrinsics and distortion are iCubGenova11's (not yet read from the \
         robot's icubEyes.ini here): a different camera calibration biases the result"
            .to_string(),
        format!(
            "the corners' noise is what the residuals say ({pixel:.3} px); the sigmas assume \
             it is independent from corner to corner"
        ),
    ];
    if json {
        let v = serde_json::json!({
            "offsets_deg": e.offsets.map(deg),
            "sigma_deg": e.sigma.map(deg),
            "neck_refined_deg": e.neck.map(deg),
            "views": run.views().len(),
            "lost": run.lost(),
            "pixel_sigma": pixel,
            "cannot_know": cannot,
            "export": format!(
                "headcal export icub --icub-config DIR --eye-offsets {:.4},{:.4},{:.4}",
                deg(e.offsets[0]),
                deg(e.offsets[1]),
                deg(e.offsets[2])
            ),
        });
        println!("{v}");
        return;
    }
    println!(
        "eyes: {} views, {} lost; offsets (true = encoder + offset):",
        run.views().len(),
        run.lost().len()
    );
    for (k, name) in NAMES.iter().enumerate() {
        println!(
            "  {:<9} {:+.3} deg  ± {:.3} deg (1 sigma)",
            name,
            deg(e.offsets[k]),
            deg(e.sigma[k])
        );
    }
    for l in run.lost() {
        println!("  lost: {l}");
    }
    println!("what this run cannot know:");
    for c in &cannot {
        println!("  - {c}");
    }
    println!(
        "to write them: headcal export icub --icub-config DIR --eye-offsets {:.4},{:.4},{:.4}",
        deg(e.offsets[0]),
        deg(e.offsets[1]),
        deg(e.offsets[2])
    );
}
