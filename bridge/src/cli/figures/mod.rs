//! The figures of `headcal experiment paper --figures DIR` and `headcal experiment basin
//! --figures DIR`: SVG files drawn by `headcal-plots` (the console's charts), each with a
//! PNG copy rendered by `resvg`. Every figure has a title, labelled axes with units, a
//! legend and a caption with the command and seed that made it.

pub mod basin;
pub mod paper;
pub mod png;

use anyhow::Context;
use headcal_plots::Figure;
use std::path::{Path, PathBuf};

/// Writes figures into one folder.
pub struct Writer {
    dir: PathBuf,
    renderer: Option<png::Renderer>,
    /// The files written so far, in order.
    pub written: Vec<PathBuf>,
}

impl Writer {
    /// A writer into `dir` (created if missing); `png` also renders a PNG of each figure.
    pub fn new(dir: &Path, png: bool) -> anyhow::Result<Writer> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating the figures folder {}", dir.display()))?;
        Ok(Writer {
            dir: dir.to_path_buf(),
            renderer: png.then(png::Renderer::with_system_fonts),
            written: Vec::new(),
        })
    }

    /// Writes `name.svg` (and `name.png`).
    pub fn figure(&mut self, name: &str, figure: &Figure) -> anyhow::Result<()> {
        let svg = figure.to_svg();
        self.file(&format!("{name}.svg"), svg.as_bytes())?;
        if let Some(r) = &self.renderer {
            let png = r
                .png(&svg, 2.0)
                .with_context(|| format!("rendering {name}.png"))?;
            self.file(&format!("{name}.png"), &png)?;
        }
        Ok(())
    }

    /// Writes the data behind a figure as JSON (`name.json`).
    pub fn data(&mut self, name: &str, value: &impl serde::Serialize) -> anyhow::Result<()> {
        let text = serde_json::to_string(value).context("serialising a figure's data")?;
        self.file(&format!("{name}.json"), text.as_bytes())
    }

    fn file(&mut self, name: &str, bytes: &[u8]) -> anyhow::Result<()> {
        let path = self.dir.join(name);
        std::fs::write(&path, bytes).with_context(|| format!("writing {}", path.display()))?;
        self.written.push(path);
        Ok(())
    }

    /// Tells stderr what was written (one line), or nothing when nothing was.
    pub fn report(&self) {
        if let Some(first) = self.written.first() {
            eprintln!(
                "figures: {} files in {} ({} …)",
                self.written.len(),
                self.dir.display(),
                first.file_name().map_or("".into(), |n| n.to_string_lossy())
            );
        }
    }
}

/// A caption's last sentence: the command (with its seed) that made the figure.
pub fn made_by(command: &str) -> String {
    format!(
        "Made by `{command}` (headcal {}).",
        env!("CARGO_PKG_VERSION")
    )
}

/// A start configuration as the paper writes it: `(π/6, π/12)`, or radians.
pub fn config_label(tilt: f64, swing: f64) -> String {
    let f = |v: f64| {
        let k = std::f64::consts::PI / v;
        if (k - k.round()).abs() < 1e-9 {
            format!("π/{}", k.round())
        } else {
            format!("{v:.3} rad")
        }
    };
    format!("({}, {})", f(tilt), f(swing))
}
