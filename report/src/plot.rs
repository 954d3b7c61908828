//! Charts as SVG, drawn with `plotters`: line charts (curves over epochs or thresholds, with
//! vertical markers for events such as a learning-rate change), histograms and bar charts. A
//! figure is a grid of panels in one SVG file. Text stays `<text>` elements, laid out by the
//! browser, so no font is linked into the program.

use plotters::coord::Shift;
use plotters::prelude::*;
use scenes::{Error, Result};

/// One panel's size in pixels.
pub const PANEL_SIZE: (u32, u32) = (520, 340);

/// One named curve: `(x, y)` points in drawing order; non-finite points are left out.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// A vertical line at `x` with a label (an event such as a schedule change).
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    pub x: f64,
    pub label: String,
}

/// Curves over a shared x axis.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LineChart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub markers: Vec<Marker>,
    /// The x range drawn; `None` spans the data.
    pub x_range: Option<(f64, f64)>,
    /// The y range drawn; `None` spans the data (from 0 when the data are non-negative).
    pub y_range: Option<(f64, f64)>,
    /// The x values are counts (epochs): ticks at whole numbers only.
    pub integer_x: bool,
}

/// Counts of values in consecutive bins `[edges[i], edges[i + 1])`.
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    pub title: String,
    pub x_label: String,
    pub edges: Vec<f64>,
    pub counts: Vec<u64>,
}

impl Histogram {
    /// `values` in `bins` equal bins over `[lo, hi]`; values beyond the range go to the
    /// outermost bins (so nothing is silently dropped), non-finite values are left out.
    pub fn of(title: &str, x_label: &str, values: &[f64], lo: f64, hi: f64, bins: usize) -> Self {
        let bins = bins.max(1);
        let width = (hi - lo) / bins as f64;
        let edges = (0..=bins).map(|i| lo + width * i as f64).collect();
        let mut counts = vec![0u64; bins];
        for &v in values.iter().filter(|v| v.is_finite()) {
            let i = if width > 0.0 {
                ((v - lo) / width).floor().clamp(0.0, (bins - 1) as f64) as usize
            } else {
                0
            };
            counts[i] += 1;
        }
        Histogram {
            title: title.into(),
            x_label: x_label.into(),
            edges,
            counts,
        }
    }

    /// Values counted.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }
}

/// One bar per named category.
#[derive(Debug, Clone, PartialEq)]
pub struct Bars {
    pub title: String,
    pub y_label: String,
    pub bars: Vec<(String, f64)>,
}

/// A panel of a figure.
#[derive(Debug, Clone, PartialEq)]
pub enum Plot {
    Line(LineChart),
    Histogram(Histogram),
    Bars(Bars),
}

/// `plots` as one SVG document, `columns` panels a row.
pub fn figure_svg(plots: &[Plot], columns: usize) -> Result<String> {
    let columns = columns.clamp(1, plots.len().max(1));
    let rows = plots.len().div_ceil(columns).max(1);
    let size = (PANEL_SIZE.0 * columns as u32, PANEL_SIZE.1 * rows as u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let panels = root.split_evenly((rows, columns));
        for (plot, area) in plots.iter().zip(&panels) {
            match plot {
                Plot::Line(c) => draw_line_chart(area, c),
                Plot::Histogram(h) => draw_histogram(area, h),
                Plot::Bars(b) => draw_bars(area, b),
            }
            .map_err(plot_error)?;
        }
        root.present().map_err(plot_error)?;
    }
    Ok(svg)
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type DrawResult = std::result::Result<(), DrawingAreaErrorKind<std::io::Error>>;

fn plot_error(e: DrawingAreaErrorKind<std::io::Error>) -> Error {
    Error::Invalid(format!("drawing a plot: {e}"))
}

/// The colour of series `i` (the first ones are the usual plotting colours).
pub fn series_colour(i: usize) -> RGBColor {
    const COLOURS: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    COLOURS[i % COLOURS.len()]
}

/// `[lo, hi]` widened so that it is not empty, and padded by 5 % above.
fn span(values: impl Iterator<Item = f64>, from_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if from_zero && lo >= 0.0 {
        lo = 0.0;
    }
    if hi - lo < 1e-12 && from_zero && lo >= 0.0 {
        return (0.0, (hi * 1.1).max(1.0));
    }
    if hi - lo < 1e-12 {
        let pad = if hi.abs() > 0.0 { hi.abs() * 0.1 } else { 1.0 };
        return (lo - pad, hi + pad);
    }
    (lo, hi + (hi - lo) * 0.05)
}

/// A tick label without trailing zeros (`14`, `0.25`, `1.5e-5` stays as written by `{}`).
fn tidy_label(v: f64) -> String {
    if v != 0.0 && v.abs() < 1e-3 {
        return format!("{v:e}");
    }
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// A tick label for an axis of whole numbers: the number, or nothing between them.
fn whole_label(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        format!("{}", v.round() as i64)
    } else {
        String::new()
    }
}

fn no_data(area: &Area, title: &str) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    area.draw(&Text::new(
        format!("{title}: no data"),
        (w as i32 / 2 - 80, h as i32 / 2),
        ("sans-serif", 14),
    ))
}

