//! Finding a robot's URDF in the icub-models package (robotology/icub-models): installed,
//! it is `share/iCub/robots/<robot>/model.urdf`; the PyPI wheel (3.2.0) holds the same under
//! `icub_models-3.2.0.data/data/share/iCub/robots`. The robot's own folder is chosen when
//! there is one of its name, else its head's generation (`iCubGazeboV2_5`, `V2_6`, `V2_7`)
//! from `head_version` in the robot's `iKinGazeCtrl.ini`.

use super::error::IcubConfigError;
use super::xml::Origin;
use std::path::{Path, PathBuf};

/// The robots' folder inside the unpacked icub-models 3.2.0 wheel.
pub const WHEEL_ROBOTS: &str = "icub_models-3.2.0.data/data/share/iCub/robots";

/// Where a URDF was found, and why that one.
#[derive(Clone, Debug, PartialEq)]
pub struct FoundModel {
    /// The `model.urdf`.
    pub path: PathBuf,
    /// Why this folder: the robot's own name, or its generation and where that was read.
    pub why: String,
}

/// The folders that hold the robots' model folders, in the order searched:
/// `$HEADCAL_ICUB_MODELS` (an unpacked wheel, or a `robots` folder itself), the cache that
/// scripts/setup.sh fills (`${XDG_CACHE_HOME:-~/.cache}/headcal/icub-models-3.2.0`), and
/// every `YARP_DATA_DIRS` entry's `robots` (the robotology superbuild lists
/// `<prefix>/share/iCub` there).
pub fn search_dirs() -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Some(d) = std::env::var_os("HEADCAL_ICUB_MODELS") {
        let d = PathBuf::from(d);
        out.push(d.join(WHEEL_ROBOTS));
        out.push(d.join("robots"));
        out.push(d);
    }
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".cache")));
    if let Some(c) = cache {
        out.push(c.join("headcal/icub-models-3.2.0").join(WHEEL_ROBOTS));
    }
    if let Some(dirs) = std::env::var_os("YARP_DATA_DIRS") {
        for d in std::env::split_paths(&dirs) {
            out.push(d.join("robots"));
        }
    }
    out
}

/// The icub-models folder of a head generation (`v2.7` -> `iCubGazeboV2_7`), for the
/// generations the package models.
pub fn generation_folder(head_version: &str) -> Option<&'static str> {
    match head_version.trim().trim_start_matches(['v', 'V']) {
        "2.5" => Some("iCubGazeboV2_5"),
        "2.6" => Some("iCubGazeboV2_6"),
        "2.7" => Some("iCubGazeboV2_7"),
        _ => None,
    }
}

/// The robot's URDF in `dirs`: its own folder, else its generation's.
pub fn find(
    robot: &str,
    head_version: Option<&(String, Origin)>,
    dirs: &[PathBuf],
) -> Result<FoundModel, IcubConfigError> {
    let in_dirs = |folder: &str| {
        dirs.iter()
            .map(|d| d.join(folder).join("model.urdf"))
            .find(|p| p.is_file())
    };
    if let Some(path) = in_dirs(robot) {
        return Ok(FoundModel {
            path,
            why: format!("the icub-models folder named after the robot, {robot}"),
        });
    }
    let why = match head_version {
        Some((v, at)) => match generation_folder(v) {
            Some(folder) => match in_dirs(folder) {
                Some(path) => {
                    return Ok(FoundModel {
                        path,
                        why: format!(
                            "no icub-models folder {robot}; head_version {v} ({at}) picks {folder}"
                        ),
                    });
                }
                None => format!("no folder {robot} nor {folder} (head_version {v}, {at})"),
            },
            None => format!(
                "no folder {robot}, and head_version {v} ({at}) is not a generation icub-models \
                 models (v2.5, v2.6, v2.7)"
            ),
        },
        None => format!(
            "no folder {robot}, and no head_version in iKinGazeCtrl.ini to pick a generation"
        ),
    };
    let looked: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
    Err(IcubConfigError::NoModel {
        robot: robot.to_string(),
        why,
        looked: if looked.is_empty() {
            "nowhere (HEADCAL_ICUB_MODELS, HOME and YARP_DATA_DIRS are unset)".into()
        } else {
            looked.join(", ")
        },
    })
}

/// `head_version` in the robot's `iKinGazeCtrl.ini`, with where it is.
pub fn head_version(root: &Path) -> Option<(String, Origin)> {
    let text = std::fs::read_to_string(root.join("iKinGazeCtrl.ini")).ok()?;
    text.lines().enumerate().find_map(|(i, l)| {
        let mut it = l.split_whitespace();
        (it.next() == Some("head_version")).then(|| {
            (
                it.next().unwrap_or("").to_string(),
                Origin {
                    file: PathBuf::from("iKinGazeCtrl.ini"),
                    line: i + 1,
                },
            )
        })
    })
}
