//! `headcal export icub`: a calibration's result written into the iCub's own calibrator file
//! (`calibrators/head-calib.xml`, the neck's values of `calibrationDelta`), with a diff to
//! read first; on a CAN head (`--icub-config DIR` tells it by the boards' motor-control
//! device), the board's `Zeros` instead (export_can.rs). The patching is the core's
//! (`headcal_core::export`); this file reads the inputs and writes the output.

use super::{ArgError, three};
use crate::replay::Recording;
use crate::robot::icub_config::{IcubFacts, MotorKind};
use crate::robot::{ModelSection, RobotConfig};
use anyhow::{Context, bail};
use headcal_core::export::{IcubCalibError, NeckJoints, icub_calib};
use headcal_core::{CalibrationReport, Joints};
use std::io::{IsTerminal, Read, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    #[command(subcommand)]
    pub target: Target,
}

#[derive(Debug, clap::Subcommand)]
pub enum Target {
    /// Patch an iCub's head calibrator file (the neck's three values of calibrationDelta).
    Icub(IcubArgs),
}

#[derive(Debug, clap::Args)]
pub struct IcubArgs {
    /// The robot's head calibrator file (robots-configuration/<robot>/calibrators/head-calib.xml).
    #[arg(long, value_name = "FILE", required_unless_present = "icub_config")]
    pub calib: Option<PathBuf>,
    /// The robot's folder of robots-configuration: the file to patch follows from its head's
    /// motor control (Ethernet: the calibrator's calibrationDelta; CAN: the board's Zeros,
    /// in the file its device includes), and the neck's indices from its joints' names.
    #[arg(long, value_name = "DIR", conflicts_with = "calib")]
    pub icub_config: Option<PathBuf>,
    /// The calibration's report: the JSON `headcal calibrate --json` or `headcal replay FILE
    /// --method M --json` prints (or the console's download), a bare report, or a session
    /// recording (data/session-*.jsonl: the report stored in it). A zero the robot had
    /// applied during the run (the recording's, or the console report's origin.zero) is
    /// added to the offsets. Default: standard input.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Write the patched file here (the diff goes to standard output).
    #[arg(short = 'o', long, value_name = "FILE", conflicts_with = "in_place")]
    pub output: Option<PathBuf>,
    /// Overwrite --calib itself (the diff goes to standard output). Without -o or
    /// --in-place the patched file goes to standard output and the diff to standard error.
    #[arg(long)]
    pub in_place: bool,
    /// Indices of tilt, swing, pan in calibrationDelta (iCub head: 0,1,2). Default: the
    /// robot configuration's joints.indices, else 0,1,2.
    #[arg(long, value_name = "I,J,K", value_parser = parse_indices)]
    pub joints: Option<[usize; 3]>,
    /// Per joint, +1 or -1: headcal's chain angle is sign * the robot's reading (the YARP
    /// link's signs). Default: the robot configuration's [link] signs, else 1,1,1.
    #[arg(long, value_name = "S,S,S", value_parser = parse_signs, allow_hyphen_values = true)]
    pub signs: Option<[f64; 3]>,
    /// The robot configuration the calibration ran with (`headcal serve --config`): its
    /// joints.indices and [link] signs.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Patch the calibrator even if it does not name itself a head's.
    #[arg(long)]
    pub any_device: bool,
    /// Export the eyes instead of the neck: their offsets in degrees, tilt, version,
    /// vergence, each the true angle minus what the robot reads (headcal's sense, as the
    /// neck's), e.g. measured by hand at one pose. Needs --icub-config: the eye motors'
    /// coupling (matrixM2J) and calibration types come from the robot's own files. No
    /// --report is read.
    #[arg(long, value_name = "T,V,G", value_parser = parse_degrees, allow_hyphen_values = true)]
    pub eye_offsets: Option<[f64; 3]>,
}

fn parse_degrees(s: &str) -> Result<[f64; 3], ArgError> {
    three(s, |x| match x.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(ArgError::NotNumber(x.to_string())),
    })
}

fn parse_indices(s: &str) -> Result<[usize; 3], ArgError> {
    three(s, |x| {
        x.parse::<usize>()
            .map_err(|_| ArgError::NotWhole(x.to_string()))
    })
}

