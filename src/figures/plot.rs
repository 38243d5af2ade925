//! Plot helpers on plotters (PNG + SVG, committed DejaVu Sans through ab_glyph so no system font
//! library is needed): line charts with 95 % bands, reference lines, and heat maps.

use crate::io::write_atomic;
use ndarray::Array2;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

/// Registers the committed font as "sans-serif" (once).
pub fn init_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| ())
            .expect("valid TTF");
    });
}

/// Colour-blind-safe palette (Okabe–Ito).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

/// One curve: mean with an optional 95 % band.
#[derive(Debug, Clone)]
pub struct Curve {
    pub label: String,
    pub color: RGBColor,
    pub points: Vec<(f64, f64)>,
    /// `(x, low, high)` of the band.
    pub band: Vec<(f64, f64, f64)>,
    pub dashed: bool,
    pub markers: bool,
}

impl Curve {
    pub fn new(label: impl Into<String>, color: RGBColor) -> Self {
        Self {
            label: label.into(),
            color,
            points: Vec::new(),
            band: Vec::new(),
            dashed: false,
            markers: true,
        }
    }
}

/// One panel of a line chart.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub curves: Vec<Curve>,
    /// Horizontal reference lines `(label, y, colour)`.
    pub hlines: Vec<(String, f64, RGBColor)>,
    /// Vertical reference lines `(label, x)`.
    pub vlines: Vec<(String, f64)>,
    pub log_x: bool,
    pub log_y: bool,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    /// Legend in the upper-left corner instead of the lower-right one.
    pub legend_upper_left: bool,
}

pub(crate) fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("plotting: {e:?}")
}

