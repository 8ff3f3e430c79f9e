//! Reading yarprobotinterface's XML as it does: a `<device>` (or a main file's `<robot>`)
//! with `<param>`s, `<group>`s, `<paramlist>`s and `<action>`s, and `xi:include`s whose
//! file's root element's children count as if written where the include stands (the
//! mechanicals and electronics files are `<params>` included into a device). DOCTYPE
//! declarations are allowed (internal entities are expanded); comments do not count.

use super::error::IcubConfigError;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// Where a value was written: a file (relative to the robot's folder when inside it) and a
/// 1-based line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Origin {
    /// The file.
    pub file: PathBuf,
    /// The line.
    pub line: usize,
}

impl std::fmt::Display for Origin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.file.display(), self.line)
    }
}

/// A `<param name="…">` with its text, the groups it sits in (`"SERVICE/SETTINGS"`, `""`
/// at the device's top level) and where it is.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// The groups' names from the device down, joined with `/`.
    pub group: String,
    /// The param's name.
    pub name: String,
    /// Its text, trimmed.
    pub text: String,
    /// Where it is written.
    pub at: Origin,
}

impl Param {
    /// The text split on whitespace, quotes around a token removed (`"neck_pitch"`).
    pub fn tokens(&self) -> Vec<String> {
        self.text
            .split_whitespace()
            .map(|t| t.trim_matches('"').to_string())
            .collect()
    }

    /// The values as numbers, or an error naming the token.
    pub fn numbers(&self) -> Result<Vec<f64>, IcubConfigError> {
        self.tokens()
            .iter()
            .map(|t| {
                t.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| IcubConfigError::BadValue {
                        file: self.at.file.clone(),
                        line: self.at.line,
                        what: format!("{}: {t:?} is not a number", self.name),
                    })
            })
            .collect()
    }
}

/// One `<device>` as yarprobotinterface would see it, includes followed.
#[derive(Clone, Debug, PartialEq)]
pub struct Device {
    /// Its `name` attribute.
    pub name: String,
    /// Its `type` attribute (the YARP device: `embObjMotionControl`, `canmotioncontrol`…).
    pub kind: String,
    /// Where its `<device>` tag is.
    pub at: Origin,
    /// Every param, in document order, includes inlined.
    pub params: Vec<Param>,
    /// `<paramlist name="networks">` outside actions: (element name, text, where).
    pub networks: Vec<(String, String, Origin)>,
    /// What its startup actions attach to or target: `<param name="device">`,
    /// `<param name="target">` and the elements of a `networks` paramlist inside an action:
    /// (the param's or element's name, the device named, where).
    pub attached: Vec<(String, String, Origin)>,
}

impl Device {
    /// The first param named `name` in `group`.
    pub fn param(&self, group: &str, name: &str) -> Option<&Param> {
        self.params
            .iter()
            .find(|p| p.group == group && p.name == name)
    }

    /// Every param named `name` in `group` (more than one is a contradiction).
    pub fn params_named(&self, group: &str, name: &str) -> Vec<&Param> {
        self.params
            .iter()
            .filter(|p| p.group == group && p.name == name)
            .collect()
    }
}

/// A main file's `<robot>`: its attributes and the files its `<devices>` include.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotFile {
    /// `name`, where it is.
    pub name: Option<(String, Origin)>,
    /// `portprefix`, where it is.
    pub portprefix: Option<(String, Origin)>,
    /// The files included (relative to the robot's folder), with where each include is.
    pub includes: Vec<(PathBuf, Origin)>,
}

/// Reads files relative to the robot's folder and shows paths relative to it.
pub struct Reader {
    /// The robot's folder.
    pub root: PathBuf,
}

const MAX_DEPTH: usize = 8;

impl Reader {
    /// The path as shown in messages: relative to the robot's folder when inside it.
    pub fn shown(&self, path: &Path) -> PathBuf {
        path.strip_prefix(&self.root)
            .map(Path::to_path_buf)
            .unwrap_or_else(|_| path.to_path_buf())
    }

    fn read(&self, path: &Path, what: &'static str) -> Result<String, IcubConfigError> {
        std::fs::read_to_string(path).map_err(|e| IcubConfigError::Missing {
            file: self.shown(path),
            what,
            reason: e.to_string(),
        })
    }

