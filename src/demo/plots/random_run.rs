//! The random-waypoint run's figure (as the paper's Fig. 4).

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::demo::results::RuleRun;
use crate::plot::{
    Drawn, Figure, LEARNED, MISSED, MODEL, Marker, SPHERE, legend_height, legend_strip, s,
    sphere_chart, thick_path,
};

/// The random-waypoint run (as Fig. 4) from above and from the side: the projected straight path,
/// the POM path, reached (●) and missed (×) waypoints, and the 2.5 cm sphere.
pub(super) struct RandomFigure<'a>(pub(super) &'a RuleRun);

impl Figure for RandomFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn {
        root.fill(&WHITE).map_err(s)?;
        let run = &self.0.random_run;
        let (w, h) = root.dim_in_pixel();
        let (body, legend) = root.split_vertically(h - legend_height(w, 4));
        let panels = body.split_evenly((1, 2));
        let reached = run.runs.iter().filter(|r| r.reached).count();
        let r = run.radius * 1000.0 * 1.15;
        for (view, panel) in [(1usize, "from above: x, y"), (2, "from the side: x, z")]
            .into_iter()
            .zip(&panels)
        {
            let (axis, name) = view;
            let title = format!(
                "object {}, {} ({} of {} waypoints reached)",
                run.object,
                name,
                reached,
                run.runs.len()
            );
            let area = panel.titled(&title, ("sans-serif", 16)).map_err(s)?;
            let rel = |p: &[f64; 3]| {
                (
                    (p[0] - run.start[0]) * 1000.0,
                    (p[axis] - run.start[axis]) * 1000.0,
                )
            };
            let yname = if axis == 1 { "y" } else { "z" };
            let mut chart = sphere_chart(&area, r, "x", yname, run.radius * 1000.0)?;
            for w in &run.runs {
                let goal = rel(&w.goal);
                let path: Vec<(f64, f64)> = w.path.iter().map(rel).collect();
                if let Some(&first) = path.first() {
                    chart
                        .draw_series(LineSeries::new(vec![first, goal], MODEL.stroke_width(1)))
                        .map_err(s)?;
                }
                thick_path(&mut chart, &path, LEARNED, &[0, 1])?;
                if w.reached {
                    chart
                        .draw_series(std::iter::once(Circle::new(goal, 5, LEARNED.filled())))
                        .map_err(s)?;
                } else {
                    chart
                        .draw_series(std::iter::once(Cross::new(goal, 6, MISSED.stroke_width(2))))
                        .map_err(s)?;
                }
            }
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((0.0, 0.0))
                        + Rectangle::new([(-5, -5), (5, 5)], BLACK.filled()),
                ))
                .map_err(s)?;
        }
        legend_strip(
            &legend,
            &[
                ("projected path", MODEL, Marker::Line),
                ("POM path (● reached)", LEARNED, Marker::Line),
                ("× missed waypoint", MISSED, Marker::Line),
                ("2.5 cm sphere, ■ start", SPHERE, Marker::Line),
            ],
        )
    }
}
