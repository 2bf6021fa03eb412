//! PNG line charts for the figures (open-loop predictions against the ground truth, drifts).
//! The font is embedded so that a figure renders the same on a machine without any fonts.

use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::path::Path;
use std::sync::Once;

/// One curve of a chart.
pub struct Curve {
    /// Legend entry.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// Dashed rather than solid.
    pub dashed: bool,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
}

/// Colours of the paper's figures: ground truth yellow, model blue.
pub const TRUTH: RGBColor = RGBColor(230, 170, 0);
/// The (unadapted) model.
pub const MODEL: RGBColor = RGBColor(30, 90, 200);
/// The adapted model.
pub const TUNED: RGBColor = RGBColor(210, 40, 40);
/// A second adapted model (the best of a sweep).
pub const BEST: RGBColor = RGBColor(20, 150, 70);

/// Output `i` of `outputs` against time, from sample `skip` on (the washout is not plotted).
pub fn output_points(
    outputs: &[Vec<f64>],
    signals: &lifelong::signals::Signals,
    i: usize,
    skip: usize,
) -> Vec<(f64, f64)> {
    outputs.iter().enumerate().skip(skip).map(|(k, y)| (signals.sample_time(k), y[i])).collect()
}

/// The outputs an adaptation figure shows: the paper's xA2 and xB2 for reactor 2 (its
/// Figures 5 and 6), every output for another plant.
fn figure_outputs(signals: &lifelong::signals::Signals) -> Vec<(usize, &str)> {
    let all: Vec<(usize, &str)> = signals.output_names().into_iter().enumerate().collect();
    let paper: Vec<(usize, &str)> = all.iter().copied().filter(|(_, n)| ["xA2", "xB2"].contains(n)).collect();
    if signals.name == "reactor2" && paper.len() == 2 {
        paper
    } else {
        all
    }
}

static FONT: Once = Once::new();

fn ensure_font() {
    FONT.call_once(|| {
        // The embedded font is valid; if registration ever failed, text would just be missing.
        let _ = register_font("sans-serif", FontStyle::Normal, include_bytes!("../assets/DejaVuSans.ttf"));
    });
}

/// Draws `curves` into a PNG at `path` (written whole or not at all).
pub fn line_chart(path: &Path, title: &str, x_label: &str, y_label: &str, curves: &[Curve]) -> Result<()> {
    chart(path, title, [x_label, y_label], curves, false)
}

/// As [`line_chart`], with a logarithmic y axis (every y must be > 0), for errors that span
/// decades.
pub fn log_line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
) -> Result<()> {
    if curves.iter().flat_map(|c| &c.points).any(|&(_, y)| y.is_nan() || y <= 0.0) {
        return Err(anyhow!("{}: a logarithmic axis needs every value > 0", path.display()));
    }
    chart(path, title, [x_label, y_label], curves, true)
}

fn chart(path: &Path, title: &str, labels: [&str; 2], curves: &[Curve], log_y: bool) -> Result<()> {
    ensure_font();
    let points = curves.iter().flat_map(|c| &c.points);
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in points {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if !(x0.is_finite() && x1 > x0) {
        return Err(anyhow!("nothing to plot in {}", path.display()));
    }
    let tmp = path.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, (1000, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        let mut builder = ChartBuilder::on(&root);
        builder.caption(title, ("sans-serif", 22)).margin(12).x_label_area_size(40).y_label_area_size(70);
        if log_y {
            let span = (y0 / 1.2)..(y1 * 1.2);
            let chart = builder.build_cartesian_2d(x0..x1, span.log_scale()).map_err(|e| anyhow!("{e}"))?;
            draw(chart, labels, curves)?;
        } else {
            let pad = ((y1 - y0) * 0.08).max(1e-9);
            let chart =
                builder.build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad)).map_err(|e| anyhow!("{e}"))?;
            draw(chart, labels, curves)?;
        }
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}

/// The mesh, the curves and their legend, on either kind of y axis.
fn draw<'a, Y>(
    mut chart: ChartContext<'a, BitMapBackend<'a>, Cartesian2d<plotters::coord::types::RangedCoordf64, Y>>,
    [x_label, y_label]: [&str; 2],
    curves: &[Curve],
) -> Result<()>
where
    Y: Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    for c in curves {
        let style = ShapeStyle { color: c.color.to_rgba(), filled: false, stroke_width: 2 };
        let series = if c.dashed {
            chart.draw_series(DashedLineSeries::new(c.points.iter().copied(), 6, 4, style))
        } else {
            chart.draw_series(LineSeries::new(c.points.iter().copied(), style))
        }
        .map_err(|e| anyhow!("{e}"))?;
        let color = c.color;
        series
            .label(c.label.as_str())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// Figures 5 and 6 of the paper: xA2 and xB2 on one drift sequence (every output, for another
/// plant), the ground truth against the unadapted and the adapted model, into
/// `dir/<prefix>_<output>.png`. Returns the files written.
pub fn adaptation_figures(
    dir: &Path,
    prefix: &str,
    unadapted: &lifelong::model_file::ModelFile,
    adapted: &lifelong::model_file::ModelFile,
    adapted_label: &str,
    sequence: &lifelong::data::Sequence,
) -> Result<Vec<std::path::PathBuf>> {
    use lifelong::evaluation::predict;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let (before, after) = (predict(unadapted, sequence)?, predict(adapted, sequence)?);
    let mut written = Vec::new();
    let signals = &unadapted.signals;
    for (i, name) in figure_outputs(signals) {
        let points = |ys: &[Vec<f64>]| output_points(ys, signals, i, lifelong::data::WASHOUT_SAMPLES);
        let curves = [
            Curve {
                label: "ground truth".into(),
                color: TRUTH,
                dashed: false,
                points: points(&sequence.outputs),
            },
            Curve { label: "unadapted".into(), color: MODEL, dashed: true, points: points(&before) },
            Curve { label: adapted_label.into(), color: TUNED, dashed: true, points: points(&after) },
        ];
        let path = dir.join(format!("{prefix}_{name}.png"));
        line_chart(&path, &format!("{name}: drifted plant, drift sequence 0"), "t [s]", name, &curves)?;
        written.push(path);
    }
    Ok(written)
}
