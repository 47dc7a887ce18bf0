//! Letters seen from above (as the paper's Fig. 5): per letter its waypoints, intended strokes
//! and the POM paths, broken at re-grasps.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use pom_control::experiments::LetterResult;

use super::axes::{equal_ranges, mm, star, thick_path};
use super::error::Result;
use super::legend::{Marker, legend_height, legend_strip};
use super::render::{Drawn, Figure, render, s};
use super::style::{INTENDED, LEARNED, MARGIN, MODEL, X_LABELS, Y_LABELS, register_font};

/// Letters seen from above, one panel per letter: the waypoints (start ■, connecting ●, finish ★,
/// a contact change ▲), the intended strokes, and the POM path of the learned map and, when given,
/// of the model map.
pub(crate) struct LettersFigure<'a> {
    learned: &'a [LetterResult],
    model: &'a [LetterResult],
    /// Panels per row.
    columns: usize,
}

impl<'a> LettersFigure<'a> {
    /// The figure of `learned` (and `model`, letter by letter; may be empty), `columns` panels
    /// per row.
    pub(crate) fn new(
        learned: &'a [LetterResult],
        model: &'a [LetterResult],
        columns: usize,
    ) -> Self {
        Self {
            learned,
            model,
            columns: columns.max(1),
        }
    }

    fn grid(&self) -> (usize, usize) {
        let n = self.learned.len().max(1);
        let cols = self.columns.min(n);
        (n.div_ceil(cols), cols)
    }
}

/// The pieces of a letter's path between its re-grasp jumps, in mm.
pub(crate) fn pieces(l: &LetterResult) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut start = 0;
    for &b in l
        .path_breaks
        .iter()
        .chain(std::iter::once(&l.path_xy.len()))
    {
        let b = b.min(l.path_xy.len());
        if b > start {
            out.push(l.path_xy[start..b].iter().map(mm).collect());
        }
        start = start.max(b);
    }
    out
}

/// A panel's side, pixels.
const PANEL: u32 = 330;
/// Height of a figure's title band, pixels.
const TITLE: u32 = 34;

impl Figure for LettersFigure<'_> {
    fn size(&self) -> (u32, u32) {
        let (rows, cols) = self.grid();
        let w = PANEL * cols as u32;
        (w, PANEL * rows as u32 + TITLE + legend_height(w, 3))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        root.fill(&WHITE).map_err(s)?;
        let (w, h) = root.dim_in_pixel();
        let (body, legend) = root.split_vertically(h - legend_height(w, 3));
        let panels = body.split_evenly(self.grid());
        for (i, (panel, learned)) in panels.iter().zip(self.learned).enumerate() {
            self.panel(panel, learned, self.model.get(i))?;
        }
        legend_strip(
            &legend,
            &[
                ("waypoints and intended path", INTENDED, Marker::Line),
                ("POM path, learned map", LEARNED, Marker::Line),
                ("POM path, model map", MODEL, Marker::Line),
            ],
        )
    }
}

impl LettersFigure<'_> {
    fn panel<DB: DrawingBackend>(
        &self,
        panel: &DrawingArea<DB, Shift>,
        learned: &LetterResult,
        model: Option<&LetterResult>,
    ) -> Drawn {
        let reached = |l: &LetterResult| {
            if l.reached {
                "all reached"
            } else {
                "not all reached"
            }
        };
        let title = format!(
            "{}   learned: {:.1} s, {}",
            learned.letter,
            learned.time,
            reached(learned)
        );
        let area = panel.titled(&title, ("sans-serif", 16)).map_err(s)?;
        let (w, h) = area.dim_in_pixel();
        let plot = (
            w.saturating_sub(2 * MARGIN + Y_LABELS),
            h.saturating_sub(2 * MARGIN + X_LABELS),
        );
        let targets: Vec<(f64, f64)> = learned.target_xy.iter().map(mm).collect();
        let path_l = pieces(learned);
        let path_m = model.map(pieces).unwrap_or_default();
        let (xr, yr) = equal_ranges(
            targets
                .iter()
                .chain(path_l.iter().flatten())
                .chain(path_m.iter().flatten())
                .copied(),
            plot,
            2.0,
            10.0,
        );
        let mut chart = ChartBuilder::on(&area)
            .margin(MARGIN)
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(xr, yr)
            .map_err(s)?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .x_desc("palm x (mm)")
            .y_desc("palm y (mm)")
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .x_labels(5)
            .y_labels(5)
            .draw()
            .map_err(s)?;
        thick_path(&mut chart, &targets, INTENDED, &[-2, -1, 0, 1, 2])?;
        for (path, color) in [(&path_m, MODEL), (&path_l, LEARNED)] {
            for piece in path {
                thick_path(&mut chart, piece, color, &[0, 1])?;
            }
            // A path of one point (the grasp lost at once) still shows where the POM stood.
            if let Some(&last) = path.last().and_then(|p| p.last()) {
                chart
                    .draw_series(std::iter::once(Circle::new(last, 3, color.filled())))
                    .map_err(s)?;
            }
        }
        let n = targets.len();
        for (i, &p) in targets.iter().enumerate() {
            let style = BLACK.filled();
            if i == 0 {
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at(p) + Rectangle::new([(-6, -6), (6, 6)], style),
                    ))
                    .map_err(s)?;
            } else if i + 1 == n {
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at(p) + Polygon::new(star(9.0), style),
                    ))
                    .map_err(s)?;
            } else if learned.changes.contains(&i) {
                chart
                    .draw_series(std::iter::once(TriangleMarker::new(p, 8, style)))
                    .map_err(s)?;
            } else {
                chart
                    .draw_series(std::iter::once(Circle::new(p, 5, style)))
                    .map_err(s)?;
            }
        }
        Ok(())
    }
}

/// The letters' figure of one run's letters (a `dexmanip run` log's, drawn as the learned map's
/// path), as `<stem>.png` and `<stem>.svg` in `dir`.
///
/// # Errors
/// [`PlotError`](crate::plot::PlotError) when the figure cannot be drawn or written.
pub fn draw_letters(letters: &[LetterResult], dir: &Path, stem: &str) -> Result<()> {
    register_font()?;
    render(&LettersFigure::new(letters, &[], 5), dir, stem)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A letter of two waypoints with `path` as its POM path.
    pub(crate) fn letter(c: char, path: Vec<[f64; 2]>) -> LetterResult {
        LetterResult {
            letter: c,
            waypoints: 2,
            time: 0.0,
            ptp: 0.01,
            traveled: 0.0,
            error_mean: 1e-3,
            error_sd: 0.0,
            reached: false,
            waypoints_reached: 0,
            target_xy: vec![[0.0, 0.0], [0.01, 0.0]],
            path_xy: path,
            path_breaks: vec![],
            changes: vec![],
            reachable: None,
        }
    }

    #[test]
    fn a_regrasp_splits_the_path_and_is_no_stroke() {
        let mut l = letter(
            'C',
            vec![[0.0, 0.0], [0.001, 0.0], [0.005, 0.005], [0.006, 0.005]],
        );
        l.path_breaks = vec![2];
        let p = pieces(&l);
        assert_eq!(p.len(), 2);
        assert_eq!(p[0], vec![(0.0, 0.0), (1.0, 0.0)]);
        assert_eq!(p[1].len(), 2);
        l.path_breaks = vec![0, 9];
        assert_eq!(pieces(&l).len(), 1, "empty pieces are dropped");
    }
}
