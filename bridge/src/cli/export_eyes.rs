//! `headcal export icub --icub-config DIR --eye-offsets T,V,G`: the eyes' offsets written
//! into the head calibrator's `calibrationDelta` of joints 3-5 (issue 21), through the eye
//! motors' coupling the robot's own mechanicals declare (`headcal_core::export::eye_deltas`
//! has the rules and their sources).

use super::export::{IcubArgs, emit};
use crate::robot::icub_config::{IcubFacts, MotorKind};
use anyhow::{Context, bail};
use headcal_core::export::eye_deltas::{EyeOffsets, MOTOR_LEVEL_TYPES, eye_delta_correction};
use headcal_core::export::{CalibWarning, NeckJoints, icub_calib};
use std::process::ExitCode;

pub(super) fn eyes(
    args: &IcubArgs,
    facts: &IcubFacts,
    offsets_deg: [f64; 3],
) -> anyhow::Result<ExitCode> {
    if facts.motor.kind == MotorKind::Can {
        bail!(
            "a CAN head ({} at {}): its calibrator does not apply calibrationDelta and headcal \
             does not yet export the eyes to a CAN board's Zeros; edit the eyes' Zeros by hand",
            facts.motor.boards[0].value,
            facts.motor.boards[0].at
        );
    }
    let eyes = facts
        .eyes()
        .with_context(|| format!("reading the eyes of {}", facts.root.display()))?;
    let [t, v, g] = offsets_deg.map(f64::to_radians);
    let offsets = EyeOffsets {
        tilt: t,
        version: v,
        vergence: g,
    };
    let correction = eye_delta_correction(offsets, &eyes.calibration)?;
    let calib = facts.root.join(&facts.calibrator.file);
    let original =
        std::fs::read_to_string(&calib).with_context(|| format!("reading {}", calib.display()))?;
    let joints = NeckJoints {
        indices: eyes.indices,
        signs: [1.0; 3],
        require_head: !args.any_device,
    };
    let patch = icub_calib::patch_calibration_delta(&original, correction, &joints)
        .with_context(|| format!("patching {}", calib.display()))?;
    for w in &patch.warnings {
        // The eye motors' type (5) was checked by the eyes' own rules.
        let checked = matches!(w, CalibWarning::UncheckedType { calibration_type, .. }
            if calibration_type.parse::<u8>().is_ok_and(|k| MOTOR_LEVEL_TYPES.contains(&k)));
        if !checked {
            eprintln!("warning: {w}");
        }
    }
    eprintln!(
        "{}: calibrationDelta (line {}), degrees; the eyes' offsets {:+.3} {:+.3} {:+.3} \
         (tilt, version, vergence){}:",
        calib.display(),
        patch.line,
        offsets_deg[0],
        offsets_deg[1],
        offsets_deg[2],
        eyes.coupling_at
            .as_ref()
            .map_or(String::new(), |at| format!(
                ", the eye motors coupled as {at}"
            ))
    );
    let kinds = eyes.calibration.types;
    for (k, name) in ["eyes tilt   ", "eye motor 4 ", "eye motor 5 "]
        .iter()
        .enumerate()
    {
        let name = if MOTOR_LEVEL_TYPES.contains(&kinds[k]) {
            *name
        } else {
            ["eyes tilt   ", "eyes version", "eyes verg.  "][k]
        };
        eprintln!(
            "  {name} [{}] {:>9} -> {:<9} ({:+.3})",
            eyes.indices[k], patch.old_tokens[k], patch.new_tokens[k], patch.correction_deg[k]
        );
    }
    let diff = patch.diff(&original, &calib.display().to_string());
    emit(args, &calib, &patch.text, &diff)?;
    Ok(ExitCode::SUCCESS)
}
