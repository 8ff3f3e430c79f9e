//! The head's motor control as the robot declares it: the wrapper
//! (`wrappers/motorControl/head-mc_wrapper.xml`, its port), the remapper it attaches to
//! (`head-mc_remapper.xml`: which board's joints make the head part's), the boards'
//! devices (`hardware/motorControl/*.xml`: `embObjMotionControl` on an Ethernet iCub,
//! `canmotioncontrol`, icub-main's `CanBusMotionControl`, on a CAN one), the joints'
//! names (`AxisName`, in the mechanicals a device includes) and, on CAN, each board's
//! `Zeros`.

use super::error::IcubConfigError;
use super::xml::{Device, Origin, Param, Reader};
use super::{Fact, MotorKind};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// One joint of the head part, in the part's order.
#[derive(Clone, Debug, PartialEq)]
pub struct PartJoint {
    /// Its `AxisName` (without quotes), or `None` where the board's file gives none.
    pub name: Option<String>,
    /// The board device it belongs to.
    pub device: String,
    /// Its index on that board.
    pub local: usize,
    /// Where its name (or, without one, its board's mapping) is written.
    pub at: Origin,
    /// The board's software limits (`LIMITS` `jntPosMin`, `jntPosMax`, degrees of the
    /// robot's readings), with where `jntPosMin` is.
    pub limits: Option<Fact<[f64; 2]>>,
}

/// A CAN board's `Zeros`: the param, its file and line, its values (degrees).
#[derive(Clone, Debug, PartialEq)]
pub struct BoardZeros {
    /// The board device's name.
    pub device: String,
    /// The param as read (its file is the one to patch).
    pub param: Param,
    /// Its values.
    pub values: Vec<f64>,
}

/// A board's coupling of motors into joints (`COUPLINGS` `matrixM2J`, in the mechanicals
/// its device includes): joints = M2J · motors, in the board's joint order.
#[derive(Clone, Debug, PartialEq)]
pub struct Coupling {
    /// The board device's name.
    pub device: String,
    /// The square matrix, row by row.
    pub m2j: Vec<Vec<f64>>,
    /// Where it is written.
    pub at: Origin,
}

/// What the motor-control files say.
#[derive(Clone, Debug, PartialEq)]
pub struct MotorFacts {
    /// The head's control board port (the wrapper's `name`, e.g. `/icub/head`).
    pub port: Fact<String>,
    /// The device the wrapper attaches to (the remapper, or a board).
    pub attached: Fact<String>,
    /// The boards' device types.
    pub boards: Vec<Fact<String>>,
    /// Ethernet or CAN, from the boards' types.
    pub kind: MotorKind,
    /// The part's joints in order.
    pub joints: Vec<PartJoint>,
    /// CAN: each board's `Zeros`.
    pub zeros: Vec<BoardZeros>,
    /// Each board's `matrixM2J`, where its files give one.
    pub couplings: Vec<Coupling>,
}

const ETH: &[&str] = &["embObjMotionControl"];
const CAN: &[&str] = &["canmotioncontrol", "CanBusMotionControl"];