fn parse_signs(s: &str) -> Result<[f64; 3], ArgError> {
    three(s, |x| match x {
        "1" | "+1" => Ok(1.0),
        "-1" => Ok(-1.0),
        other => Err(ArgError::NotSign(other.to_string())),
    })
}

pub fn run(args: ExportArgs) -> anyhow::Result<ExitCode> {
    match args.target {
        Target::Icub(a) => icub(a),
    }
}

fn icub(args: IcubArgs) -> anyhow::Result<ExitCode> {
    let facts = match &args.icub_config {
        Some(dir) => {
            Some(IcubFacts::read(dir).with_context(|| format!("reading {}", dir.display()))?)
        }
        None => None,
    };
    if let Some(offsets) = args.eye_offsets {
        let Some(f) = &facts else {
            bail!(
                "--eye-offsets needs --icub-config DIR: how the eye motors form version and \
                 vergence (matrixM2J) and how each joint is calibrated come from the robot's \
                 own files"
            );
        };
        return super::export_eyes::eyes(&args, f, offsets);
    }
    let neck = neck_joints(&args, facts.as_ref())?;
    let (report, zero) = load_report(&args)?;
    let calib = match (&facts, &args.calib) {
        (Some(f), _) if f.motor.kind == MotorKind::Can => {
            return super::export_can::can(&args, f, &neck, &report, zero);
        }
        (Some(f), _) => f.root.join(&f.calibrator.file),
        (None, Some(c)) => {
            refuse_a_can_head(c)?;
            c.clone()
        }
        (None, None) => bail!("give --calib FILE or --icub-config DIR"),
    };
    eth(&args, &calib, &neck, &report, zero)
}

/// A calibrator file inside a robot's folder whose head is CAN: its calibrationDelta is not
/// applied, so refuse it and say what to give instead.
fn refuse_a_can_head(calib: &Path) -> anyhow::Result<()> {
    let Some(root) = calib
        .parent()
        .filter(|p| p.ends_with("calibrators"))
        .and_then(Path::parent)
    else {
        return Ok(());
    };
    if !root.join("hardware/motorControl").is_dir() {
        return Ok(());
    }
    match IcubFacts::read(root) {
        Ok(f) if f.motor.kind == MotorKind::Can => bail!(
            "{}: this robot's head is CAN ({} at {}): its calibrator does not apply \
             calibrationDelta, the board's Zeros set the zero; run with --icub-config {}",
            calib.display(),
            f.motor.boards[0].value,
            f.motor.boards[0].at,
            root.display()
        ),
        Ok(_) => Ok(()),
        Err(e) => {
            eprintln!(
                "note: could not tell this head's motor control from {} ({e}); patching \
                 calibrationDelta as on an Ethernet iCub",
                root.display()
            );
            Ok(())
        }
    }
}

/// The report from --report or standard input, and the zero the robot had applied while it
/// ran (its offsets are measured from that zero; a joint the data cannot determine keeps
/// that zero's part).
pub(super) fn load_report(args: &IcubArgs) -> anyhow::Result<(CalibrationReport, Joints)> {
    let (report_text, origin) = match &args.report {
        Some(p) => (
            std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
            p.display().to_string(),
        ),
        None => {
            if std::io::stdin().is_terminal() {
                bail!(
                    "no report: give --report FILE, or pipe one in (headcal calibrate ... --json | headcal export icub --calib FILE)"
                );
            }
            let mut s = String::new();
            std::io::stdin()
                .read_to_string(&mut s)
                .context("reading the report from standard input")?;
            (s, "standard input".to_string())
        }
    };
    let report =
        read_report(&report_text).with_context(|| format!("reading the report from {origin}"))?;
    // A session that ran with a zero applied measured its offsets from that zero: the
    // robot's own readings are off by both (protocol encoders = raw + zero).
    let mut zero = Joints::ZERO;
    if let (Some(z), Some(_)) = (recorded_zero(&report_text), report.offsets)
        && z != Joints::ZERO
    {
        eprintln!(
            "note: the run was measured from an applied zero ({:.4} deg): exporting zero + offsets",
            z.to_degrees()
        );
        zero = z;
    }
    Ok((report, zero))
}

