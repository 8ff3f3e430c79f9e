//! A CAN iCub's joint zeros, patched with headcal's result.
//!
//! On a CAN head the calibrator (`parametricCalibrator`) does not apply `calibrationDelta`
//! or `calibrationZero`: it reads only `calibrationType`, `calibration1..3` and the
//! startup rows (robotology/icub-main,
//! `src/libraries/icubmod/parametricCalibrator/parametricCalibrator.cpp`, `open`, lines
//! 171-209). The zero is the motion control's: `CanBusMotionControl` reads `GENERAL`
//! `Zeros` (one value per board joint, degrees) next to `Encoder` (ticks per degree)
//! (icub-main, `src/libraries/icubmod/canBusMotionControl/CanBusMotionControl.cpp`, lines
//! 1312-1352) and hands both to YARP's encoder helpers (same file, line 2518:
//! `ImplementEncodersTimed::initialize(…, _angleToEncoder, _zeros)`), where every reading is
//! `encoder / angleToEncoder - zero` and every command `(angle + zero) * angleToEncoder`
//! (robotology/yarp, `src/libYARP_dev/src/yarp/dev/ControlBoardHelper.cpp`, `posE2A` and
//! `posA2E`, lines 376-399). So, in degrees whatever the encoder's sign, raising a joint's
//! `Zeros` by `d` lowers every reading of it by `d`: the same rule as `calibrationDelta`
//! ([`super::icub_calib`]), and the same correction, `-sign * theta0`.
//!
//! The param sits in the `GENERAL` group of the board's device, written in the device's own
//! file or, usually, in the mechanicals file it includes
//! (`hardware/mechanicals/head-cfw2_can0-mec.xml`); the caller finds which file.

use super::diff::unified_diff;
use super::icub_calib::LARGE_CORRECTION_DEG;
use super::rewrite::rewrite;
use super::xml_scan::{self, Item, line_of, tokens};
use std::ops::Range;

/// Why a `Zeros` row was not patched. Nothing is written in any of these cases.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CanZerosError {
    /// The file is not XML.
    #[error("malformed XML, line {line}: {reason}")]
    MalformedXml {
        /// The 1-based line where reading failed.
        line: usize,
        /// What the XML reader said.
        reason: String,
    },
    /// No `<param name="Zeros">` in a `GENERAL` group.
    #[error("no <param name=\"Zeros\"> in a <group name=\"GENERAL\"> in this file")]
    NoZeros,
    /// More than one: which the board reads is not for headcal to guess.
    #[error("Zeros appears more than once (lines {lines:?}): keep one")]
    Ambiguous {
        /// Each candidate's line.
        lines: Vec<usize>,
    },
    /// Markup or CDATA inside the values.
    #[error("Zeros on line {line} holds markup, not only numbers")]
    NotPlainText {
        /// The values' line.
        line: usize,
    },
    /// A value that is not a finite number.
    #[error("Zeros on line {line}: \"{token}\" is not a number")]
    NotANumber {
        /// The line.
        line: usize,
        /// The token as written.
        token: String,
    },
    /// A column past the row's end, or the same column twice.
    #[error("Zeros on line {line} has {found} values; cannot change columns {columns:?}")]
    BadColumns {
        /// The values' line.
        line: usize,
        /// How many values it holds.
        found: usize,
        /// The columns asked for.
        columns: Vec<usize>,
    },
    /// A correction that is not finite.
    #[error("a correction is not a finite number")]
    NotFinite,
}

/// The patched file and what changed.
#[derive(Clone, Debug, PartialEq)]
pub struct ZerosPatch {
    /// The whole file, only the chosen values of `Zeros` changed.
    pub text: String,
    /// 1-based line of the values.
    pub line: usize,
    /// Per change, in the order given: column, value before, value after (degrees).
    pub changes: Vec<(usize, f64, f64)>,
    /// The tokens before and after, in the same order.
    pub tokens: Vec<(String, String)>,
    /// Columns whose correction is over [`LARGE_CORRECTION_DEG`].
    pub large: Vec<usize>,
}