/// Reads the head's motor control; `included` are the main file's includes (preferred when
/// two files define a device of the same name).
pub fn read(r: &Reader, included: &[(PathBuf, Origin)]) -> Result<MotorFacts, IcubConfigError> {
    let wrapper_path = r.root.join("wrappers/motorControl/head-mc_wrapper.xml");
    let wrapper = r.device(&wrapper_path, "the head's control board wrapper")?;
    let name = wrapper.param("", "name").ok_or_else(|| {
        no_value(
            &wrapper.at,
            "the wrapper has no <param name=\"name\"> (its port)",
        )
    })?;
    let port = Fact {
        value: name.text.clone(),
        at: name.at.clone(),
    };
    let (_, target, target_at) = wrapper.attached.first().cloned().ok_or_else(|| {
        no_value(
            &wrapper.at,
            "the wrapper attaches to nothing (no <action phase=\"startup\" type=\"attach\">)",
        )
    })?;
    let mut boards = board_devices(r, included, true)?;
    let wanted = |m: &Option<Device>| -> Vec<String> {
        match m.as_ref().filter(|m| m.name == target) {
            Some(m) => m.attached.iter().map(|(_, d, _)| d.clone()).collect(),
            None => vec![target.clone()],
        }
    };
    let remapper_path = r.root.join("wrappers/motorControl/head-mc_remapper.xml");
    // The part's joints: through the remapper, or one board attached directly.
    let mut joints = Vec::new();
    let mut used: Vec<&Device> = Vec::new();
    let remapper = if remapper_path.is_file() {
        Some(r.device(&remapper_path, "the head's control board remapper")?)
    } else {
        None
    };
    if wanted(&remapper).iter().any(|n| !boards.contains_key(n)) {
        // A board whose file is not named head*: every motor-control file, those that
        // cannot be read (another part's) left out.
        boards = board_devices(r, included, false)?;
    }
    match remapper.filter(|m| m.name == target) {
        Some(m) => {
            if m.networks.is_empty() {
                return Err(no_value(
                    &m.at,
                    "the remapper has no <paramlist name=\"networks\">",
                ));
            }
            for (key, range, at) in &m.networks {
                let [p0, p1, d0, d1] = four(range, at)?;
                let Some((_, board, battach)) = m.attached.iter().find(|(k, _, _)| k == key) else {
                    return Err(no_value(
                        at,
                        &format!("the remapper's network {key} is attached to no device"),
                    ));
                };
                let dev = lookup(&boards, board, battach)?;
                if p1 < p0 || d1 < d0 || p1 - p0 != d1 - d0 || p0 != joints.len() {
                    return Err(IcubConfigError::BadValue {
                        file: at.file.clone(),
                        line: at.line,
                        what: format!(
                            "network {key} maps part joints {p0}..{p1} onto board joints \
                             {d0}..{d1}: headcal reads consecutive, equal-length ranges in order"
                        ),
                    });
                }
                joints.extend(board_joints(dev, d0..=d1));
                used.push(dev);
            }
        }
        None => {
            let dev = lookup(&boards, &target, &target_at)?;
            let n = dev
                .param("GENERAL", "Joints")
                .and_then(|p| p.text.trim().parse::<usize>().ok())
                .ok_or_else(|| no_value(&dev.at, "GENERAL has no Joints"))?;
            joints.extend(board_joints(dev, 0..=n.saturating_sub(1)));
            used.push(dev);
        }
    }
    let kinds: Vec<Fact<String>> = used
        .iter()
        .map(|d| Fact {
            value: d.kind.clone(),
            at: d.at.clone(),
        })
        .collect();
    let kind = motor_kind(&kinds)?;
    let couplings = used
        .iter()
        .filter_map(|d| coupling(d).transpose())
        .collect::<Result<_, _>>()?;
    let zeros = if kind == MotorKind::Can {
        used.iter().map(|d| zeros(d)).collect::<Result<_, _>>()?
    } else {
        Vec::new()
    };
    Ok(MotorFacts {
        port,
        attached: Fact {
            value: target,
            at: target_at,
        },
        boards: kinds,
        kind,
        joints,
        zeros,
        couplings,
    })
}

/// A board's `matrixM2J`, checked square and the size of its `Joints`.
fn coupling(dev: &Device) -> Result<Option<Coupling>, IcubConfigError> {
    let Some(p) = dev.param("COUPLINGS", "matrixM2J") else {
        return Ok(None);
    };
    let bad = |what: String| IcubConfigError::BadValue {
        file: p.at.file.clone(),
        line: p.at.line,
        what,
    };
    let m2j = headcal_core::export::eye_deltas::parse_matrix(&p.text)
        .map_err(|e| bad(format!("matrixM2J: {e}")))?;
    let joints = dev
        .param("GENERAL", "Joints")
        .and_then(|j| j.text.trim().parse::<usize>().ok());
    if let Some(n) = joints
        && n != m2j.len()
    {
        return Err(bad(format!(
            "matrixM2J is {0} x {0} for the board's {n} joints",
            m2j.len()
        )));
    }
    Ok(Some(Coupling {
        device: dev.name.clone(),
        m2j,
        at: p.at.clone(),
    }))
}

