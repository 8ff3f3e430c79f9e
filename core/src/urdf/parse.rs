//! Reading a URDF's links and joints (`roxmltree`), and checking that they form a tree.

use super::UrdfError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// A URDF joint's type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// Turns about its axis between `<limit lower upper>`.
    Revolute,
    /// Turns about its axis without limits.
    Continuous,
    /// Slides along its axis (metres).
    Prismatic,
    /// Does not move: a rigid link between its parent and child.
    Fixed,
    /// Moves freely in all six degrees of freedom.
    Floating,
    /// Moves in the plane normal to its axis.
    Planar,
}

impl JointKind {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "revolute" => JointKind::Revolute,
            "continuous" => JointKind::Continuous,
            "prismatic" => JointKind::Prismatic,
            "fixed" => JointKind::Fixed,
            "floating" => JointKind::Floating,
            "planar" => JointKind::Planar,
            _ => return None,
        })
    }

    /// Whether the joint turns about its axis (revolute or continuous).
    pub fn is_rotation(self) -> bool {
        matches!(self, JointKind::Revolute | JointKind::Continuous)
    }
}

impl fmt::Display for JointKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Fixed => "fixed",
            JointKind::Floating => "floating",
            JointKind::Planar => "planar",
        })
    }
}

/// A joint's `<limit>`: radians and rad/s for a revolute joint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct UrdfLimit {
    /// The lower limit (radians; metres for a prismatic joint; 0 when not written).
    pub lower: f64,
    /// The upper limit (radians; metres for a prismatic joint; 0 when not written).
    pub upper: f64,
    /// The joint's velocity limit, when given (often a placeholder such as 100 or 50000).
    pub velocity: Option<f64>,
}

/// One `<joint>`.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfJoint {
    /// The `name` attribute.
    pub name: String,
    /// The `type` attribute.
    pub kind: JointKind,
    /// The `<parent link>`: the link it hangs from.
    pub parent: String,
    /// The `<child link>`: the link it moves.
    pub child: String,
    /// `<origin rpy>` (radians).
    pub rpy: [f64; 3],
    /// `<origin xyz>` (metres); unused by the rotation-only chain, kept for completeness.
    pub xyz: [f64; 3],
    /// `<axis xyz>` in the joint frame, as written (default `1 0 0`).
    pub axis: [f64; 3],
    /// The `<limit>`, when given.
    pub limit: Option<UrdfLimit>,
}

/// A parsed URDF: its links and joints, checked to form a tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Urdf {
    /// The `<robot name>`.
    pub name: String,
    links: Vec<String>,
    joints: Vec<UrdfJoint>,
    /// Index of the joint whose child is each link.
    parent_of: BTreeMap<String, usize>,
    by_name: BTreeMap<String, usize>,
}

fn numbers<const N: usize>(
    element: &str,
    attribute: &'static str,
    value: &str,
) -> Result<[f64; N], UrdfError> {
    let bad = || UrdfError::BadNumber {
        element: element.to_string(),
        attribute,
        value: value.to_string(),
        expected: if N == 1 {
            "a finite number"
        } else {
            "three finite numbers"
        },
    };
    let v: Vec<f64> = value
        .split_whitespace()
        .map(|s| s.parse::<f64>().ok().filter(|x| x.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(bad)?;
    v.try_into().map_err(|_| bad())
}

fn child<'a>(node: roxmltree::Node<'a, 'a>, tag: &str) -> Option<roxmltree::Node<'a, 'a>> {
    node.children()
        .find(|c| c.is_element() && c.tag_name().name() == tag)
}

fn parse_joint(node: roxmltree::Node) -> Result<UrdfJoint, UrdfError> {
    let name = node
        .attribute("name")
        .ok_or_else(|| UrdfError::Missing {
            element: "a <joint>".into(),
            what: "name attribute".into(),
        })?
        .to_string();
    let element = format!("joint {name:?}");
    let kind_text = node.attribute("type").ok_or_else(|| UrdfError::Missing {
        element: element.clone(),
        what: "type attribute".into(),
    })?;
    let kind = JointKind::parse(kind_text).ok_or_else(|| UrdfError::UnknownJointType {
        joint: name.clone(),
        kind: kind_text.to_string(),
    })?;
    let link_of = |tag: &str| {
        child(node, tag)
            .and_then(|c| c.attribute("link"))
            .map(str::to_string)
            .ok_or_else(|| UrdfError::Missing {
                element: element.clone(),
                what: format!("<{tag} link=\"…\"/>"),
            })
    };
    let parent = link_of("parent")?;
    let child_link = link_of("child")?;
    let origin = child(node, "origin");
    let rpy = match origin.and_then(|o| o.attribute("rpy")) {
        Some(v) => numbers::<3>(&element, "rpy", v)?,
        None => [0.0; 3],
    };
    let xyz = match origin.and_then(|o| o.attribute("xyz")) {
        Some(v) => numbers::<3>(&element, "xyz", v)?,
        None => [0.0; 3],
    };
    let axis = match child(node, "axis").and_then(|a| a.attribute("xyz")) {
        Some(v) => numbers::<3>(&element, "axis xyz", v)?,
        None => [1.0, 0.0, 0.0],
    };
    let limit = match child(node, "limit") {
        None => None,
        Some(l) => {
            let get = |attr: &'static str| -> Result<Option<f64>, UrdfError> {
                l.attribute(attr)
                    .map(|v| numbers::<1>(&element, attr, v).map(|[x]| x))
                    .transpose()
            };
            Some(UrdfLimit {
                lower: get("lower")?.unwrap_or(0.0),
                upper: get("upper")?.unwrap_or(0.0),
                velocity: get("velocity")?,
            })
        }
    };
    Ok(UrdfJoint {
        name,
        kind,
        parent,
        child: child_link,
        rpy,
        xyz,
        axis,
        limit,
    })
}

