//! The legend strip under a figure: entries in slots of a fixed width, wrapping to rows.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::render::{Drawn, s};

/// The swatch of a legend entry.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Marker {
    /// A thin horizontal bar, for a path or a line.
    Line,
    /// A small square, for a bar or a point.
    Bar,
}

/// Width of one legend entry, and height of one legend row, pixels.
const LEGEND_SLOT: u32 = 270;
const LEGEND_ROW: u32 = 26;

/// The height of a legend of `entries` in a figure `width` pixels wide (entries wrap to rows).
pub(crate) fn legend_height(width: u32, entries: usize) -> u32 {
    let cols = (width / LEGEND_SLOT).max(1) as usize;
    entries.div_ceil(cols) as u32 * LEGEND_ROW + 14
}

/// Draws `entries` (label, colour, swatch) into `area`, the strip [`legend_height`] sized.
pub(crate) fn legend_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(&str, RGBColor, Marker)],
) -> Drawn {
    let (w, _) = area.dim_in_pixel();
    let cols = (w / LEGEND_SLOT).max(1) as usize;
    for (i, (label, color, marker)) in entries.iter().enumerate() {
        let x = (i % cols) as i32 * LEGEND_SLOT as i32 + 20;
        let y = (i / cols) as i32 * LEGEND_ROW as i32 + LEGEND_ROW as i32 / 2 + 4;
        let swatch = match marker {
            Marker::Line => [(x, y - 2), (x + 30, y + 2)],
            Marker::Bar => [(x + 8, y - 8), (x + 24, y + 8)],
        };
        area.draw(&Rectangle::new(swatch, color.filled()))
            .map_err(s)?;
        area.draw(&Text::new(
            (*label).to_owned(),
            (x + 38, y - 8),
            ("sans-serif", 15),
        ))
        .map_err(s)?;
    }
    Ok(())
}