fn draw_line_chart(area: &Area, c: &LineChart) -> DrawResult {
    let finite = |s: &Series| -> Vec<(f64, f64)> {
        s.points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect()
    };
    let series: Vec<(&str, Vec<(f64, f64)>)> = c
        .series
        .iter()
        .map(|s| (s.label.as_str(), finite(s)))
        .collect();
    if series.iter().all(|(_, p)| p.is_empty()) {
        return no_data(area, &c.title);
    }
    let all = || series.iter().flat_map(|(_, p)| p.iter());
    let (x0, x1) = c.x_range.unwrap_or_else(|| {
        let (lo, hi) = span(all().map(|p| p.0), false);
        (lo, hi)
    });
    let (y0, y1) = c.y_range.unwrap_or_else(|| span(all().map(|p| p.1), true));
    let mut chart = ChartBuilder::on(area)
        .caption(&c.title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let whole = |v: &f64| whole_label(*v);
    let tidy = |v: &f64| tidy_label(*v);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(&c.x_label)
        .y_desc(&c.y_label)
        .x_label_formatter(&tidy)
        .y_label_formatter(&tidy)
        .light_line_style(WHITE.mix(0.0));
    if c.integer_x {
        mesh.x_labels(((x1 - x0).floor() as usize + 1).clamp(2, 12))
            .x_label_formatter(&whole);
    }
    mesh.draw()?;
    for m in c.markers.iter().filter(|m| m.x >= x0 && m.x <= x1) {
        let grey = RGBColor(120, 120, 120);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(m.x, y0), (m.x, y1)],
            grey.stroke_width(1),
        )))?;
        chart.draw_series(std::iter::once(Text::new(
            m.label.clone(),
            (m.x, y1),
            ("sans-serif", 11).into_font().color(&grey),
        )))?;
    }
    for (i, (label, points)) in series.into_iter().enumerate() {
        let colour = series_colour(i);
        let drawn = chart.draw_series(LineSeries::new(points, colour.stroke_width(2)))?;
        drawn.label(label).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
        });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .label_font(("sans-serif", 12))
        .draw()?;
    Ok(())
}

fn draw_histogram(area: &Area, h: &Histogram) -> DrawResult {
    if h.counts.is_empty() || h.edges.len() != h.counts.len() + 1 || h.total() == 0 {
        return no_data(area, &h.title);
    }
    let (x0, x1) = (h.edges[0], h.edges[h.edges.len() - 1]);
    let top = *h.counts.iter().max().expect("non-empty") as f64 * 1.08;
    let mut chart = ChartBuilder::on(area)
        .caption(&h.title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, 0.0..top)?;
    let whole = |v: &f64| whole_label(*v);
    let tidy = |v: &f64| tidy_label(*v);
    chart
        .configure_mesh()
        .x_label_formatter(&tidy)
        .x_desc(&h.x_label)
        .y_desc("count")
        .y_labels((top as usize + 1).clamp(2, 10))
        .y_label_formatter(&whole)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    let fill = series_colour(0).mix(0.75).filled();
    chart.draw_series(
        h.counts
            .iter()
            .enumerate()
            .map(|(i, &n)| Rectangle::new([(h.edges[i], 0.0), (h.edges[i + 1], n as f64)], fill)),
    )?;
    Ok(())
}

