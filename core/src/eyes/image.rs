//! A grey image (intensities in [0, 1], row-major) and the filters the renderer and the
//! corner detector share.

/// A grey image: `width × height` intensities, row by row, 0 black and 1 white.
#[derive(Clone, Debug, PartialEq)]
pub struct GrayImage {
    /// Width (pixels).
    pub width: usize,
    /// Height (pixels).
    pub height: usize,
    /// Intensities, `data[y * width + x]`.
    pub data: Vec<f32>,
}

impl GrayImage {
    /// An image of one intensity.
    pub fn filled(width: usize, height: usize, value: f32) -> Self {
        GrayImage {
            width,
            height,
            data: vec![value; width * height],
        }
    }

    /// The intensity at pixel `(x, y)`, clamped to the border.
    pub fn at(&self, x: isize, y: isize) -> f32 {
        let x = x.clamp(0, self.width as isize - 1) as usize;
        let y = y.clamp(0, self.height as isize - 1) as usize;
        self.data[y * self.width + x]
    }

    /// Bilinear interpolation at `(x, y)` (pixel centres at whole numbers).
    pub fn sample(&self, x: f64, y: f64) -> f64 {
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as isize, y0 as isize);
        let a = self.at(x0, y0) as f64;
        let b = self.at(x0 + 1, y0) as f64;
        let c = self.at(x0, y0 + 1) as f64;
        let d = self.at(x0 + 1, y0 + 1) as f64;
        a * (1.0 - fx) * (1.0 - fy) + b * fx * (1.0 - fy) + c * (1.0 - fx) * fy + d * fx * fy
    }

    /// The image convolved with a Gaussian of standard deviation `sigma` pixels (separable,
    /// truncated at 3 sigma, borders clamped). `sigma <= 0` returns a copy.
    pub fn gaussian_blur(&self, sigma: f64) -> GrayImage {
        if sigma <= 0.0 {
            return self.clone();
        }
        let r = (3.0 * sigma).ceil() as isize;
        let mut k: Vec<f32> = (-r..=r)
            .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
            .collect();
        let sum: f32 = k.iter().sum();
        k.iter_mut().for_each(|v| *v /= sum);
        let (w, h) = (self.width as isize, self.height as isize);
        let mut tmp = GrayImage::filled(self.width, self.height, 0.0);
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0;
                for (i, kv) in k.iter().enumerate() {
                    acc += kv * self.at(x + i as isize - r, y);
                }
                tmp.data[(y * w + x) as usize] = acc;
            }
        }
        let mut out = GrayImage::filled(self.width, self.height, 0.0);
        for y in 0..h {
            for x in 0..w {
                let mut acc = 0.0;
                for (i, kv) in k.iter().enumerate() {
                    acc += kv * tmp.at(x, y + i as isize - r);
                }
                out.data[(y * w + x) as usize] = acc;
            }
        }
        out
    }
}