pub(super) fn eth(
    args: &IcubArgs,
    calib: &Path,
    neck: &NeckJoints,
    report: &CalibrationReport,
    zero: Joints,
) -> anyhow::Result<ExitCode> {
    let original =
        std::fs::read_to_string(calib).with_context(|| format!("reading {}", calib.display()))?;
    let patch = match icub_calib::patch_from_report_over(&original, report, zero, neck) {
        Ok(p) => p,
        Err(e @ (IcubCalibError::NotConverged { .. } | IcubCalibError::Undetermined { .. })) => {
            eprintln!("headcal: refused: {e}");
            return Ok(ExitCode::from(3));
        }
        Err(e) => {
            return Err(e).with_context(|| format!("patching {}", calib.display()));
        }
    };
    for w in &patch.warnings {
        eprintln!("warning: {w}");
    }
    eprintln!(
        "{}: calibrationDelta (line {}), degrees; {}, {}:",
        calib.display(),
        patch.line,
        report.method,
        report.verdict.reason()
    );
    for (k, name) in ["tilt ", "swing", "pan  "].iter().enumerate() {
        eprintln!(
            "  {name} [{}] {:>9} -> {:<9} ({:+.3})",
            neck.indices[k], patch.old_tokens[k], patch.new_tokens[k], patch.correction_deg[k]
        );
    }
    let label = calib.display().to_string();
    let diff = patch.diff(&original, &label);
    emit(args, calib, &patch.text, &diff)?;
    Ok(ExitCode::SUCCESS)
}

/// Writes the patched `text` of `file` where the flags say, and the diff beside it.
pub(super) fn emit(args: &IcubArgs, file: &Path, text: &str, diff: &str) -> anyhow::Result<()> {
    let target = if args.in_place {
        Some(file)
    } else {
        args.output.as_deref()
    };
    match target {
        Some(path) => {
            write_atomically(path, text)?;
            print!("{diff}");
            eprintln!("wrote {}", path.display());
        }
        None => {
            eprint!("{diff}");
            std::io::stdout()
                .write_all(text.as_bytes())
                .context("writing the patched file to standard output")?;
            eprintln!("(the patched file is on standard output; -o FILE or --in-place writes it)");
        }
    }
    Ok(())
}

/// Indices and signs from the flags, else the robot configuration, else the robot's own
/// files (its joints' names), else the iCub's.
fn neck_joints(args: &IcubArgs, facts: Option<&IcubFacts>) -> anyhow::Result<NeckJoints> {
    let mut neck = NeckJoints {
        require_head: !args.any_device,
        ..NeckJoints::default()
    };
    if let Some(f) = facts
        && let Some(ix) = f.neck_indices(&ModelSection::default().joints)?
    {
        neck.indices = ix;
    }
    if let Some(path) = &args.config {
        let config = RobotConfig::load(path)?;
        neck.indices = config.joints.indices;
        if let Some(v) = config.link.get("signs") {
            neck.signs = signs_of(v).with_context(|| {
                format!("{}: [link] signs must be three of +1 or -1", path.display())
            })?;
        }
    }
    if let Some(i) = args.joints {
        neck.indices = i;
    }
    if let Some(s) = args.signs {
        neck.signs = s;
    }
    Ok(neck)
}

fn signs_of(v: &toml::Value) -> Option<[f64; 3]> {
    let a = v.as_array()?;
    let s: Vec<f64> = a
        .iter()
        .map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
        .collect::<Option<_>>()?;
    let s: [f64; 3] = s.try_into().ok()?;
    s.iter().all(|x| *x == 1.0 || *x == -1.0).then_some(s)
}

/// The report in any of the forms headcal writes (see `IcubArgs::report`).
fn read_report(text: &str) -> anyhow::Result<CalibrationReport> {
    let trimmed = text.trim_start();
    if trimmed.is_empty() {
        bail!("the report is empty");
    }
    if let Ok(value) = serde_json::from_str::<serde_json::Value>(trimmed) {
        if value.get("reestimate").is_some() {
            bail!(
                "this is `headcal replay` without --method: a re-estimate has no verdict; run `headcal replay FILE --method M --json`"
            );
        }
        if let Some(why) = value.get("stopped_early").and_then(|v| v.as_str()) {
            bail!("the replay stopped early ({why}): its report is not a finished calibration");
        }
        let report = value.get("report").unwrap_or(&value);
        return serde_json::from_value(report.clone())
            .context("not a headcal report (the JSON of `headcal calibrate --json`)");
    }
    // Not one JSON value: a session recording, one JSON object per line.
    let rec = Recording::parse(text).context(
        "neither a report (JSON) nor a session recording (JSON lines); give the output of `headcal calibrate --json`",
    )?;
    rec.report.context(
        "the recording holds no report: the client that ran the calibration did not store one",
    )
}