/// Tick label: plain with ≤ 3 significant decimals, scientific on log axes outside 10⁻³…10⁴.
fn tick(v: f64, log: bool) -> String {
    if log && v != 0.0 && !(1e-3..1e4).contains(&v.abs()) {
        return format!("{v:.0e}");
    }
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

fn ranges(p: &Panel) -> ((f64, f64), (f64, f64)) {
    let xs = p
        .curves
        .iter()
        .flat_map(|c| c.points.iter().map(|q| q.0))
        .chain(p.vlines.iter().map(|v| v.1));
    let ys = p
        .curves
        .iter()
        .flat_map(|c| {
            c.points
                .iter()
                .map(|q| q.1)
                .chain(c.band.iter().flat_map(|b| [b.1, b.2]))
        })
        .chain(p.hlines.iter().map(|h| h.1))
        .filter(|v| v.is_finite() && (!p.log_y || *v > 0.0));
    let (mut x0, mut x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    let (mut y0, mut y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    if !y0.is_finite() {
        (y0, y1) = (0.0, 1.0);
    }
    if p.log_y {
        (y0, y1) = (y0 / 1.5, y1 * 1.5);
    } else {
        let pad = ((y1 - y0) * 0.06).max(1e-6);
        (y0, y1) = (y0 - pad, y1 + pad);
    }
    if !p.log_x {
        let pad = ((x1 - x0) * 0.03).max(1e-6);
        (x0, x1) = (x0 - pad, x1 + pad);
    }
    (p.x_range.unwrap_or((x0, x1)), p.y_range.unwrap_or((y0, y1)))
}

pub(crate) fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let ((x0, x1), (y0, y1)) = ranges(p);
    let mut b = ChartBuilder::on(area);
    b.caption(&p.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(72);
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(p.x_label.as_str())
                .y_desc(p.y_label.as_str())
                .label_style(("sans-serif", 15))
                .axis_desc_style(("sans-serif", 17))
                .light_line_style(TRANSPARENT)
                .bold_line_style(RGBColor(225, 225, 225))
                .x_label_formatter(&|v| tick(*v, p.log_x))
                .y_label_formatter(&|v| tick(*v, p.log_y))
                .draw()
                .map_err(err)?;
            for c in &p.curves {
                if c.band.len() >= 2 {
                    let clip = |v: f64| v.clamp(y0, y1);
                    let mut poly: Vec<(f64, f64)> =
                        c.band.iter().map(|b| (b.0, clip(b.1))).collect();
                    poly.extend(c.band.iter().rev().map(|b| (b.0, clip(b.2))));
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            poly,
                            c.color.mix(0.18).filled(),
                        )))
                        .map_err(err)?;
                }
                let style = ShapeStyle {
                    color: c.color.to_rgba(),
                    filled: false,
                    stroke_width: 2,
                };
                let s = if c.dashed {
                    chart
                        .draw_series(DashedLineSeries::new(c.points.iter().copied(), 8, 5, style))
                        .map_err(err)?
                } else {
                    chart
                        .draw_series(LineSeries::new(c.points.iter().copied(), style))
                        .map_err(err)?
                };
                let col = c.color;
                if !c.label.is_empty() {
                    s.label(c.label.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                    });
                }
                if c.markers {
                    chart
                        .draw_series(
                            c.points
                                .iter()
                                .map(|&(x, y)| Circle::new((x, y), 3, c.color.filled())),
                        )
                        .map_err(err)?;
                }
            }
            for (label, y, col) in &p.hlines {
                let col = *col;
                let s = chart
                    .draw_series(DashedLineSeries::new(
                        [(x0, *y), (x1, *y)],
                        4,
                        4,
                        col.stroke_width(1),
                    ))
                    .map_err(err)?;
                if !label.is_empty() {
                    s.label(label.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(1))
                    });
                }
            }
            for (label, x) in &p.vlines {
                let grey = RGBColor(120, 120, 120);
                chart
                    .draw_series(DashedLineSeries::new(
                        [(*x, y0), (*x, y1)],
                        4,
                        4,
                        grey.stroke_width(1),
                    ))
                    .map_err(err)?
                    .label(label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(1))
                    });
            }
            chart
                .configure_series_labels()
                .label_font(("sans-serif", 14))
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(180, 180, 180))
                .position(if p.legend_upper_left {
                    SeriesLabelPosition::UpperLeft
                } else {
                    SeriesLabelPosition::LowerRight
                })
                .draw()
                .map_err(err)?;
        }};
    }
    match (p.log_x, p.log_y) {
        (false, false) => body!(b.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?),
        (true, false) => body!(
            b.build_cartesian_2d((x0..x1).log_scale(), y0..y1)
                .map_err(err)?
        ),
        (false, true) => body!(
            b.build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                .map_err(err)?
        ),
        (true, true) => body!(
            b.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                .map_err(err)?
        ),
    }
    Ok(())
}

/// Something that draws itself on any plotters backend.
pub trait Painter {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static;
}

/// The chart [`category_chart`] makes: f64 axes, categories at integer x.
pub type CategoryChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A chart of named categories at x = 0, 1, …, its y axis `y` described by `y_desc`, mesh drawn.
pub fn category_chart<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    title: &str,
    names: &[&str],
    y: std::ops::Range<f64>,
    y_desc: &str,
) -> anyhow::Result<CategoryChart<'a, DB>>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5f64..(names.len() as f64 - 0.5), y)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(names.len())
        .x_label_formatter(&|x| {
            let i = x.round();
            let name = (i >= 0.0 && (x - i).abs() < 1e-6).then(|| names.get(i as usize));
            name.flatten().map_or(String::new(), |s| s.to_string())
        })
        .y_desc(y_desc)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    Ok(chart)
}

/// The series legend of a [`category_chart`] at `position`.
pub fn category_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut CategoryChart<'a, DB>,
    position: SeriesLabelPosition,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(err)
}

/// Renders a painter to `stem.png` and `stem.svg`, each written atomically.
pub fn save<P: Painter>(stem: &Path, size: (u32, u32), painter: &P) -> anyhow::Result<()> {
    init_font();
    if let Some(d) = stem.parent() {
        std::fs::create_dir_all(d)?;
    }
    let tmp = stem.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        painter.paint(&root)?;
        root.present().map_err(err)?;
    }
    std::fs::rename(&tmp, stem.with_extension("png"))?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        painter.paint(&root)?;
        root.present().map_err(err)?;
    }
    Ok(write_atomic(&stem.with_extension("svg"), svg.as_bytes())?)
}

