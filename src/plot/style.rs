//! The look every figure shares: the embedded font, the palette and the chart margins.

use plotters::prelude::*;

use super::error::{PlotError, Result};

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the embedded font as plotters' `sans-serif` (idempotent).
///
/// # Errors
/// [`PlotError::Font`] if the embedded font cannot be parsed.
pub fn register_font() -> Result<()> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| PlotError::Font)
}

/// The learned map's paths and bars.
pub(crate) const LEARNED: RGBColor = RGBColor(0, 150, 70);
/// The model (exact) map's paths and bars, and the straight path of a waypoint run.
pub(crate) const MODEL: RGBColor = RGBColor(40, 90, 210);
/// The paper's bars.
pub(crate) const PAPER: RGBColor = RGBColor(150, 150, 150);
/// The intended strokes of a letter.
pub(crate) const INTENDED: RGBColor = RGBColor(200, 200, 200);
/// A missed waypoint.
pub(crate) const MISSED: RGBColor = RGBColor(210, 40, 40);
/// The waypoint sphere about the start POM.
pub(crate) const SPHERE: RGBColor = RGBColor(240, 150, 150);

/// Margin around a chart, pixels.
pub(crate) const MARGIN: u32 = 10;
/// Height of a chart's x-label area, pixels.
pub(crate) const X_LABELS: u32 = 40;
/// Width of a chart's y-label area, pixels.
pub(crate) const Y_LABELS: u32 = 55;