/// The zero the robot had applied while the calibration ran, where the input says: a
/// session recording's `start` line, or a console report's `origin.zero`.
fn recorded_zero(text: &str) -> Option<Joints> {
    let zero = if let Ok(v) = serde_json::from_str::<serde_json::Value>(text.trim()) {
        v.get("origin")?.get("zero")?.clone()
    } else {
        let first = text.lines().find(|l| !l.trim().is_empty())?;
        let v: serde_json::Value = serde_json::from_str(first).ok()?;
        if v.get("kind")?.as_str()? != "start" {
            return None;
        }
        v.get("zero")?.clone()
    };
    serde_json::from_value(zero).ok()
}

/// Writes through a temporary file beside `path`, renamed over it: a failure leaves the old
/// file whole.
fn write_atomically(path: &Path, text: &str) -> anyhow::Result<()> {
    let name = path
        .file_name()
        .context("the output path names no file")?
        .to_string_lossy();
    let tmp = path.with_file_name(format!(".{name}.headcal-tmp"));
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| {
        let _ = std::fs::remove_file(&tmp);
        format!("replacing {}", path.display())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_indices_and_signs() {
        assert_eq!(parse_indices("0,1,2"), Ok([0, 1, 2]));
        assert_eq!(parse_indices(" 2, 0 ,1"), Ok([2, 0, 1]));
        assert_eq!(parse_indices("0,1"), Err(ArgError::NotThree(2)));
        assert_eq!(parse_indices("0,x,2"), Err(ArgError::NotWhole("x".into())));
        assert_eq!(parse_signs("1,-1,+1"), Ok([1.0, -1.0, 1.0]));
        assert_eq!(parse_signs("1,0.5,1"), Err(ArgError::NotSign("0.5".into())));
        assert_eq!(parse_signs("1,1"), Err(ArgError::NotThree(2)));
        assert_eq!(parse_signs("1,1,1,1"), Err(ArgError::NotThree(4)));
    }

    #[test]
    fn reads_link_signs_from_toml() {
        let v: toml::Value =
            toml::from_str::<toml::Table>("signs = [1, -1.0, 1]").unwrap()["signs"].clone();
        assert_eq!(signs_of(&v), Some([1.0, -1.0, 1.0]));
        let v: toml::Value =
            toml::from_str::<toml::Table>("signs = [1, 2, 1]").unwrap()["signs"].clone();
        assert_eq!(signs_of(&v), None);
    }

    #[test]
    fn finds_a_recordings_zero() {
        let rec = "{\"t\":0,\"kind\":\"start\",\"zero\":{\"tilt\":0.1,\"swing\":0,\"pan\":-0.2}}\n{\"t\":1,\"kind\":\"samples\"}\n";
        assert_eq!(recorded_zero(rec), Some(Joints::new(0.1, 0.0, -0.2)));
        assert_eq!(recorded_zero("{\"report\": {}}"), None);
        let console =
            "{\"origin\": {\"zero\": {\"tilt\": 0, \"swing\": 0.3, \"pan\": 0}}, \"report\": {}}";
        assert_eq!(recorded_zero(console), Some(Joints::new(0.0, 0.3, 0.0)));
    }

    #[test]
    fn refuses_a_reestimate_and_an_unfinished_replay() {
        let e = read_report(r#"{"reestimate": {}, "recorded_offsets": null}"#).unwrap_err();
        assert!(e.to_string().contains("--method"), "{e}");
        let e = read_report(r#"{"report": {}, "stopped_early": "pose 4 was not recorded"}"#)
            .unwrap_err();
        assert!(e.to_string().contains("stopped early"), "{e}");
        let e = read_report("not json\n").unwrap_err();
        assert!(format!("{e:#}").contains("neither a report"), "{e:#}");
    }
}