    /// The devices a file defines (its root `<device>`, or those under `<devices>`).
    pub fn devices(&self, path: &Path, what: &'static str) -> Result<Vec<Device>, IcubConfigError> {
        let text = self.read(path, what)?;
        let text = prepared(&text, &self.shown(path))?;
        let doc = parse(&text, &self.shown(path))?;
        let mut out = Vec::new();
        for node in doc.descendants().filter(|n| n.has_tag_name("device")) {
            let mut device = Device {
                name: node.attribute("name").unwrap_or("").trim().to_string(),
                kind: node.attribute("type").unwrap_or("").trim().to_string(),
                at: self.origin(&doc, node, path),
                params: Vec::new(),
                networks: Vec::new(),
                attached: Vec::new(),
            };
            self.walk(&doc, node, path, "", false, 0, &mut device)?;
            out.push(device);
        }
        Ok(out)
    }

    /// The one device a file defines; an error naming the file otherwise.
    pub fn device(&self, path: &Path, what: &'static str) -> Result<Device, IcubConfigError> {
        let mut devices = self.devices(path, what)?;
        match devices.len() {
            1 => Ok(devices.remove(0)),
            n => Err(IcubConfigError::NoValue {
                file: self.shown(path),
                line: 0,
                what: format!("{what}: expected one <device>, found {n}"),
            }),
        }
    }

    /// A main file's `<robot>` element.
    pub fn robot(&self, path: &Path) -> Result<RobotFile, IcubConfigError> {
        let text = self.read(path, "the robot's main file")?;
        let text = prepared(&text, &self.shown(path))?;
        let doc = parse(&text, &self.shown(path))?;
        let root = doc.root_element();
        if !root.has_tag_name("robot") {
            return Err(IcubConfigError::NoValue {
                file: self.shown(path),
                line: self.origin(&doc, root, path).line,
                what: format!(
                    "the main file's root element is <{}>, not <robot>",
                    root.tag_name().name()
                ),
            });
        }
        let at = self.origin(&doc, root, path);
        let attr = |k: &str| {
            root.attribute(k)
                .map(|v| (v.trim().to_string(), at.clone()))
        };
        let dir = path.parent().unwrap_or(&self.root);
        let includes = root
            .descendants()
            .filter(|n| n.is_element() && n.tag_name().name() == "include")
            .filter_map(|n| {
                let href = n.attribute("href")?;
                Some((
                    self.shown(&normalise(&dir.join(href))),
                    self.origin(&doc, n, path),
                ))
            })
            .collect();
        Ok(RobotFile {
            name: attr("name"),
            portprefix: attr("portprefix"),
            includes,
        })
    }

    fn origin(&self, doc: &roxmltree::Document, node: roxmltree::Node, path: &Path) -> Origin {
        Origin {
            file: self.shown(path),
            line: doc.text_pos_at(node.range().start).row as usize,
        }
    }

    /// Collects the params under `node` into `device`, following includes.
    #[allow(clippy::too_many_arguments)]
    fn walk(
        &self,
        doc: &roxmltree::Document,
        node: roxmltree::Node,
        path: &Path,
        group: &str,
        in_action: bool,
        depth: usize,
        device: &mut Device,
    ) -> Result<(), IcubConfigError> {
        for child in node.children().filter(|c| c.is_element()) {
            let name = child.attribute("name").unwrap_or("").trim();
            match child.tag_name().name() {
                "param" if in_action => {
                    if matches!(name, "device" | "target") {
                        let text = child.text().unwrap_or("").trim().to_string();
                        let at = self.origin(doc, child, path);
                        device.attached.push((name.to_string(), text, at));
                    }
                }
                "param" => device.params.push(Param {
                    group: group.to_string(),
                    name: name.to_string(),
                    text: all_text(child).trim().to_string(),
                    at: self.origin(doc, child, path),
                }),
                "group" => {
                    let inner = if group.is_empty() {
                        name.to_string()
                    } else {
                        format!("{group}/{name}")
                    };
                    self.walk(doc, child, path, &inner, in_action, depth, device)?;
                }
                "paramlist" if name == "networks" => {
                    for elem in child.children().filter(|c| c.has_tag_name("elem")) {
                        let text = elem.text().unwrap_or("").trim().to_string();
                        let at = self.origin(doc, elem, path);
                        let key = elem.attribute("name").unwrap_or("").trim().to_string();
                        if in_action {
                            device.attached.push((key, text, at));
                        } else {
                            device.networks.push((key, text, at));
                        }
                    }
                }
                "action" => {
                    let startup = child.attribute("phase") == Some("startup");
                    if startup {
                        self.walk(doc, child, path, group, true, depth, device)?;
                    }
                }
                "include" => {
                    let Some(href) = child.attribute("href") else {
                        continue;
                    };
                    let at = self.origin(doc, child, path);
                    if depth >= MAX_DEPTH {
                        return Err(IcubConfigError::BadValue {
                            file: at.file,
                            line: at.line,
                            what: format!("includes nested deeper than {MAX_DEPTH}: a cycle?"),
                        });
                    }
                    let dir = path.parent().unwrap_or(&self.root);
                    let target = normalise(&dir.join(href));
                    let text =
                        std::fs::read_to_string(&target).map_err(|e| IcubConfigError::Missing {
                            file: self.shown(&target),
                            what: "a file that a device includes",
                            reason: format!("{e} (included at {at})"),
                        })?;
                    let text = prepared(&text, &self.shown(&target))?;
                    let inner = parse(&text, &self.shown(&target))?;
                    self.walk(
                        &inner,
                        inner.root_element(),
                        &target,
                        group,
                        in_action,
                        depth + 1,
                        device,
                    )?;
                }
                _ => {}
            }
        }
        Ok(())
    }
}