impl Urdf {
    /// Reads a URDF's text: its `<link>`s and `<joint>`s (everything else is ignored), and
    /// checks that the joints name defined links and form a tree.
    pub fn parse(text: &str) -> Result<Urdf, UrdfError> {
        let doc = roxmltree::Document::parse(text).map_err(|e| UrdfError::Xml(e.to_string()))?;
        let robot = doc.root_element();
        if robot.tag_name().name() != "robot" {
            return Err(UrdfError::NotARobot(robot.tag_name().name().to_string()));
        }
        let mut links = Vec::new();
        let mut link_set = BTreeMap::new();
        let mut joints = Vec::new();
        let mut by_name = BTreeMap::new();
        for node in robot.children().filter(|n| n.is_element()) {
            match node.tag_name().name() {
                "link" => {
                    let name = node.attribute("name").ok_or_else(|| UrdfError::Missing {
                        element: "a <link>".into(),
                        what: "name attribute".into(),
                    })?;
                    if link_set.insert(name.to_string(), links.len()).is_some() {
                        return Err(UrdfError::Duplicate {
                            kind: "link",
                            name: name.to_string(),
                        });
                    }
                    links.push(name.to_string());
                }
                "joint" => {
                    let j = parse_joint(node)?;
                    if by_name.insert(j.name.clone(), joints.len()).is_some() {
                        return Err(UrdfError::Duplicate {
                            kind: "joint",
                            name: j.name,
                        });
                    }
                    joints.push(j);
                }
                _ => {}
            }
        }
        let mut parent_of: BTreeMap<String, usize> = BTreeMap::new();
        for (i, j) in joints.iter().enumerate() {
            for (link, role) in [(&j.parent, "parent"), (&j.child, "child")] {
                if !link_set.contains_key(link) {
                    return Err(UrdfError::UndefinedLink {
                        joint: j.name.clone(),
                        link: link.clone(),
                        role,
                    });
                }
            }
            if let Some(&first) = parent_of.get(&j.child) {
                return Err(UrdfError::TwoParents {
                    link: j.child.clone(),
                    first: joints[first].name.clone(),
                    second: j.name.clone(),
                });
            }
            parent_of.insert(j.child.clone(), i);
        }
        let urdf = Urdf {
            name: robot.attribute("name").unwrap_or_default().to_string(),
            links,
            joints,
            parent_of,
            by_name,
        };
        urdf.check_acyclic()?;
        Ok(urdf)
    }

    /// Every link reaches a root going up: with one parent per link, the only way not to is
    /// a loop.
    fn check_acyclic(&self) -> Result<(), UrdfError> {
        let mut done: BTreeMap<&str, bool> = BTreeMap::new();
        for start in &self.links {
            let mut path: Vec<&str> = Vec::new();
            let mut link = start.as_str();
            loop {
                if done.contains_key(link) {
                    break;
                }
                if let Some(at) = path.iter().position(|&l| l == link) {
                    return Err(UrdfError::Cycle(
                        path[at..].iter().map(|s| s.to_string()).collect(),
                    ));
                }
                path.push(link);
                match self.parent_joint(link) {
                    Some(j) => link = j.parent.as_str(),
                    None => break,
                }
            }
            for l in path {
                done.insert(l, true);
            }
        }
        Ok(())
    }

    /// The link names, in file order.
    pub fn links(&self) -> &[String] {
        &self.links
    }

    /// The joints, in file order.
    pub fn joints(&self) -> &[UrdfJoint] {
        &self.joints
    }

    /// The joint named `name`.
    pub fn joint(&self, name: &str) -> Option<&UrdfJoint> {
        self.by_name.get(name).map(|&i| &self.joints[i])
    }

    /// Whether a link named `name` exists.
    pub fn has_link(&self, name: &str) -> bool {
        self.links.iter().any(|l| l == name)
    }

    /// The joint whose child is `link` (none for a root).
    pub fn parent_joint(&self, link: &str) -> Option<&UrdfJoint> {
        self.parent_of.get(link).map(|&i| &self.joints[i])
    }

    /// The joints from the root down to `link`, root first, and the root's name.
    pub fn path_from_root(&self, link: &str) -> (String, Vec<&UrdfJoint>) {
        let mut path = Vec::new();
        let mut at = link;
        while let Some(j) = self.parent_joint(at) {
            path.push(j);
            at = &j.parent;
        }
        path.reverse();
        (at.to_string(), path)
    }
}