struct Panels<'a>(&'a str, &'a [Panel]);

impl Painter for Panels<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let root = root.titled(self.0, ("sans-serif", 26)).map_err(err)?;
        let areas = root.split_evenly((1, self.1.len()));
        for (a, p) in areas.iter().zip(self.1) {
            draw_panel(a, p)?;
        }
        Ok(())
    }
}

/// A figure of panels side by side, PNG + SVG.
pub fn line_figure(
    stem: &Path,
    title: &str,
    panels: &[Panel],
    panel_size: (u32, u32),
) -> anyhow::Result<()> {
    let size = (panel_size.0 * panels.len() as u32, panel_size.1 + 40);
    save(stem, size, &Panels(title, panels))
}

/// One heat map: title, image (row 0 at the bottom), axis extent `(x0, x1, y0, y1)` and labels.
#[derive(Debug, Clone)]
pub struct Heat {
    pub title: String,
    pub image: Array2<f64>,
    pub extent: (f64, f64, f64, f64),
    pub x_label: String,
    pub y_label: String,
}

struct Heats<'a> {
    title: &'a str,
    maps: &'a [Heat],
    lo: f64,
    hi: f64,
    unit: &'a str,
}

impl Painter for Heats<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let (lo, hi) = (self.lo, self.hi);
        let root = root.titled(self.title, ("sans-serif", 26)).map_err(err)?;
        let (main, bar) = root.split_horizontally(root.dim_in_pixel().0 as i32 - 110);
        let areas = main.split_evenly((1, self.maps.len()));
        let norm = |v: f64| ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
        for (a, m) in areas.iter().zip(self.maps) {
            let (x0, x1, y0, y1) = m.extent;
            let mut chart = ChartBuilder::on(a)
                .caption(&m.title, ("sans-serif", 20))
                .margin(10)
                .x_label_area_size(44)
                .y_label_area_size(56)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(m.x_label.as_str())
                .y_desc(m.y_label.as_str())
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 16))
                .draw()
                .map_err(err)?;
            let (rows, cols) = m.image.dim();
            let (dx, dy) = ((x1 - x0) / cols as f64, (y1 - y0) / rows as f64);
            chart
                .draw_series(m.image.indexed_iter().map(|((i, j), v)| {
                    let x = x0 + j as f64 * dx;
                    let y = y0 + i as f64 * dy;
                    let c = if v.is_finite() {
                        ViridisRGB::get_color_normalized(norm(*v), 0.0, 1.0)
                    } else {
                        RGBColor(255, 255, 255)
                    };
                    Rectangle::new([(x, y), (x + dx, y + dy)], c.filled())
                }))
                .map_err(err)?;
        }
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(54)
            .margin_right(8)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..1.0, lo..hi)
            .map_err(err)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(self.unit)
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        let steps = 100;
        cb.draw_series((0..steps).map(|k| {
            let a = lo + (hi - lo) * k as f64 / steps as f64;
            let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                ViridisRGB::get_color_normalized(k as f64 / steps as f64, 0.0, 1.0).filled(),
            )
        }))
        .map_err(err)?;
        Ok(())
    }
}

/// Heat maps side by side on a shared colour scale `[lo, hi]`, with a colour bar labelled `unit`.
pub fn heat_figure(
    stem: &Path,
    title: &str,
    maps: &[Heat],
    lo: f64,
    hi: f64,
    unit: &str,
    panel: u32,
) -> anyhow::Result<()> {
    let size = (panel * maps.len() as u32 + 110, panel + 40);
    save(
        stem,
        size,
        &Heats {
            title,
            maps,
            lo,
            hi,
            unit,
        },
    )
}
