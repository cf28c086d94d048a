//! SVG plots of closed-loop runs (plotters' SVG backend).

use crate::cli_error::{CliError, Result};
use plotters::prelude::*;
use std::path::Path;

/// One curve of a panel.
pub struct Series<'a> {
    pub label: String,
    pub points: &'a [(f64, f64)],
}

/// A labelled point drawn over a panel's curves (a criterion's pick).
pub struct Mark {
    pub x: f64,
    pub y: f64,
    pub label: String,
}

/// A panel: a title, a y label, curves, log scale or not.
#[derive(Default)]
pub struct Panel<'a> {
    pub title: String,
    /// x-axis label.
    pub x_label: &'static str,
    pub series: Vec<Series<'a>>,
    pub log_y: bool,
    /// Tick positions of the x axis, labelled as integers (model orders);
    /// empty: chosen by the axis.
    pub x_ticks: Vec<f64>,
    /// A marker at every point of every curve (discrete data).
    pub markers: bool,
    /// Labelled points on top.
    pub marks: Vec<Mark>,
}

/// Tick values of a log axis over [lo, hi]: every decade, with 2 and 5
/// between them when the range spans less than two decades, so that
/// every axis has at least two labelled ticks.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let decades: Vec<f64> = (a..=b)
        .map(|e| 10f64.powi(e))
        .filter(|v| *v >= lo && *v <= hi)
        .collect();
    if decades.len() >= 2 {
        return decades;
    }
    let fine: Vec<f64> = (a..=b)
        .flat_map(|e| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(e)))
        .filter(|v| *v >= lo && *v <= hi)
        .collect();
    if fine.len() >= 2 {
        return fine;
    }
    // Within one step of 1–2–5: four ticks evenly spaced in log.
    (0..4)
        .map(|i| lo * (hi / lo).powf(i as f64 / 3.0))
        .collect()
}

/// A log axis label: 1e-3 for powers of ten, else three significant digits.
fn log_label(v: f64) -> String {
    let e = v.log10();
    if (e - e.round()).abs() < 1e-9 {
        format!("1e{}", e.round() as i32)
    } else if (1e-3..1e4).contains(&v.abs()) {
        format!("{v:.3}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        format!("{v:.2e}")
    }
}

/// A linear axis label: up to four decimals, trailing zeros dropped, no "-0".
fn linear_label(v: f64) -> String {
    let t = format!("{v:.4}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" {
        "0".into()
    } else {
        t.to_string()
    }
}

/// `title` broken into lines of at most `width` characters at spaces.
fn wrap(title: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in title.split(' ') {
        let last = lines.last_mut().expect("one line");
        if !last.is_empty() && last.chars().count() + 1 + word.chars().count() > width {
            lines.push(word.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(word);
        }
    }
    lines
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
    let lines = wrap(title, 90);
    let title_height = 24 * lines.len() as u32 + 8;
    let height = 220 * panels.len() as u32 + title_height;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, height)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| CliError(format!("plot {}: {e}", path.display()));
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let (top, root) = root.split_vertically(title_height);
        for (i, line) in lines.iter().enumerate() {
            top.draw_text(
                line,
                &("sans-serif", 18).into_text_style(&top),
                (12, 8 + 24 * i as i32),
            )
            .map_err(|e| err(&e))?;
        }
        let areas = root.split_evenly((panels.len(), 1));
        for (area, panel) in areas.iter().zip(panels) {
            let (x0, x1, y0, y1) = bounds(panel);
            let mut builder = ChartBuilder::on(area);
            builder
                .margin(8)
                .x_label_area_size(28)
                .y_label_area_size(70)
                .caption(&panel.title, ("sans-serif", 14));
            let (x0, x1) = if panel.x_ticks.is_empty() {
                (x0, x1)
            } else {
                // Room for the markers at the first and last order.
                (x0 - 0.5, x1 + 0.5)
            };
            // A linear f64 axis takes no key points in plotters; asking for
            // one label more than the integers in range makes it step by 1.
            let x_labels = if panel.x_ticks.is_empty() {
                10
            } else {
                panel.x_ticks.len() + 2
            };
            let x_range = x0..x1;
            let x_format = |v: &f64| {
                if panel.x_ticks.is_empty() {
                    let t = format!("{v:.6}");
                    t.trim_end_matches('0').trim_end_matches('.').to_string()
                } else {
                    format!("{}", v.round() as i64)
                }
            };
            if panel.log_y {
                let y_range = (y0..y1).log_scale().with_key_points(log_ticks(y0, y1));
                let mut chart = builder
                    .build_cartesian_2d(x_range, y_range)
                    .map_err(|e| err(&e))?;
                let mut mesh = chart.configure_mesh();
                mesh.x_desc(panel.x_label)
                    .y_label_formatter(&|v| log_label(*v))
                    .x_label_formatter(&x_format)
                    .x_labels(x_labels);
                mesh.draw().map_err(|e| err(&e))?;
                draw_curves(&mut chart, panel, |y| y > 0.0 && y.is_finite(), &err)?;
            } else {
                let mut chart = builder
                    .build_cartesian_2d(x_range, y0..y1)
                    .map_err(|e| err(&e))?;
                let mut mesh = chart.configure_mesh();
                mesh.x_desc(panel.x_label)
                    .x_label_formatter(&x_format)
                    .y_label_formatter(&|v| linear_label(*v))
                    .x_labels(x_labels);
                mesh.draw().map_err(|e| err(&e))?;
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
        if panel.markers {
            chart
                .draw_series(
                    s.points
                        .iter()
                        .filter(|p| keep(p.1))
                        .map(|p| Circle::new(*p, 3, c.filled())),
                )
                .map_err(|e| err(&e))?;
        }
    }
    let (x_lo, x_hi) = {
        let r = chart.x_range();
        (r.start, r.end)
    };
    let (y_lo, y_hi) = {
        let r = chart.y_range();
        (r.start, r.end)
    };
    for m in panel.marks.iter().filter(|m| keep(m.y)) {
        // Labels of marks in the right third go to the left of the mark,
        // of marks in the top fifth below it.
        let width = 7 * m.label.chars().count() as i32;
        let dx = if m.x > x_lo + 0.66 * (x_hi - x_lo) {
            -width - 8
        } else {
            8
        };
        let top = if panel.log_y {
            m.y.ln() > y_lo.ln() + 0.8 * (y_hi.ln() - y_lo.ln())
        } else {
            m.y > y_lo + 0.8 * (y_hi - y_lo)
        };
        let dy = if top { 10 } else { -18 };
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((m.x, m.y))
                    + Circle::new((0, 0), 7, BLACK.stroke_width(2))
                    + Text::new(m.label.clone(), (dx, dy), ("sans-serif", 12)),
            ))
            .map_err(|e| err(&e))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(&e))?;
    Ok(())
}