fn no_value(at: &Origin, what: &str) -> IcubConfigError {
    IcubConfigError::NoValue {
        file: at.file.clone(),
        line: at.line,
        what: what.to_string(),
    }
}

/// `( 0 1 0 1 )` -> `[0, 1, 0, 1]`.
fn four(text: &str, at: &Origin) -> Result<[usize; 4], IcubConfigError> {
    let v: Vec<usize> = text
        .trim()
        .trim_start_matches('(')
        .trim_end_matches(')')
        .split_whitespace()
        .map(|t| t.parse::<usize>())
        .collect::<Result<_, _>>()
        .unwrap_or_default();
    v.try_into().map_err(|_| IcubConfigError::BadValue {
        file: at.file.clone(),
        line: at.line,
        what: format!("a network's range is four whole numbers \"( p0 p1 b0 b1 )\", not {text:?}"),
    })
}

/// Every device of the motor-control files: the main file's includes under
/// `hardware/motorControl/` first, then every file of that folder.
/// With `head_only`, only the files named `head*` (their errors count); else every file,
/// skipping those that cannot be read.
fn board_devices(
    r: &Reader,
    included: &[(PathBuf, Origin)],
    head_only: bool,
) -> Result<BTreeMap<String, Vec<(bool, Device)>>, IcubConfigError> {
    let folder = r.root.join("hardware/motorControl");
    let is_head = |p: &std::path::Path| {
        !head_only
            || p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("head"))
    };
    let mut files: Vec<(bool, PathBuf)> = included
        .iter()
        .filter(|(p, _)| p.starts_with("hardware/motorControl") && is_head(p))
        .map(|(p, _)| (true, r.root.join(p)))
        .collect();
    if let Ok(entries) = std::fs::read_dir(&folder) {
        let mut more: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "xml") && is_head(p))
            .filter(|p| !files.iter().any(|(_, f)| f == p))
            .collect();
        more.sort();
        files.extend(more.into_iter().map(|p| (false, p)));
    }
    let mut out: BTreeMap<String, Vec<(bool, Device)>> = BTreeMap::new();
    for (inc, f) in files {
        if !f.is_file() {
            continue;
        }
        let devices = match r.devices(&f, "a motor-control file") {
            Ok(d) => d,
            Err(_) if !head_only => continue,
            Err(e) => return Err(e),
        };
        for d in devices {
            out.entry(d.name.clone()).or_default().push((inc, d));
        }
    }
    Ok(out)
}

/// The device named `name`: the one the main file includes when several share the name.
fn lookup<'a>(
    boards: &'a BTreeMap<String, Vec<(bool, Device)>>,
    name: &str,
    asked_at: &Origin,
) -> Result<&'a Device, IcubConfigError> {
    let found = boards.get(name).map(Vec::as_slice).unwrap_or(&[]);
    let included: Vec<&Device> = found.iter().filter(|(i, _)| *i).map(|(_, d)| d).collect();
    match (included.as_slice(), found) {
        ([one], _) => Ok(one),
        ([], [(_, one)]) => Ok(one),
        ([], []) => Err(IcubConfigError::NoValue {
            file: asked_at.file.clone(),
            line: asked_at.line,
            what: format!(
                "attaches to device {name:?}, which no file of hardware/motorControl/ defines"
            ),
        }),
        _ => {
            let a = &found[0].1.at;
            let b = &found[1].1.at;
            Err(IcubConfigError::Contradiction {
                file: a.file.clone(),
                line: a.line,
                other: b.file.clone(),
                other_line: b.line,
                what: format!("both define device {name:?} and the main file does not pick one"),
            })
        }
    }
}

