//! `headcal export icub --icub-config DIR` on a CAN head: the neck's columns of the board's
//! `Zeros` (the file the board's `canmotioncontrol` device includes, usually
//! `hardware/mechanicals/head-cfw2_can0-mec.xml`), patched with the same correction as
//! `calibrationDelta` on an Ethernet head (`headcal_core::export::can_zeros` says why), with
//! a diff; every other byte kept.

use super::export::{IcubArgs, emit};
use crate::robot::icub_config::IcubFacts;
use anyhow::{Context, bail};
use headcal_core::export::{IcubCalibError, NeckJoints, icub_calib, patch_zeros};
use headcal_core::{CalibrationReport, Joints};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;

/// Patches the boards' `Zeros` of a CAN head.
pub(super) fn can(
    args: &IcubArgs,
    facts: &IcubFacts,
    neck: &NeckJoints,
    report: &CalibrationReport,
    zero: Joints,
) -> anyhow::Result<ExitCode> {
    let correction = match icub_calib::report_correction_over(report, zero, neck.signs) {
        Ok(c) => c,
        Err(e @ (IcubCalibError::NotConverged { .. } | IcubCalibError::Undetermined { .. })) => {
            eprintln!("headcal: refused: {e}");
            return Ok(ExitCode::from(3));
        }
        Err(e) => return Err(e.into()),
    };
    for u in &report.undetermined {
        eprintln!("warning: {u}: that joint's Zeros are left as they were");
    }
    // The neck's joints, grouped by the file that holds their board's Zeros.
    let mut by_file: BTreeMap<PathBuf, Vec<(usize, usize, f64)>> = BTreeMap::new();
    for (k, &part) in neck.indices.iter().enumerate() {
        let joint = facts.motor.joints.get(part).with_context(|| {
            format!(
                "the neck's index {part} is past the head part's {} joints",
                facts.motor.joints.len()
            )
        })?;
        let zeros = facts
            .motor
            .zeros
            .iter()
            .find(|z| z.device == joint.device)
            .with_context(|| format!("no Zeros read for board {}", joint.device))?;
        by_file
            .entry(zeros.param.at.file.clone())
            .or_default()
            .push((k, joint.local, correction[k]));
    }
    if by_file.len() > 1 && !args.in_place {
        bail!(
            "the neck's zeros are in {} files ({}): give --in-place to patch each",
            by_file.len(),
            by_file
                .keys()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    eprintln!(
        "{}: a CAN head ({} at {}): its zero is the board's Zeros (degrees), not the \
         calibrator's calibrationDelta; {}, {}:",
        facts.robot.value,
        facts.motor.boards[0].value,
        facts.motor.boards[0].at,
        report.method,
        report.verdict.reason()
    );
    for (rel, joints) in &by_file {
        let path = facts.root.join(rel);
        let original = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let changes: Vec<(usize, f64)> = joints.iter().map(|(_, col, c)| (*col, *c)).collect();
        let patch = patch_zeros(&original, &changes)
            .with_context(|| format!("patching {}", path.display()))?;
        eprintln!("{}: Zeros (line {}):", rel.display(), patch.line);
        for (i, (k, col, c)) in joints.iter().enumerate() {
            let name = ["tilt ", "swing", "pan  "][*k];
            let (old, new) = &patch.tokens[i];
            eprintln!(
                "  {name} [head {}, board column {col}] {old:>9} -> {new:<9} ({c:+.3})",
                neck.indices[*k]
            );
        }
        for col in &patch.large {
            eprintln!(
                "warning: column {col} moves by more than 10 degrees: if that is not expected, \
                 check the joint's sign before restarting the robot"
            );
        }
        let diff = patch.diff(&original, &path.display().to_string());
        emit(args, &path, &patch.text, &diff)?;
    }
    Ok(ExitCode::SUCCESS)
}
