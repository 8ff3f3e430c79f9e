//! The robot's own `icubEyes.ini` (robots-configuration): each camera's intrinsics
//! (`[CAMERA_CALIBRATION_LEFT]` / `_RIGHT`) and the calibration board
//! (`[CAMERA_CALIBRATION_CONFIGURATION_LEFT]` / `_RIGHT`).
//!
//! The layout is YARP's configuration text: `[GROUP]` lines, then `key value` lines; `//`
//! and `#` start comments. Every error names the file, the group and the key.

use super::camera::Intrinsics;
use super::chain::Eye;
use std::collections::BTreeMap;

/// The checkerboard the robot's own camera calibration uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoardSpec {
    /// Inner corners along the board's x (`numPatternInnerCornersX`).
    pub inner_x: usize,
    /// Inner corners along the board's y (`numPatternInnerCornersY`).
    pub inner_y: usize,
    /// Side of one square (m); the file's `patternSquareSideLength` is in millimetres.
    pub square: f64,
}

impl BoardSpec {
    /// The iCub's board: 8 × 6 inner corners, 25 mm squares (`iCubGenova11/icubEyes.ini`).
    pub fn icub() -> Self {
        BoardSpec {
            inner_x: 8,
            inner_y: 6,
            square: 0.025,
        }
    }

    /// The number of inner corners.
    pub fn corners(&self) -> usize {
        self.inner_x * self.inner_y
    }

    /// Inner corner `(i, j)` in the board frame: x along the rows, y down the columns, the
    /// board's plane z = 0, origin at corner (0, 0) (m).
    pub fn corner(&self, i: usize, j: usize) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::new(i as f64 * self.square, j as f64 * self.square, 0.0)
    }

    /// Every inner corner, row by row (`j` major, `i` minor).
    pub fn points(&self) -> Vec<nalgebra::Vector3<f64>> {
        (0..self.inner_y)
            .flat_map(|j| (0..self.inner_x).map(move |i| (i, j)))
            .map(|(i, j)| self.corner(i, j))
            .collect()
    }
}

/// What `icubEyes.ini` says about both cameras.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyesConfig {
    /// The left camera.
    pub left: Intrinsics,
    /// The right camera.
    pub right: Intrinsics,
    /// The board of `[CAMERA_CALIBRATION_CONFIGURATION_LEFT]` (and `_RIGHT`, which must agree),
    /// or `None` when the file has no such group (some robots' files, e.g. iCubTokyo01's).
    pub board: Option<BoardSpec>,
}

impl EyesConfig {
    /// One eye's intrinsics.
    pub fn camera(&self, eye: Eye) -> &Intrinsics {
        match eye {
            Eye::Left => &self.left,
            Eye::Right => &self.right,
        }
    }
}

/// Why a camera file was refused. All of these describe the file, not a bug of the caller.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IniError {
    /// A group the calibration needs is absent.
    #[error("{file}: no group [{group}]")]
    MissingGroup {
        /// The file.
        file: String,
        /// The group.
        group: String,
    },
    /// A key the calibration needs is absent from its group.
    #[error("{file}: [{group}] has no key {key}")]
    MissingKey {
        /// The file.
        file: String,
        /// The group.
        group: String,
        /// The key.
        key: String,
    },
    /// A value is not a number of the kind needed.
    #[error("{file}: [{group}] {key} = {value:?} is not {expected}")]
    BadValue {
        /// The file.
        file: String,
        /// The group.
        group: String,
        /// The key.
        key: String,
        /// The text found.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
    /// A key is given twice in one group with different values.
    #[error("{file}: [{group}] {key} is given twice ({first:?}, then {second:?})")]
    Duplicate {
        /// The file.
        file: String,
        /// The group.
        group: String,
        /// The key.
        key: String,
        /// The first value.
        first: String,
        /// The second value.
        second: String,
    },
    /// Values that cannot all hold (e.g. the two boards differ, the principal point is
    /// outside the image, a projection other than a pinhole).
    #[error("{file}: {what}")]
    Contradictory {
        /// The file.
        file: String,
        /// What contradicts what.
        what: String,
    },
}

type Groups = BTreeMap<String, BTreeMap<String, String>>;

fn strip_comment(line: &str) -> &str {
    let mut end = line.len();
    if let Some(i) = line.find("//") {
        end = end.min(i);
    }
    if let Some(i) = line.find('#') {
        end = end.min(i);
    }
    line[..end].trim()
}

fn groups(file: &str, text: &str) -> Result<Groups, IniError> {
    let mut out: Groups = BTreeMap::new();
    let mut current = String::new();
    for raw in text.lines() {
        let line = strip_comment(raw);
        if line.is_empty() {
            continue;
        }
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            current = name.trim().to_string();
            out.entry(current.clone()).or_default();
            continue;
        }
        let (key, value) = match line.split_once(char::is_whitespace) {
            Some((k, v)) => (k, v.trim()),
            None => (line, ""),
        };
        let group = out.entry(current.clone()).or_default();
        if let Some(first) = group.get(key) {
            if first != value {
                return Err(IniError::Duplicate {
                    file: file.into(),
                    group: current.clone(),
                    key: key.into(),
                    first: first.clone(),
                    second: value.into(),
                });
            }
        }
        group.insert(key.to_string(), value.to_string());
    }
    Ok(out)
}