fn board_joints(dev: &Device, range: std::ops::RangeInclusive<usize>) -> Vec<PartJoint> {
    let names = dev.param("GENERAL", "AxisName");
    let (lo, hi) = (
        dev.param("LIMITS", "jntPosMin"),
        dev.param("LIMITS", "jntPosMax"),
    );
    let num = |p: Option<&Param>, l: usize| {
        p.and_then(|p| p.tokens().get(l).and_then(|t| t.parse::<f64>().ok()))
            .filter(|v| v.is_finite())
    };
    range
        .map(|l| PartJoint {
            name: names.and_then(|p| p.tokens().get(l).cloned()),
            device: dev.name.clone(),
            local: l,
            at: names.map_or(dev.at.clone(), |p| p.at.clone()),
            limits: match (num(lo, l), num(hi, l), lo) {
                (Some(a), Some(b), Some(p)) if a < b => Some(Fact {
                    value: [a, b],
                    at: p.at.clone(),
                }),
                _ => None,
            },
        })
        .collect()
}

fn motor_kind(boards: &[Fact<String>]) -> Result<MotorKind, IcubConfigError> {
    let kind_of = |k: &str| {
        if ETH.contains(&k) {
            Some(MotorKind::Eth)
        } else if CAN.iter().any(|c| c.eq_ignore_ascii_case(k)) {
            Some(MotorKind::Can)
        } else {
            None
        }
    };
    let first = &boards[0];
    let kind = kind_of(&first.value).ok_or_else(|| IcubConfigError::BadValue {
        file: first.at.file.clone(),
        line: first.at.line,
        what: format!(
            "the head's board is a {:?} device: headcal knows embObjMotionControl (Ethernet) \
             and canmotioncontrol (CAN)",
            first.value
        ),
    })?;
    if let Some(other) = boards.iter().find(|b| kind_of(&b.value) != Some(kind)) {
        return Err(IcubConfigError::Contradiction {
            file: first.at.file.clone(),
            line: first.at.line,
            other: other.at.file.clone(),
            other_line: other.at.line,
            what: format!(
                "the head's boards are {:?} and {:?}: one part, two kinds of motor control",
                first.value, other.value
            ),
        });
    }
    Ok(kind)
}

/// A CAN board's `Zeros`, found by following its includes; checked against `Joints` and
/// `AxisMap` (headcal writes a column per board joint, so the map must be the identity).
fn zeros(dev: &Device) -> Result<BoardZeros, IcubConfigError> {
    let found = dev.params_named("GENERAL", "Zeros");
    let param = match found.as_slice() {
        [one] => (*one).clone(),
        [] => {
            return Err(no_value(
                &dev.at,
                &format!(
                    "the CAN board {:?} has no <param name=\"Zeros\"> in its GENERAL group, \
                     here or in the files it includes",
                    dev.name
                ),
            ));
        }
        [a, b, ..] => {
            return Err(IcubConfigError::Contradiction {
                file: a.at.file.clone(),
                line: a.at.line,
                other: b.at.file.clone(),
                other_line: b.at.line,
                what: format!("board {:?} has two Zeros", dev.name),
            });
        }
    };
    let values = param.numbers()?;
    let bad = |what: String| IcubConfigError::BadValue {
        file: param.at.file.clone(),
        line: param.at.line,
        what,
    };
    if let Some(j) = dev.param("GENERAL", "Joints")
        && let Ok(n) = j.text.trim().parse::<usize>()
        && n != values.len()
    {
        return Err(bad(format!(
            "Zeros has {} values but Joints ({}) says {n}",
            values.len(),
            j.at
        )));
    }
    if let Some(map) = dev.param("GENERAL", "AxisMap") {
        let identity = map
            .tokens()
            .iter()
            .enumerate()
            .all(|(i, t)| t.parse::<usize>() == Ok(i));
        if !identity {
            return Err(bad(format!(
                "AxisMap ({}) is not 0 1 2 …: headcal does not reorder Zeros' columns",
                map.at
            )));
        }
    }
    Ok(BoardZeros {
        device: dev.name.clone(),
        param,
        values,
    })
}
