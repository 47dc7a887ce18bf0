//! The figures the command line draws, and the plotting primitives they share: plotters as SVG
//! and PNG, in one font, one palette and one legend.
//!
//! The demo's figures (`dexmanip demo`, [`crate::demo`]), the letters of a run log
//! (`dexmanip report --plots`, [`draw_letters`]) and the reachable workspace
//! (`dexmanip workspace --plot`, [`draw_workspace`]) are drawn with these parts:
//!
//! | module | what it holds |
//! |---|---|
//! | `style` | the embedded font ([`register_font`]), the palette, the layout's margins |
//! | `legend` | the legend strip under a figure |
//! | `axes` | equal-scale ranges, the chart about a start POM with its waypoint sphere, exact thick paths, the star marker |
//! | `render` | a figure on any backend, as an SVG document or PNG bytes, written atomically |
//! | `letters` | letters seen from above (as the paper's Fig. 5): waypoints, intended strokes, POM paths |
//! | `workspace` | three projections of a grasp's reachable set with Table I's waypoints |
//!
//! Text is set in DejaVu Sans, embedded in the binary (`assets/fonts/`, Bitstream Vera licence),
//! so that a machine without system fonts draws the same PNGs.

mod axes;
mod error;
mod legend;
mod letters;
mod render;
mod style;
mod workspace;

pub(crate) use axes::{sphere_chart, thick_path};
pub use error::{PlotError, Result};
pub(crate) use legend::{Marker, legend_height, legend_strip};
pub(crate) use letters::LettersFigure;
pub use letters::draw_letters;
#[cfg(test)]
pub(crate) use letters::tests::letter as test_letter;
pub(crate) use render::{Drawn, Figure, render, s};
pub use style::register_font;
pub(crate) use style::{LEARNED, MARGIN, MISSED, MODEL, PAPER, SPHERE, X_LABELS, Y_LABELS};
pub use workspace::draw_workspace;
