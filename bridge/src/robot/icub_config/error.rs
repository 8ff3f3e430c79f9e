//! Why a robot's robots-configuration folder could not be read: each error names the file
//! (relative to the robot's folder where it is inside it) and, where it has one, the line.

use std::path::PathBuf;

/// Why `--icub-config` (or `icub_config` in robot.toml) was refused.
#[derive(Debug, thiserror::Error)]
pub enum IcubConfigError {
    /// The folder itself is not there.
    #[error(
        "{path}: not a folder; give the robot's folder of robots-configuration (e.g. \
         robots-configuration/iCubGenova11) or its main file (icub_all.xml)"
    )]
    NotAFolder {
        /// The path given.
        path: PathBuf,
    },
    /// A file the reader needs is missing (or could not be read).
    #[error("{file}: {what}: {reason}")]
    Missing {
        /// The file looked for.
        file: PathBuf,
        /// What it would have told.
        what: &'static str,
        /// The I/O error, or why no such file was found.
        reason: String,
    },
    /// A file is not XML that the reader understands.
    #[error("{file}, line {line}: not XML yarprobotinterface reads: {reason}")]
    Xml {
        /// The file.
        file: PathBuf,
        /// Its 1-based line.
        line: usize,
        /// What the XML reader said.
        reason: String,
    },
    /// A file lacks a value the reader needs.
    #[error("{file}{}: {what}", line_suffix(*line))]
    NoValue {
        /// The file.
        file: PathBuf,
        /// The line of the element that should hold it (0: the file as a whole).
        line: usize,
        /// What is missing, in words.
        what: String,
    },
    /// A value that cannot be what it claims (not a number, a count that does not match).
    #[error("{file}, line {line}: {what}")]
    BadValue {
        /// The file.
        file: PathBuf,
        /// Its 1-based line.
        line: usize,
        /// What is wrong.
        what: String,
    },
    /// Two files that say different things.
    #[error("{file}, line {line} contradicts {other}, line {other_line}: {what}")]
    Contradiction {
        /// The first file.
        file: PathBuf,
        /// Its line.
        line: usize,
        /// The other file.
        other: PathBuf,
        /// Its line.
        other_line: usize,
        /// What disagrees.
        what: String,
    },
    /// No URDF of this robot was found.
    #[error(
        "no URDF for robot {robot}: {why}; looked in {looked}. Give `[model] urdf = \
         \"…/model.urdf\"` in robot.toml (or `--urdf` to `headcal model`), or install the \
         icub-models package (scripts/setup.sh caches it; HEADCAL_ICUB_MODELS names an \
         unpacked copy; YARP_DATA_DIRS is searched for share/iCub/robots)"
    )]
    NoModel {
        /// The robot's name.
        robot: String,
        /// Why none fitted (no folder of that name, no generation).
        why: String,
        /// Where it looked.
        looked: String,
    },
}

fn line_suffix(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(", line {line}")
    }
}
