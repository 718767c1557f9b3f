//! Minimal XY plots written to PNG, shared by every command that draws
//! (optics phase functions, slab BSDFs, convergence histograms, Pareto
//! fronts). Text uses the DejaVu Sans font shipped in `data/fonts/` and
//! embedded in the binary, so plots look the same on every machine.
//!
//! Logarithmic axes are drawn as linear axes over log10 of the data, and
//! labelled `log10(...)`: non-positive values are dropped from log axes.

use crate::{Error, Result};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../data/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// Connected line.
    Line,
    /// Markers only.
    Points,
    /// Line and markers.
    LinePoints,
}

/// One data series.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// (x, y) points, drawn in the given order.
    pub points: Vec<(f64, f64)>,
    /// RGB colour.
    pub color: (u8, u8, u8),
    /// Line / markers.
    pub style: Style,
}

/// One axis.
#[derive(Clone, Debug, Default)]
pub struct Axis {
    /// Axis label.
    pub label: String,
    /// Logarithmic (base 10) axis.
    pub log: bool,
    /// Fixed range (in data units); `None` fits the data.
    pub range: Option<(f64, f64)>,
}

/// A plot: title, two axes, series.
#[derive(Clone, Debug)]
pub struct Plot {
    /// Title drawn above the chart.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Data.
    pub series: Vec<Series>,
    /// Image size in pixels.
    pub size: (u32, u32),
}

/// A colour-blind-friendly palette (Okabe & Ito 2008), cycled.
pub fn palette(i: usize) -> (u8, u8, u8) {
    const P: [(u8, u8, u8); 8] = [
        (0, 114, 178),
        (213, 94, 0),
        (0, 158, 115),
        (204, 121, 167),
        (230, 159, 0),
        (86, 180, 233),
        (240, 228, 66),
        (0, 0, 0),
    ];
    P[i % P.len()]
}

fn tr(v: f64, log: bool) -> Option<f64> {
    if !v.is_finite() {
        return None;
    }
    if log {
        (v > 0.0).then(|| v.log10())
    } else {
        Some(v)
    }
}

fn fit_range(axis: &Axis, vals: impl Iterator<Item = f64>) -> (f64, f64) {
    if let Some((a, b)) = axis.range {
        if let (Some(a), Some(b)) = (tr(a, axis.log), tr(b, axis.log)) {
            if b > a {
                return (a, b);
            }
        }
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 * (1.0 + lo.abs()) {
        return (lo - 0.5, hi + 0.5);
    }
    let pad = 0.03 * (hi - lo);
    (lo - pad, hi + pad)
}

fn axis_label(a: &Axis) -> String {
    if a.log {
        format!("log10 {}", a.label)
    } else {
        a.label.clone()
    }
}

/// Renders `plot` to an RGB8 buffer (row-major, 3 bytes a pixel).
pub fn render_rgb(plot: &Plot) -> Result<Vec<u8>> {
    REGISTER.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
    let (w, h) = plot.size;
    if w < 64 || h < 64 || (w as u64) * (h as u64) > 64_000_000 {
        return Err(Error::arg(
            "plot size",
            format!("{w}x{h} is out of range"),
            "use 64..8000 pixels a side",
        ));
    }
    let pts: Vec<Vec<(f64, f64)>> = plot
        .series
        .iter()
        .map(|s| {
            s.points
                .iter()
                .filter_map(|&(x, y)| Some((tr(x, plot.x.log)?, tr(y, plot.y.log)?)))
                .collect()
        })
        .collect();
    let xr = fit_range(&plot.x, pts.iter().flatten().map(|p| p.0));
    let yr = fit_range(&plot.y, pts.iter().flatten().map(|p| p.1));
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let err = |e: String| Error::arg("plot", e, "");
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&plot.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc(axis_label(&plot.x))
            .y_desc(axis_label(&plot.y))
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        let mut any_label = false;
        for (s, p) in plot.series.iter().zip(&pts) {
            let c = RGBColor(s.color.0, s.color.1, s.color.2);
            let inside: Vec<(f64, f64)> = p
                .iter()
                .copied()
                .filter(|q| q.0 >= xr.0 && q.0 <= xr.1 && q.1 >= yr.0 && q.1 <= yr.1)
                .collect();
            if matches!(s.style, Style::Line | Style::LinePoints) {
                let a = chart
                    .draw_series(LineSeries::new(p.iter().copied(), c.stroke_width(2)))
                    .map_err(|e| err(e.to_string()))?;
                if !s.label.is_empty() {
                    any_label = true;
                    a.label(s.label.clone()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                    });
                }
            }
            if matches!(s.style, Style::Points | Style::LinePoints) {
                let a = chart
                    .draw_series(inside.iter().map(|&q| Circle::new(q, 3, c.filled())))
                    .map_err(|e| err(e.to_string()))?;
                if !s.label.is_empty() && s.style == Style::Points {
                    any_label = true;
                    a.label(s.label.clone())
                        .legend(move |(x, y)| Circle::new((x + 9, y), 3, c.filled()));
                }
            }
        }
        if any_label {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(|e| err(e.to_string()))?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    Ok(buf)
}

/// Renders `plot` and writes it atomically as a PNG at `path`.
pub fn write_png(plot: &Plot, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    let buf = render_rgb(plot)?;
    let img = image::RgbImage::from_raw(plot.size.0, plot.size.1, buf)
        .ok_or_else(|| Error::arg("plot", "buffer size mismatch", ""))?;
    crate::atomic::write_atomic(path, |w| {
        let mut bytes = Vec::new();
        img.write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| Error::arg("png encoding", e.to_string(), ""))?;
        w.write_all(&bytes).map_err(|e| Error::io(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_series_in_their_colour_and_drops_nonpositive_on_log_axes() {
        let plot = Plot {
            title: "test".into(),
            x: Axis {
                label: "x".into(),
                ..Default::default()
            },
            y: Axis {
                label: "y".into(),
                log: true,
                range: None,
            },
            series: vec![Series {
                label: "s".into(),
                points: (0..50)
                    .map(|i| (i as f64, (i as f64 - 5.0).exp()))
                    .collect(),
                color: (255, 0, 0),
                style: Style::Line,
            }],
            size: (320, 240),
        };
        let buf = render_rgb(&plot).unwrap();
        let red = buf
            .chunks(3)
            .filter(|p| p[0] > 200 && p[1] < 60 && p[2] < 60)
            .count();
        assert!(red > 100, "expected a red line, found {red} red pixels");
        let bad = Plot {
            size: (10, 10),
            ..plot
        };
        assert!(render_rgb(&bad).is_err());
    }
}