/// The text of an element and its descendants (a param's value may span lines).
fn all_text(node: roxmltree::Node) -> String {
    node.descendants()
        .filter(|n| n.is_text())
        .filter_map(|n| n.text())
        .collect::<Vec<_>>()
        .join(" ")
}

/// `a/b/../c` -> `a/c` (without touching the file system: the files may not all exist).
pub fn normalise(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir => {
                if !out.pop() {
                    out.push("..");
                }
            }
            other => out.push(other),
        }
    }
    out
}

fn options<'a>() -> roxmltree::ParsingOptions<'a> {
    roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    }
}

/// The text as the reader parses it: as written when it is XML roxmltree reads, else as
/// TinyXML (yarprobotinterface's reader, which is lenient) would read it, on the same
/// lines: an `xi:` prefix never declared, an XML declaration after blank lines.
fn prepared<'a>(text: &'a str, shown: &Path) -> Result<Cow<'a, str>, IcubConfigError> {
    let first = match roxmltree::Document::parse_with_options(text, options()) {
        Ok(_) => return Ok(Cow::Borrowed(text)),
        Err(e) => e,
    };
    let lenient = tinyxml_like(text);
    if lenient != text && roxmltree::Document::parse_with_options(&lenient, options()).is_ok() {
        return Ok(Cow::Owned(lenient));
    }
    Err(IcubConfigError::Xml {
        file: shown.to_path_buf(),
        line: first.pos().row as usize,
        reason: first.to_string(),
    })
}

fn parse<'a>(text: &'a str, shown: &Path) -> Result<roxmltree::Document<'a>, IcubConfigError> {
    roxmltree::Document::parse_with_options(text, options()).map_err(|e| IcubConfigError::Xml {
        file: shown.to_path_buf(),
        line: e.pos().row as usize,
        reason: e.to_string(),
    })
}

/// `text` with what TinyXML tolerates made strict, on the same lines: an XML declaration
/// not at the start blanked out, an undeclared `xi` prefix declared on the root element.
fn tinyxml_like(text: &str) -> String {
    let mut out = text.to_string();
    if let Some(at) = out.find("<?xml")
        && at > 0
        && let Some(len) = out[at..].find("?>")
    {
        let blank = " ".repeat(len + 2);
        out.replace_range(at..at + len + 2, &blank);
    }
    if out.contains("<xi:") && !out.contains("xmlns:xi") {
        let bytes = out.as_bytes();
        let mut i = 0;
        while let Some(off) = out[i..].find('<') {
            let at = i + off;
            if bytes.get(at + 1).is_some_and(|b| b.is_ascii_alphabetic()) {
                let name_end = out[at + 1..]
                    .find(|c: char| c.is_ascii_whitespace() || c == '>' || c == '/')
                    .map_or(out.len(), |n| at + 1 + n);
                out.insert_str(name_end, " xmlns:xi=\"http://www.w3.org/2001/XInclude\"");
                break;
            }
            i = at + 1;
        }
    }
    out
}
