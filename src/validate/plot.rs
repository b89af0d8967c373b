//! Plots of a validation run (`casteljau validate --plot`), drawn with `plotters` into an RGB
//! buffer and encoded as PNG with `image`. Text uses the Ubuntu Light face the binary embeds.

use crate::error::{Error, Result};
use crate::validate::ValidationReport;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Plot size in pixels.
pub const SIZE: (u32, u32) = (1100, 1400);

/// Values below this are drawn at it (log axes have no zero).
const FLOOR: f64 = 1e-12;

const COLORS: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
];

fn font() -> Result<()> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE.get_or_init(|| {
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        )
        .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(plot_error("the embedded font could not be loaded"))
    }
}

fn plot_error<E: std::fmt::Debug>(e: E) -> Error {
    Error::InvalidArgument {
        name: "plot",
        reason: format!("drawing failed: {e:?}"),
    }
}

/// Log-axis range covering `values` (clamped to [`FLOOR`]) with a decade of room.
fn log_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .map(|v| v.max(FLOOR))
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if hi <= 0.0 {
        return FLOOR..1.0;
    }
    let lo = 10f64.powf(lo.log10().floor() - 0.5).max(FLOOR / 10.0);
    let hi = 10f64.powf(hi.log10().ceil() + 0.5);
    lo..hi
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// The series legend every panel draws.
fn legend<'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, BitMapBackend<'a>, CT>,
    position: SeriesLabelPosition,
) -> Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font(("sans-serif", 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(plot_error)
}

fn by_degree(
    area: &Area,
    caption: &str,
    y_desc: &str,
    series: &[(&str, &[f64])],
    reference: Option<(f64, &str)>,
) -> Result<()> {
    let range = log_range(
        series
            .iter()
            .flat_map(|s| s.1.iter().copied().filter(|v| *v > 0.0))
            .chain(reference.map(|r| r.0)),
    );
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 24))
        .margin(14)
        .x_label_area_size(46)
        .y_label_area_size(80)
        .build_cartesian_2d(0.5f64..31.5f64, range.log_scale())
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("degree")
        .y_desc(y_desc)
        .x_labels(16)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(plot_error)?;
    for (i, (name, values)) in series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let pts: Vec<(f64, f64)> = values
            .iter()
            .enumerate()
            .filter(|(_, v)| **v > 0.0)
            .map(|(d, v)| (d as f64, v.max(FLOOR)))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(plot_error)?
            .label(*name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
            });
        chart
            .draw_series(pts.iter().map(|p| Circle::new(*p, 3, color.filled())))
            .map_err(plot_error)?;
    }
    if let Some((level, name)) = reference {
        chart
            .draw_series(DashedLineSeries::new(
                [(0.5, level), (31.5, level)],
                8,
                5,
                BLACK.stroke_width(2),
            ))
            .map_err(plot_error)?
            .label(name)
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK.stroke_width(2)));
    }
    legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    Ok(())
}

fn along_t(area: &Area, report: &ValidationReport) -> Result<()> {
    let range = log_range(
        report
            .kernels
            .iter()
            .flat_map(|k| k.worst_along_t.iter().map(|p| p[1]).filter(|v| *v > 0.0)),
    );
    let mut chart = ChartBuilder::on(area)
        .caption(
            "Error along t of each kernel's worst segment",
            ("sans-serif", 24),
        )
        .margin(14)
        .x_label_area_size(46)
        .y_label_area_size(80)
        .build_cartesian_2d(0f64..1f64, range.log_scale())
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("normalized parameter (t − t₀) / (t₁ − t₀)")
        .y_desc("relative error")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(plot_error)?;
    for (i, k) in report.kernels.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let w = k.overall.worst_segment.unwrap_or(0);
        chart
            .draw_series(LineSeries::new(
                k.worst_along_t.iter().map(|p| (p[0], p[1].max(FLOOR))),
                color.stroke_width(2),
            ))
            .map_err(plot_error)?
            .label(format!("{} (segment {w})", k.kernel))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
            });
    }
    legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    Ok(())
}

fn adaptive_panel(area: &Area, caption: &str, a: &crate::validate::AdaptiveReport) -> Result<()> {
    let top = a
        .max_by_degree
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(a.threshold, f64::max)
        * 1.15;
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 24))
        .margin(14)
        .x_label_area_size(46)
        .y_label_area_size(80)
        .build_cartesian_2d(0.5f64..31.5f64, 0f64..top)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("degree")
        .y_desc("largest deviation / tolerance")
        .x_labels(16)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.2}"))
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(plot_error)?;
    let color = COLORS[0];
    chart
        .draw_series(
            a.max_by_degree
                .iter()
                .enumerate()
                .filter(|(_, v)| **v > 0.0 && v.is_finite())
                .map(|(d, v)| {
                    Rectangle::new(
                        [(d as f64 - 0.35, 0.0), (d as f64 + 0.35, *v)],
                        color.filled(),
                    )
                }),
        )
        .map_err(plot_error)?
        .label("measured (8 samples per chord)")
        .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 24, y + 6)], color.filled()));
    chart
        .draw_series(DashedLineSeries::new(
            [(0.5, a.threshold), (31.5, a.threshold)],
            8,
            5,
            BLACK.stroke_width(2),
        ))
        .map_err(plot_error)?
        .label("threshold (1 = the guarantee)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLACK.stroke_width(2)));
    legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    Ok(())
}

/// Draw the report's plots and return PNG bytes: largest relative error against degree per
/// kernel, error along t of each kernel's worst segment, and the adaptive deviation ÷ tolerance
/// against degree with the guarantee line.
pub fn validation_png(report: &ValidationReport) -> Result<Vec<u8>> {
    font()?;
    let (w, h) = SIZE;
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let title = format!(
            "casteljau validate — {} ({}), {} segments",
            report.adapter.name, report.adapter.backend, report.input.segments
        );
        let root = root
            .titled(&title, ("sans-serif", 26))
            .map_err(plot_error)?;
        let panels = root.split_evenly((3, 1));
        let series: Vec<(&str, &[f64])> = report
            .kernels
            .iter()
            .map(|k| (k.kernel, k.max_rel_by_degree.as_slice()))
            .collect();
        by_degree(
            &panels[0],
            &format!(
                "Largest relative error per degree ({} samples per segment)",
                report.samples
            ),
            "relative error",
            &series,
            Some((crate::eval::F32_EPS, "f32 unit roundoff 2^-24")),
        )?;
        along_t(&panels[1], report)?;
        let a = &report.adaptive;
        let caption = match &a.not_run {
            Some(_) => "Adaptive path not run (see report)".to_string(),
            None => format!(
                "Adaptive: largest deviation ÷ tolerance per degree (tolerance {:.3e})",
                a.tolerance
            ),
        };
        adaptive_panel(&panels[2], &caption, a)?;
        root.present().map_err(plot_error)?;
    }
    let img = image::RgbImage::from_raw(w, h, rgb).ok_or_else(|| plot_error("buffer size"))?;
    let mut out = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .map_err(plot_error)?;
    Ok(out)
}
