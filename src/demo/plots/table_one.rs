//! Table I's figure: waypoints completed per object and budget, the paper's beside ours.

use plotters::coord::Shift;
use plotters::prelude::*;
use pom_control::experiments::PaperObject;

use crate::demo::results::RuleRun;
use crate::plot::{
    Drawn, Figure, LEARNED, MARGIN, MODEL, Marker, PAPER, X_LABELS, Y_LABELS, legend_height,
    legend_strip, s,
};

/// Table I's completion per object within 100 and 300 iterations: the paper's bars beside the
/// learned and the model map's, % of the waypoints run, with the reachable bound.
pub(super) struct TableFigure<'a>(pub(super) &'a RuleRun, pub(super) &'a [PaperObject]);

impl Figure for TableFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 460)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        root.fill(&WHITE).map_err(s)?;
        let (w, h) = root.dim_in_pixel();
        let (body, legend) = root.split_vertically(h - legend_height(w, 4));
        let t = &self.0.table_one;
        let panels = body.split_evenly((1, 2));
        for (budget, panel) in [100usize, 300].into_iter().zip(&panels) {
            let title = format!("completed within {budget} iterations");
            let area = panel.titled(&title, ("sans-serif", 17)).map_err(s)?;
            let mut chart = ChartBuilder::on(&area)
                .margin(MARGIN)
                .x_label_area_size(X_LABELS)
                .y_label_area_size(Y_LABELS)
                .build_cartesian_2d(-0.5f64..4.5f64, 0f64..105f64)
                .map_err(s)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .light_line_style(WHITE)
                .y_label_formatter(&|y| format!("{y:.0}"))
                .x_labels(5)
                .x_label_formatter(&|x| format!("object {}", x.round() as i64 + 1))
                .y_desc("waypoints completed (%)")
                .label_style(("sans-serif", 13))
                .axis_desc_style(("sans-serif", 14))
                .draw()
                .map_err(s)?;
            let pick = |c100: usize, c300: usize| if budget == 100 { c100 } else { c300 };
            let mut bars = Vec::new();
            for (i, p) in self.1.iter().enumerate() {
                bars.push((i, -0.28, PAPER, pick(p.completed_100, p.completed_300), 500));
            }
            for (i, r) in t.learned.iter().enumerate() {
                bars.push((
                    i,
                    0.0,
                    LEARNED,
                    pick(r.completed_100, r.completed_300),
                    r.waypoints,
                ));
            }
            for (i, r) in t.model.iter().enumerate() {
                bars.push((
                    i,
                    0.28,
                    MODEL,
                    pick(r.completed_100, r.completed_300),
                    r.waypoints,
                ));
            }
            for (i, r) in t.learned.iter().enumerate() {
                if let Some(n) = r.reachable {
                    let pct = 100.0 * n as f64 / r.waypoints.max(1) as f64;
                    let x = i as f64;
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            vec![(x - 0.42, pct), (x + 0.42, pct)],
                            BLACK.stroke_width(2),
                        )))
                        .map_err(s)?;
                }
            }
            for (i, dx, color, n, of) in bars {
                let x = i as f64 + dx;
                let pct = 100.0 * n as f64 / of.max(1) as f64;
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x - 0.12, 0.0), (x + 0.12, pct)],
                        color.filled(),
                    )))
                    .map_err(s)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        n.to_string(),
                        (x - 0.12, pct + 5.0),
                        ("sans-serif", 11),
                    )))
                    .map_err(s)?;
            }
        }
        legend_strip(
            &legend,
            &[
                ("paper (of 500)", PAPER, Marker::Bar),
                ("ours, learned map", LEARNED, Marker::Bar),
                ("ours, model map", MODEL, Marker::Bar),
                ("reachable bound", BLACK, Marker::Line),
            ],
        )
    }
}
