//! The reachable workspace of a grasp (`dexmanip workspace --plot`).

use std::path::Path;

use nalgebra::Point3;
use plotters::coord::Shift;
use plotters::prelude::*;
use pom_control::workspace::ReachableSet;

use super::axes::sphere_chart;
use super::error::Result;
use super::legend::{Marker, legend_height, legend_strip};
use super::render::{Drawn, Figure, render_to, s};
use super::style::{LEARNED, MISSED, MODEL, register_font};

/// The reachable workspace of a grasp (`dexmanip workspace --plot`): three projections of the
/// reached POMs with Table I's sphere and its waypoints (inside the reachable set ●, outside ✕).
struct WorkspaceFigure<'a> {
    set: &'a ReachableSet,
    waypoints: &'a [Point3<f64>],
    inside: &'a [bool],
    radius: f64,
}

impl Figure for WorkspaceFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1350, 500)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        root.fill(&WHITE).map_err(s)?;
        let (w, h) = root.dim_in_pixel();
        let (body, legend) = root.split_vertically(h - legend_height(w, 3));
        let panels = body.split_evenly((1, 3));
        let c = self.set.start;
        let r = self.radius * 1000.0 * 1.25;
        let inside = self.inside.iter().filter(|i| **i).count();
        for ((a, b, name), panel) in [
            (0usize, 1usize, "x, y (from above)"),
            (0, 2, "x, z"),
            (1, 2, "y, z"),
        ]
        .into_iter()
        .zip(&panels)
        {
            let title = format!(
                "{name}: {} POMs, {inside}/{} waypoints inside",
                self.set.poms.len(),
                self.waypoints.len()
            );
            let area = panel.titled(&title, ("sans-serif", 15)).map_err(s)?;
            let rel = |p: &Point3<f64>| ((p[a] - c[a]) * 1000.0, (p[b] - c[b]) * 1000.0);
            let axes = ["x", "y", "z"];
            let mut chart = sphere_chart(&area, r, axes[a], axes[b], self.radius * 1000.0)?;
            chart
                .draw_series(
                    self.set
                        .poms
                        .iter()
                        .map(|p| Circle::new(rel(p), 1, LEARNED.mix(0.35).filled())),
                )
                .map_err(s)?;
            for (p, ins) in self.waypoints.iter().zip(self.inside) {
                if *ins {
                    chart
                        .draw_series(std::iter::once(Circle::new(rel(p), 3, MODEL.filled())))
                        .map_err(s)?;
                } else {
                    chart
                        .draw_series(std::iter::once(Cross::new(
                            rel(p),
                            3,
                            MISSED.stroke_width(1),
                        )))
                        .map_err(s)?;
                }
            }
        }
        legend_strip(
            &legend,
            &[
                ("reachable POMs", LEARNED, Marker::Bar),
                ("waypoints inside", MODEL, Marker::Bar),
                ("waypoints outside", MISSED, Marker::Bar),
            ],
        )
    }
}

/// Draws the reachable workspace figure to `path` (`.svg` for SVG, anything else PNG).
///
/// # Errors
/// [`PlotError::Draw`](crate::plot::PlotError::Draw) or
/// [`PlotError::Encode`](crate::plot::PlotError::Encode) when drawing fails,
/// [`PlotError::Io`](crate::plot::PlotError::Io) when the write fails.
pub fn draw_workspace(
    set: &ReachableSet,
    waypoints: &[Point3<f64>],
    inside: &[bool],
    radius: f64,
    path: &Path,
) -> Result<()> {
    register_font()?;
    let figure = WorkspaceFigure {
        set,
        waypoints,
        inside,
        radius,
    };
    render_to(&figure, path)
}