fn draw_bars(area: &Area, b: &Bars) -> DrawResult {
    if b.bars.is_empty() {
        return no_data(area, &b.title);
    }
    let n = b.bars.len();
    let top = span(b.bars.iter().map(|(_, v)| *v), true).1;
    let names: Vec<String> = b.bars.iter().map(|(name, _)| name.clone()).collect();
    let mut chart = ChartBuilder::on(area)
        .caption(&b.title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(-0.5..n as f64 - 0.5, 0.0..top)?;
    let label = move |x: &f64| {
        let i = x.round();
        if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < names.len() {
            names[i as usize].clone()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .x_labels(n.min(24))
        .x_label_formatter(&label)
        .y_label_formatter(&|v: &f64| tidy_label(*v))
        .y_desc(&b.y_label)
        .disable_x_mesh()
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    let fill = series_colour(0).mix(0.75).filled();
    chart.draw_series(b.bars.iter().enumerate().map(|(i, (_, v))| {
        Rectangle::new([(i as f64 - 0.38, 0.0), (i as f64 + 0.38, *v)], fill)
    }))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_drop_trailing_zeros() {
        assert_eq!(tidy_label(14.0), "14");
        assert_eq!(tidy_label(0.25), "0.25");
        assert_eq!(tidy_label(-0.0), "0");
        assert_eq!(tidy_label(1.5e-5), "1.5e-5");
        assert_eq!(whole_label(3.0), "3");
        assert_eq!(whole_label(2.5), "");
    }

    #[test]
    fn histogram_counts_every_finite_value_once() {
        let h = Histogram::of(
            "t",
            "x",
            &[0.0, 0.05, 0.5, 0.99, 1.0, 7.0, -3.0, f64::NAN],
            0.0,
            1.0,
            10,
        );
        assert_eq!(h.counts.len(), 10);
        assert_eq!(h.total(), 7);
        // -3 and 0 and 0.05 in the first bin; 0.99, 1.0 and 7 in the last.
        assert_eq!(h.counts[0], 3);
        assert_eq!(h.counts[9], 3);
        assert_eq!(h.counts[5], 1);
    }

    #[test]
    fn a_figure_holds_every_panel_and_escapes_its_text() {
        let plots = vec![
            Plot::Line(LineChart {
                title: "loss <train & val>".into(),
                x_label: "epoch".into(),
                y_label: "m".into(),
                series: vec![Series {
                    label: "train".into(),
                    points: vec![(1.0, 0.5), (2.0, 0.25), (3.0, f64::NAN)],
                }],
                markers: vec![Marker {
                    x: 2.0,
                    label: "refiner".into(),
                }],
                ..Default::default()
            }),
            Plot::Histogram(Histogram::of("visib", "fraction", &[0.2, 0.4], 0.0, 1.0, 5)),
            Plot::Bars(Bars {
                title: "instances".into(),
                y_label: "count".into(),
                bars: vec![("banana".into(), 3.0), ("drill".into(), 5.0)],
            }),
            Plot::Line(LineChart {
                title: "empty".into(),
                ..Default::default()
            }),
        ];
        let svg = figure_svg(&plots, 2).unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains(&format!("width=\"{}\"", PANEL_SIZE.0 * 2)));
        assert!(svg.contains("loss &lt;train &amp; val&gt;"));
        assert!(!svg.contains("<train"));
        for text in ["refiner", "banana", "drill", "empty: no data", "visib"] {
            assert!(svg.contains(text), "{text} missing");
        }
        // Five histogram bins, two bars.
        assert!(svg.matches("<polyline").count() >= 1);
    }
}
