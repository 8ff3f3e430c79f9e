#![warn(missing_docs)]
#![doc = include_str!("../README.md")]

pub mod axis;
pub mod calibration;
pub mod chart;
pub mod figure;
pub mod heatmap;
pub mod palette;
pub mod svg;

pub use chart::{Chart, Key, Rule, Series, Size, Span, Style};
pub use figure::{Figure, Panel};
pub use heatmap::HeatMap;
