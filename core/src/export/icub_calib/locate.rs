//! Finding `calibrationDelta` in a calibrator file: the param inside the `CALIBRATION`
//! group of a `parametricCalibratorEth` device, with its values' byte ranges.

use super::{CALIBRATOR, IcubCalibError};
use crate::export::xml_scan::{self, Item, line_of, tokens};
use std::ops::Range;

/// The calibrator's values as the file holds them.
pub(super) struct Found {
    /// Start of the `<param name="calibrationDelta">` tag.
    pub param_at: usize,
    /// Byte range of each value of `calibrationDelta`.
    pub delta: Vec<Range<usize>>,
    /// `calibrationType` per joint, where the group gives it.
    pub types: Vec<String>,
    /// `GENERAL` / `joints`, where given.
    pub joints: Option<usize>,
}

/// One open element while scanning, with the attributes that matter here.
struct Open<'a> {
    name: &'a str,
    attr_name: Option<&'a str>,
    at: usize,
}

/// A `<param>` inside a `<group>` of a device, as scanned.
struct Param<'a> {
    device: usize,
    group: &'a str,
    key: &'a str,
    at: usize,
    values: Vec<Range<usize>>,
    plain: bool,
}

/// A `<device>`: its type, its names and where it starts.
struct Device<'a> {
    kind: &'a str,
    name: &'a str,
    at: usize,
}

pub(super) fn find(text: &str, require_head: bool) -> Result<Found, IcubCalibError> {
    let events = xml_scan::scan(text).map_err(|e| IcubCalibError::MalformedXml {
        line: e.line,
        reason: e.reason,
    })?;
    let mut stack: Vec<Open> = Vec::new();
    let mut devices: Vec<Device> = Vec::new();
    let mut params: Vec<Param> = Vec::new();
    // The param being read: index into `params`, and the stack depth it opened at.
    let mut reading: Option<(usize, usize)> = None;
    for e in &events {
        match &e.item {
            Item::Open { name, attrs, empty } => {
                let attr = |k: &str| attrs.iter().find(|(a, _)| *a == k).map(|(_, v)| *v);
                if let Some((p, _)) = reading {
                    params[p].plain = false;
                }
                if *name == "device" {
                    devices.push(Device {
                        kind: attr("type").unwrap_or(""),
                        name: attr("name").unwrap_or(""),
                        at: e.at,
                    });
                }
                if *name == "param"
                    && !*empty
                    && reading.is_none()
                    && let (Some(parent), Some(key)) = (stack.last(), attr("name"))
                    && parent.name == "group"
                    && let Some(device) = innermost_device(&stack, &devices)
                {
                    params.push(Param {
                        device,
                        group: parent.attr_name.unwrap_or(""),
                        key,
                        at: e.at,
                        values: Vec::new(),
                        plain: true,
                    });
                    reading = Some((params.len() - 1, stack.len()));
                }
                if !*empty {
                    stack.push(Open {
                        name,
                        attr_name: attr("name"),
                        at: e.at,
                    });
                }
            }
            Item::Close { .. } => {
                stack.pop();
                if let Some((_, depth)) = reading
                    && stack.len() == depth
                {
                    reading = None;
                }
            }
            Item::Text { range } => {
                if let Some((p, _)) = reading {
                    params[p].values.extend(tokens(text, range.clone()));
                }
            }
            Item::Cdata => {
                if let Some((p, _)) = reading {
                    params[p].plain = false;
                }
            }
        }
    }
    let calibrators: Vec<usize> = (0..devices.len())
        .filter(|&d| devices[d].kind == CALIBRATOR)
        .collect();
    let Some(&first) = calibrators.first() else {
        let found: Vec<String> = devices.iter().map(|d| format!("\"{}\"", d.kind)).collect();
        return Err(IcubCalibError::NoCalibrator {
            found: if found.is_empty() {
                "none".into()
            } else {
                found.join(", ")
            },
        });
    };
    let of = |d: usize, group: &str, key: &str| -> Vec<&Param> {
        params
            .iter()
            .filter(|p| p.device == d && p.group == group && p.key == key)
            .collect()
    };
    let deltas: Vec<(usize, &Param)> = calibrators
        .iter()
        .flat_map(|&d| {
            of(d, "CALIBRATION", "calibrationDelta")
                .into_iter()
                .map(move |p| (d, p))
        })
        .collect();
    let (device, delta) = match deltas.as_slice() {
        [] => {
            return Err(IcubCalibError::NoCalibrationDelta {
                line: line_of(text, devices[first].at),
            });
        }
        [one] => *one,
        many => {
            return Err(IcubCalibError::Ambiguous {
                lines: many.iter().map(|(_, p)| line_of(text, p.at)).collect(),
            });
        }
    };
    if !delta.plain {
        return Err(IcubCalibError::NotPlainText {
            line: line_of(text, delta.at),
        });
    }
    let device_name = of(device, "GENERAL", "deviceName")
        .first()
        .and_then(|p| p.values.first())
        .map_or("", |r| &text[r.clone()]);
    let d = &devices[device];
    let is_head = |s: &str| s.to_ascii_lowercase().contains("head");
    if require_head && !is_head(d.name) && !is_head(device_name) {
        return Err(IcubCalibError::NotTheHead {
            line: line_of(text, d.at),
            name: if device_name.is_empty() {
                d.name.to_string()
            } else {
                format!("{} / {device_name}", d.name)
            },
        });
    }
    let types = of(device, "CALIBRATION", "calibrationType")
        .first()
        .map(|p| {
            p.values
                .iter()
                .map(|r| text[r.clone()].to_string())
                .collect()
        })
        .unwrap_or_default();
    let joints = of(device, "GENERAL", "joints")
        .first()
        .filter(|p| p.values.len() == 1)
        .and_then(|p| text[p.values[0].clone()].parse().ok());
    Ok(Found {
        param_at: delta.at,
        delta: delta.values.clone(),
        types,
        joints,
    })
}

/// Index in `devices` of the innermost `<device>` open on the stack, if any.
fn innermost_device(stack: &[Open], devices: &[Device]) -> Option<usize> {
    let at = stack.iter().rev().find(|o| o.name == "device")?.at;
    devices.iter().rposition(|d| d.at == at)
}