struct Group<'a> {
    file: &'a str,
    name: &'a str,
    keys: &'a BTreeMap<String, String>,
}

impl<'a> Group<'a> {
    fn find(file: &'a str, groups: &'a Groups, name: &'a str) -> Result<Self, IniError> {
        let keys = groups.get(name).ok_or_else(|| IniError::MissingGroup {
            file: file.into(),
            group: name.into(),
        })?;
        Ok(Group { file, name, keys })
    }

    fn text(&self, key: &str) -> Result<&'a str, IniError> {
        self.keys
            .get(key)
            .map(String::as_str)
            .ok_or_else(|| IniError::MissingKey {
                file: self.file.into(),
                group: self.name.into(),
                key: key.into(),
            })
    }

    fn bad(&self, key: &str, value: &str, expected: &'static str) -> IniError {
        IniError::BadValue {
            file: self.file.into(),
            group: self.name.into(),
            key: key.into(),
            value: value.into(),
            expected,
        }
    }

    fn real(&self, key: &str) -> Result<f64, IniError> {
        let t = self.text(key)?;
        t.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.bad(key, t, "a finite number"))
    }

    fn positive(&self, key: &str) -> Result<f64, IniError> {
        let t = self.text(key)?;
        t.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v > 0.0)
            .ok_or_else(|| self.bad(key, t, "a positive number"))
    }

    fn count(&self, key: &str) -> Result<usize, IniError> {
        let t = self.text(key)?;
        t.parse::<usize>()
            .ok()
            .filter(|v| *v >= 2)
            .ok_or_else(|| self.bad(key, t, "a whole number of at least 2"))
    }
}

fn intrinsics(file: &str, g: &Groups, name: &str) -> Result<Intrinsics, IniError> {
    let g = Group::find(file, g, name)?;
    if let Some(p) = g.keys.get("projection") {
        if p != "pinhole" {
            return Err(IniError::Contradictory {
                file: file.into(),
                what: format!("[{name}] projection is {p:?}; only pinhole is modelled"),
            });
        }
    }
    let size = |key: &str| -> Result<u32, IniError> {
        let t = g.text(key)?;
        t.parse::<u32>()
            .ok()
            .filter(|v| *v > 0)
            .ok_or_else(|| g.bad(key, t, "a positive whole number of pixels"))
    };
    let c = Intrinsics {
        width: size("w")?,
        height: size("h")?,
        fx: g.positive("fx")?,
        fy: g.positive("fy")?,
        cx: g.real("cx")?,
        cy: g.real("cy")?,
        k1: g.real("k1")?,
        k2: g.real("k2")?,
        p1: g.real("p1")?,
        p2: g.real("p2")?,
    };
    if !(0.0..c.width as f64).contains(&c.cx) || !(0.0..c.height as f64).contains(&c.cy) {
        return Err(IniError::Contradictory {
            file: file.into(),
            what: format!(
                "[{name}] principal point ({}, {}) is outside the {}x{} image",
                c.cx, c.cy, c.width, c.height
            ),
        });
    }
    Ok(c)
}

fn board(file: &str, g: &Groups, name: &str) -> Result<BoardSpec, IniError> {
    let g = Group::find(file, g, name)?;
    Ok(BoardSpec {
        inner_x: g.count("numPatternInnerCornersX")?,
        inner_y: g.count("numPatternInnerCornersY")?,
        square: g.positive("patternSquareSideLength")? / 1000.0,
    })
}

/// Reads `icubEyes.ini`'s text; `file` names it in errors.
pub fn parse_eyes_ini(file: &str, text: &str) -> Result<EyesConfig, IniError> {
    let g = groups(file, text)?;
    let left = intrinsics(file, &g, "CAMERA_CALIBRATION_LEFT")?;
    let right = intrinsics(file, &g, "CAMERA_CALIBRATION_RIGHT")?;
    let optional = |name: &str| match g.contains_key(name) {
        true => board(file, &g, name).map(Some),
        false => Ok(None),
    };
    let board_left = optional("CAMERA_CALIBRATION_CONFIGURATION_LEFT")?;
    let board_right = optional("CAMERA_CALIBRATION_CONFIGURATION_RIGHT")?;
    if let (Some(board_left), Some(board_right)) = (board_left, board_right)
        && board_left != board_right
    {
        return Err(IniError::Contradictory {
            file: file.into(),
            what: format!(
                "the left board ({}x{}, {} mm) and the right board ({}x{}, {} mm) differ",
                board_left.inner_x,
                board_left.inner_y,
                board_left.square * 1000.0,
                board_right.inner_x,
                board_right.inner_y,
                board_right.square * 1000.0
            ),
        });
    }
    Ok(EyesConfig {
        left,
        right,
        board: board_left.or(board_right),
    })
}
