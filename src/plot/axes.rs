//! Axes and marks shared by the figures: ranges of one scale on both axes, the chart about a
//! start POM with its waypoint sphere, exact thick paths and the star marker.

use std::ops::Range;

use plotters::coord::Shift;
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::render::{Drawn, s};
use super::style::{MARGIN, SPHERE, X_LABELS, Y_LABELS};

/// Ranges of equal scale (mm per pixel) for a plotting area of `w × h` pixels holding `points`,
/// with `pad` mm around them and at least `min_span` mm across; finite points only.
pub(crate) fn equal_ranges(
    points: impl Iterator<Item = (f64, f64)>,
    (w, h): (u32, u32),
    pad: f64,
    min_span: f64,
) -> (Range<f64>, Range<f64>) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 0.0, 0.0, 0.0);
    }
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    let mut sx = (x1 - x0 + 2.0 * pad).max(min_span);
    let mut sy = (y1 - y0 + 2.0 * pad).max(min_span);
    // Widen the narrower span so that one mm is as many pixels across as up.
    if sx / w > sy / h {
        sy = sx * h / w;
    } else {
        sx = sy * w / h;
    }
    (cx - sx / 2.0..cx + sx / 2.0, cy - sy / 2.0..cy + sy / 2.0)
}

/// A point in m as mm.
pub(crate) fn mm(p: &[f64; 2]) -> (f64, f64) {
    (p[0] * 1000.0, p[1] * 1000.0)
}

/// A five-pointed star of outer radius `r` pixels, as offsets.
pub(crate) fn star(r: f64) -> Vec<(i32, i32)> {
    (0..10)
        .map(|i| {
            let a = std::f64::consts::PI * (f64::from(i) / 5.0 - 0.5);
            let rr = if i % 2 == 0 { r } else { r * 0.45 };
            ((rr * a.cos()).round() as i32, (rr * a.sin()).round() as i32)
        })
        .collect()
}

/// A chart with f64 axes.
pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A square chart `±r` mm about the start POM, axes named `x` and `y` ("x from the start POM
/// (mm)"), with the waypoint sphere of `radius` mm drawn as a circle.
pub(crate) fn sphere_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    r: f64,
    x: &str,
    y: &str,
    radius: f64,
) -> std::result::Result<Chart<'a, DB>, String> {
    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(-r..r, -r..r)
        .map_err(s)?;
    chart
        .configure_mesh()
        .light_line_style(WHITE)
        .x_desc(format!("{x} from the start POM (mm)"))
        .y_desc(format!("{y} from the start POM (mm)"))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .draw()
        .map_err(s)?;
    let sphere = (0..=120).map(|i| {
        let t = std::f64::consts::TAU * f64::from(i) / 120.0;
        (radius * t.cos(), radius * t.sin())
    });
    chart
        .draw_series(LineSeries::new(sphere, SPHERE.stroke_width(1)))
        .map_err(s)?;
    Ok(chart)
}

/// Draws a polyline as one-pixel lines side by side at `offsets` pixels along each segment's
/// normal. plotters 0.3.7 fills a thick polyline as a polygon, which drops some horizontal
/// strokes in bitmaps (T, E) and shoots spikes out of sharp turns; one-pixel lines are exact.
pub(crate) fn thick_path<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    points: &[(f64, f64)],
    color: RGBColor,
    offsets: &[i32],
) -> Drawn {
    for w in points.windows(2) {
        let (a, b) = (chart.backend_coord(&w[0]), chart.backend_coord(&w[1]));
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = f64::from(dx).hypot(f64::from(dy));
        if len < 0.5 {
            continue;
        }
        let n = (-f64::from(dy) / len, f64::from(dx) / len);
        chart
            .draw_series(offsets.iter().map(|&k| {
                let o = (
                    (n.0 * f64::from(k)).round() as i32,
                    (n.1 * f64::from(k)).round() as i32,
                );
                EmptyElement::at(w[0])
                    + PathElement::new(vec![o, (o.0 + dx, o.1 + dy)], color.stroke_width(1))
            }))
            .map_err(s)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_ranges_keep_the_scale_and_survive_empty_input() {
        let (x, y) = equal_ranges([(0.0, 0.0), (10.0, 2.0)].into_iter(), (200, 100), 1.0, 4.0);
        let (sx, sy) = (x.end - x.start, y.end - y.start);
        assert!((sx / 200.0 - sy / 100.0).abs() < 1e-12);
        assert!((sx - 12.0).abs() < 1e-12);
        let (x, y) = equal_ranges(std::iter::empty(), (100, 100), 1.0, 10.0);
        assert!((x.end - x.start - 10.0).abs() < 1e-12 && (y.end - y.start - 10.0).abs() < 1e-12);
        let (x, _) = equal_ranges(
            [(f64::NAN, 1.0), (2.0, 2.0)].into_iter(),
            (100, 100),
            0.0,
            1.0,
        );
        assert!(x.start.is_finite() && x.end.is_finite());
    }

    #[test]
    fn stars_have_ten_corners_within_their_radius() {
        let s = star(9.0);
        assert_eq!(s.len(), 10);
        // Rounding to pixels moves a corner by at most half a pixel per axis.
        assert!(s.iter().all(|&(x, y)| x * x + y * y <= 100));
        assert!(s.iter().step_by(2).all(|&(x, y)| x * x + y * y >= 64));
    }
}
