//! PNG copies of the figures: the SVG rendered natively by `resvg` (no browser), with the
//! system's fonts for the text.

use resvg::{tiny_skia, usvg};

/// Why a figure could not be rendered (a bug in the SVG we wrote, or no memory).
#[derive(Debug, thiserror::Error)]
pub enum PngError {
    #[error("the figure's SVG does not parse: {0}")]
    Parse(#[from] usvg::Error),
    #[error("a {0}x{1} pixel image cannot be allocated")]
    Size(u32, u32),
    #[error("PNG encoding failed: {0}")]
    Encode(String),
}

/// Renders SVG text to pixels, reusing one font database.
pub struct Renderer {
    options: usvg::Options<'static>,
}

impl Renderer {
    /// A renderer with the system's fonts (scanned once).
    pub fn with_system_fonts() -> Renderer {
        let mut options = usvg::Options::default();
        options.fontdb_mut().load_system_fonts();
        options.font_family = "DejaVu Sans".into();
        Renderer { options }
    }

    /// A renderer with no fonts at all: text is left out, so the pixels depend on nothing
    /// installed on the machine (the golden-image test).
    #[cfg(test)]
    pub fn without_fonts() -> Renderer {
        Renderer {
            options: usvg::Options {
                fontdb: std::sync::Arc::new(usvg::fontdb::Database::new()),
                ..usvg::Options::default()
            },
        }
    }

    /// The SVG's pixels at `scale` times its size.
    pub fn pixmap(&self, svg: &str, scale: f32) -> Result<tiny_skia::Pixmap, PngError> {
        let tree = usvg::Tree::from_str(svg, &self.options)?;
        let size = tree
            .size()
            .to_int_size()
            .scale_by(scale)
            .ok_or(PngError::Size(0, 0))?;
        let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height())
            .ok_or(PngError::Size(size.width(), size.height()))?;
        resvg::render(
            &tree,
            tiny_skia::Transform::from_scale(scale, scale),
            &mut pixmap.as_mut(),
        );
        Ok(pixmap)
    }

    /// The SVG as PNG bytes at `scale` times its size.
    pub fn png(&self, svg: &str, scale: f32) -> Result<Vec<u8>, PngError> {
        self.pixmap(svg, scale)?
            .encode_png()
            .map_err(|e| PngError::Encode(e.to_string()))
    }
}

/// The mean absolute difference of two images' RGBA bytes, in [0, 1] (0: identical), or
/// `None` when their sizes differ. The measure wgpu's example tests use
/// (`ComparisonType::Mean`).
#[cfg(test)]
pub fn mean_difference(a: &tiny_skia::Pixmap, b: &tiny_skia::Pixmap) -> Option<f64> {
    if (a.width(), a.height()) != (b.width(), b.height()) {
        return None;
    }
    let sum: u64 = a
        .data()
        .iter()
        .zip(b.data())
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    Some(sum as f64 / (255.0 * a.data().len().max(1) as f64))
}

#[cfg(test)]
mod tests {
    //! Golden images, as wgpu's example tests compare a rendered frame with a committed PNG
    //! (`ComparisonType::Mean`): two figures rendered without fonts (so the pixels depend on
    //! no installed font; their text is checked in the SVG by the other tests) against
    //! references under `bridge/tests/golden/`. `HEADCAL_BLESS=1` rewrites the references.

    use super::*;
    use crate::cli::figures::{basin, paper};
    use headcal_core::Method;
    use headcal_core::experiment::BasinMap;

    /// Mean absolute difference allowed, as a fraction of full scale: anti-aliasing that
    /// moves with floating-point rounding stays far below it; a moved line or cell does not.
    const MEAN_LIMIT: f64 = 0.004;

    fn golden(name: &str) -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/golden")
            .join(name)
    }

    fn fixed_map(method: Method, shift: f64) -> BasinMap {
        let axis: Vec<f64> = (0..6).map(|i| i as f64 * 0.2).collect();
        BasinMap {
            method,
            tilts: axis.clone(),
            swings: axis.clone(),
            trials_per_cell: 20,
            success: (0..6)
                .map(|r| {
                    (0..6)
                        .map(|c| (1.0 - (r + c) as f64 / 10.0 + shift).clamp(0.0, 1.0))
                        .collect()
                })
                .collect(),
        }
    }

    fn figures(shift: f64) -> Vec<(&'static str, String)> {
        let maps = [
            fixed_map(Method::Broyden, shift),
            fixed_map(Method::Designed, shift),
        ];
        vec![
            ("basin.png", basin::figure(&maps, "golden").to_svg()),
            ("table3-paper.png", paper::table3(&[], "golden").to_svg()),
        ]
    }

    #[test]
    fn figures_render_like_their_golden_images() {
        let r = Renderer::without_fonts();
        for (name, svg) in figures(0.0) {
            let got = r.pixmap(&svg, 1.0).expect("renders");
            let path = golden(name);
            if std::env::var_os("HEADCAL_BLESS").is_some() {
                std::fs::create_dir_all(path.parent().unwrap()).unwrap();
                std::fs::write(&path, got.encode_png().unwrap()).unwrap();
            }
            let want = tiny_skia::Pixmap::load_png(&path)
                .unwrap_or_else(|e| panic!("{}: {e} (HEADCAL_BLESS=1 writes it)", path.display()));
            let d = mean_difference(&got, &want).unwrap_or_else(|| {
                panic!(
                    "{name}: {}x{} rendered, {}x{} expected",
                    got.width(),
                    got.height(),
                    want.width(),
                    want.height()
                )
            });
            assert!(
                d < MEAN_LIMIT,
                "{name}: mean difference {d:.5} >= {MEAN_LIMIT}"
            );
            // Not blank: the figure has ink on white.
            let ink = got.pixels().iter().filter(|p| p.red() < 200).count();
            assert!(ink > 1000, "{name}: only {ink} dark pixels");
        }
    }

    #[test]
    fn the_comparison_sees_a_changed_figure() {
        let r = Renderer::without_fonts();
        let (_, svg) = &figures(0.25)[0];
        let got = r.pixmap(svg, 1.0).unwrap();
        let want = tiny_skia::Pixmap::load_png(golden("basin.png")).unwrap();
        let d = mean_difference(&got, &want).unwrap();
        assert!(d > MEAN_LIMIT, "a changed map differs by only {d:.5}");
    }
}