impl ZerosPatch {
    /// A unified diff from `original` to the patched file.
    pub fn diff(&self, original: &str, label: &str) -> String {
        unified_diff(original, &self.text, label, &format!("{label} (headcal)"))
    }
}

/// Adds each `(column, correction_deg)` to that column of the file's `GENERAL` `Zeros`,
/// written in the row's style; every other byte of `text` is kept.
pub fn patch_zeros(text: &str, changes: &[(usize, f64)]) -> Result<ZerosPatch, CanZerosError> {
    if changes.iter().any(|(_, c)| !c.is_finite()) {
        return Err(CanZerosError::NotFinite);
    }
    let (at, row) = find(text)?;
    let line = line_of(text, row.first().map_or(at, |r| r.start));
    let columns: Vec<usize> = changes.iter().map(|(c, _)| *c).collect();
    let distinct = columns
        .iter()
        .enumerate()
        .all(|(i, c)| !columns[..i].contains(c));
    if !distinct || columns.iter().any(|&c| c >= row.len()) {
        return Err(CanZerosError::BadColumns {
            line,
            found: row.len(),
            columns,
        });
    }
    for r in &row {
        let token = &text[r.clone()];
        if !token.parse::<f64>().is_ok_and(f64::is_finite) {
            return Err(CanZerosError::NotANumber {
                line: line_of(text, r.start),
                token: token.to_string(),
            });
        }
    }
    let r = rewrite(text, &row, changes);
    Ok(ZerosPatch {
        line,
        changes: (0..changes.len())
            .map(|k| (changes[k].0, r.old[k], r.new[k]))
            .collect(),
        tokens: r
            .old_tokens
            .iter()
            .cloned()
            .zip(r.new_tokens.iter().cloned())
            .collect(),
        large: changes
            .iter()
            .filter(|(_, c)| c.abs() > LARGE_CORRECTION_DEG)
            .map(|(c, _)| *c)
            .collect(),
        text: r.text,
    })
}

/// The one `Zeros` param of a `GENERAL` group: where its tag starts and its tokens.
fn find(text: &str) -> Result<(usize, Vec<Range<usize>>), CanZerosError> {
    let events = xml_scan::scan(text).map_err(|e| CanZerosError::MalformedXml {
        line: e.line,
        reason: e.reason,
    })?;
    // (element name, its name attribute) of each open element.
    let mut stack: Vec<(&str, Option<&str>)> = Vec::new();
    let mut found: Vec<(usize, Vec<Range<usize>>, bool)> = Vec::new();
    let mut reading: Option<usize> = None;
    for e in &events {
        match &e.item {
            Item::Open { name, attrs, empty } => {
                let attr = attrs
                    .iter()
                    .find(|(k, _)| *k == "name")
                    .map(|(_, v)| v.trim());
                if reading.is_some()
                    && let Some(f) = found.last_mut()
                {
                    f.2 = false;
                }
                if *name == "param"
                    && attr == Some("Zeros")
                    && stack.last() == Some(&("group", Some("GENERAL")))
                {
                    found.push((e.at, Vec::new(), true));
                    if !*empty {
                        reading = Some(stack.len() + 1);
                    }
                }
                if !*empty {
                    stack.push((name, attr));
                }
            }
            Item::Close { .. } => {
                if reading == Some(stack.len()) {
                    reading = None;
                }
                stack.pop();
            }
            Item::Text { range } => {
                if reading.is_some()
                    && let Some(f) = found.last_mut()
                {
                    f.1.extend(tokens(text, range.clone()));
                }
            }
            Item::Cdata => {
                if reading.is_some()
                    && let Some(f) = found.last_mut()
                {
                    f.2 = false;
                }
            }
        }
    }
    match found.len() {
        0 => Err(CanZerosError::NoZeros),
        1 => {
            let (at, row, plain) = found.remove(0);
            if plain {
                Ok((at, row))
            } else {
                Err(CanZerosError::NotPlainText {
                    line: line_of(text, at),
                })
            }
        }
        _ => Err(CanZerosError::Ambiguous {
            lines: found.iter().map(|f| line_of(text, f.0)).collect(),
        }),
    }
}

#[cfg(test)]
mod tests;
