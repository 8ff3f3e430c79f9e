//! For the tests that read the official iCub models (core/tests/icub_models.rs,
//! bridge/tests/urdf.rs, bridge/tests/yarp_serve.rs): where the models are, and a plain
//! forward kinematics of a URDF's joint tree that shares nothing with `headcal_core::urdf`.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The robots' folders inside the unpacked `icub-models` 3.2.0 wheel.
pub const ROBOTS: &str = "icub_models-3.2.0.data/data/share/iCub/robots";

/// The unpacked wheel's folder, or `None` (after saying why) when the tests may skip.
pub fn models_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("HEADCAL_ICUB_MODELS") {
        Some(d) => PathBuf::from(d),
        None => {
            let cache = std::env::var_os("XDG_CACHE_HOME")
                .map(PathBuf::from)
                .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".cache")))
                .unwrap_or_else(|| PathBuf::from(".cache"));
            cache.join("headcal/icub-models-3.2.0")
        }
    };
    if dir.join(ROBOTS).is_dir() {
        return Some(dir);
    }
    let why = format!(
        "the official iCub models are not at {} (run scripts/setup.sh, or set HEADCAL_ICUB_MODELS)",
        dir.join(ROBOTS).display()
    );
    if std::env::var("HEADCAL_E2E_REQUIRED").as_deref() == Ok("1") {
        panic!("{why}");
    }
    eprintln!("skipped: {why}");
    None
}

/// Every `model.urdf` with its robot's folder name.
pub fn models(dir: &Path) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = std::fs::read_dir(dir.join(ROBOTS))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("model.urdf").is_file())
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read_to_string(p.join("model.urdf")).unwrap())
        })
        .collect();
    out.sort();
    out
}

/// Plain forward kinematics of a URDF's joint tree: the rotation of `link` in the root
/// frame with the given joint angles (others at zero).
pub struct PlainFk {
    /// The joint above each child link.
    parent: BTreeMap<String, Above>,
}

/// A joint as the plain kinematics needs it.
struct Above {
    parent: String,
    rpy: [f64; 3],
    axis: [f64; 3],
    name: String,
    moves: bool,
}

fn three(s: Option<&str>, default: [f64; 3]) -> [f64; 3] {
    match s {
        None => default,
        Some(s) => {
            let v: Vec<f64> = s.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        }
    }
}

impl PlainFk {
    /// Reads a URDF's joints (panics on a malformed one: the tests read official files).
    pub fn new(text: &str) -> Self {
        let doc = roxmltree::Document::parse(text).unwrap();
        let mut parent = BTreeMap::new();
        for j in doc
            .root_element()
            .children()
            .filter(|n| n.has_tag_name("joint"))
        {
            let el = |t: &str| j.children().find(|c| c.has_tag_name(t));
            let origin = el("origin");
            parent.insert(
                el("child").unwrap().attribute("link").unwrap().to_string(),
                Above {
                    parent: el("parent").unwrap().attribute("link").unwrap().to_string(),
                    rpy: three(origin.and_then(|o| o.attribute("rpy")), [0.0; 3]),
                    axis: three(el("axis").and_then(|a| a.attribute("xyz")), [1.0, 0.0, 0.0]),
                    name: j.attribute("name").unwrap().to_string(),
                    moves: matches!(j.attribute("type"), Some("revolute" | "continuous")),
                },
            );
        }
        PlainFk { parent }
    }

    /// Whether some joint has `link` as its child.
    pub fn has(&self, link: &str) -> bool {
        self.parent.contains_key(link)
    }

    /// Whether the URDF has a joint called `name`.
    pub fn has_joint(&self, name: &str) -> bool {
        self.parent.values().any(|v| v.name == name)
    }

    /// The rotation of `link` in the root frame, with `angles` (radians) on the joints
    /// they name and every other joint at zero.
    pub fn rotation(&self, link: &str, angles: &BTreeMap<&str, f64>) -> Matrix3<f64> {
        let mut r = Rotation3::identity();
        let mut at = link.to_string();
        while let Some(j) = self.parent.get(&at) {
            let origin = Rotation3::from_euler_angles(j.rpy[0], j.rpy[1], j.rpy[2]);
            let q = if j.moves {
                angles.get(j.name.as_str()).copied().unwrap_or(0.0)
            } else {
                0.0
            };
            let joint = Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::from(j.axis)), q);
            r = origin * joint * r;
            at = j.parent.clone();
        }
        r.into_inner()
    }
}
