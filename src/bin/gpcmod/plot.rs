//! SVG plots of closed-loop runs (plotters' SVG backend).

use crate::cli_error::{CliError, Result};
use plotters::prelude::*;
use std::path::Path;

/// One curve of a panel.
pub struct Series<'a> {
    pub label: String,
    pub points: &'a [(f64, f64)],
}

/// A panel: a title, a y label, curves, log scale or not.
pub struct Panel<'a> {
    pub title: String,
    /// x-axis label.
    pub x_label: &'static str,
    pub series: Vec<Series<'a>>,
    pub log_y: bool,
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

fn bounds(panel: &Panel) -> (f64, f64, f64, f64) {
    let mut b = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for s in &panel.series {
        for &(x, y) in s.points {
            if !y.is_finite() || (panel.log_y && y <= 0.0) {
                continue;
            }
            b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
        }
    }
    if b.0 > b.1 {
        return (0.0, 1.0, if panel.log_y { 1e-12 } else { -1.0 }, 1.0);
    }
    if b.2 >= b.3 {
        let pad = if b.2 == 0.0 { 1.0 } else { b.2.abs() * 0.1 };
        b.2 -= pad;
        b.3 += pad;
        if panel.log_y && b.2 <= 0.0 {
            b.2 = b.3 * 1e-3;
        }
    } else if !panel.log_y {
        let pad = 0.05 * (b.3 - b.2);
        b.2 -= pad;
        b.3 += pad;
    }
    b
}

/// Renders panels stacked on a shared time axis as an SVG document.
pub fn render_panels(path: &Path, title: &str, panels: &[Panel]) -> Result<String> {
    let height = 220 * panels.len() as u32 + 40;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, height)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| CliError(format!("plot {}: {e}", path.display()));
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let root = root
            .titled(title, ("sans-serif", 18))
            .map_err(|e| err(&e))?;
        let areas = root.split_evenly((panels.len(), 1));
        for (area, panel) in areas.iter().zip(panels) {
            let (x0, x1, y0, y1) = bounds(panel);
            let mut builder = ChartBuilder::on(area);
            builder
                .margin(8)
                .x_label_area_size(28)
                .y_label_area_size(70)
                .caption(&panel.title, ("sans-serif", 14));
            if panel.log_y {
                let mut chart = builder
                    .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                    .map_err(|e| err(&e))?;
                chart
                    .configure_mesh()
                    .x_desc(panel.x_label)
                    .y_labels(8)
                    .y_label_formatter(&|v| format!("{v:.0e}"))
                    .draw()
                    .map_err(|e| err(&e))?;
                draw_curves(&mut chart, panel, |y| y > 0.0 && y.is_finite(), &err)?;
            } else {
                let mut chart = builder
                    .build_cartesian_2d(x0..x1, y0..y1)
                    .map_err(|e| err(&e))?;
                chart
                    .configure_mesh()
                    .x_desc(panel.x_label)
                    .draw()
                    .map_err(|e| err(&e))?;
                draw_curves(&mut chart, panel, f64::is_finite, &err)?;
            }
        }
        root.present().map_err(|e| err(&e))?;
    }
    Ok(svg)
}

/// Draws a panel's curves (the points whose y `keep` accepts) and their legend.
fn draw_curves<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    panel: &Panel,
    keep: fn(f64) -> bool,
    err: &dyn Fn(&dyn std::fmt::Display) -> CliError,
) -> Result<()>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    for (i, s) in panel.series.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        chart
            .draw_series(LineSeries::new(
                s.points.iter().filter(|p| keep(p.1)).cloned(),
                c.stroke_width(1),
            ))
            .map_err(|e| err(&e))?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(&e))?;
    Ok(())
}
