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
        let mut options = usvg::Options::default();
        options.fontdb = std::sync::Arc::new(usvg::fontdb::Database::new());
        Renderer { options }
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
