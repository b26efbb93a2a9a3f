//! Plots of runs: trajectory maps in the style of the paper's Fig. 4 and Fig. 5 (walls, each robot's
//! path in its own colour, start and end poses), and general x–y and bar charts for reports and sweeps.
//!
//! Everything is drawn with `plotters`. Text is measured and rasterised with a subset of DejaVu Sans
//! that is embedded in the binary (`assets/DejaVuSans-subset.ttf`, licence in
//! `assets/LICENSE-DejaVu.txt`), so plotting never depends on the fonts of the machine. SVG files name
//! the generic `sans-serif` family and are rendered with whatever sans-serif font the viewer has.
//!
//! PNGs are rendered by plotters' bitmap backend, except for lines wider than a pixel (paths, walls,
//! heading ticks), which this module rasterises itself: plotters' own wide-line fill breaks up long
//! paths. SVGs keep plotters' polylines.
//!
//! The functions render a picture into memory and return the bytes of the file (SVG text, PNG data);
//! this crate does no I/O, so callers write the bytes atomically (`wallfollow_fsio::write_atomic`) and
//! a failure never leaves a half-written plot behind.
//!
//! Units: world coordinates and radii are metres, headings radians (counter-clockwise from +x), image
//! sizes pixels (SVG user units).
#![forbid(unsafe_code)]

use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// The embedded font: a Latin, Latin-1 and Greek subset of DejaVu Sans 2.37.
static FONT_TTF: &[u8] = include_bytes!("../assets/DejaVuSans-subset.ttf");

/// Font family every text of the plots uses (the embedded font is registered under this name).
const FAMILY: &str = "sans-serif";

/// Longest side of the plotting area of a trajectory plot, pixels.
const TRAJ_LONG_SIDE_PX: f64 = 760.0;
/// Shortest side of the plotting area of a trajectory plot, pixels (thin worlds get slack around them).
const TRAJ_SHORT_SIDE_PX: f64 = 300.0;
/// Height of the title strip, pixels.
const TITLE_H: u32 = 44;
/// Outer margin of every chart, pixels.
const MARGIN: u32 = 12;
/// Width reserved for the y tick labels and the y axis description, pixels.
const Y_LABEL_AREA: u32 = 70;
/// Height reserved for the x tick labels and the x axis description, pixels.
const X_LABEL_AREA: u32 = 56;
/// Height reserved for the category names of a bar chart (which has no x axis description), pixels.
const BAR_X_LABEL_AREA: u32 = 36;
/// Size of the title font (plotters size units; about pixels of ascent plus descent).
const TITLE_FONT: f64 = 24.0;
/// Size of the axis description font.
const DESC_FONT: f64 = 18.0;
/// Size of the tick label and legend font.
const LABEL_FONT: f64 = 16.0;
/// Smallest drawn body radius, pixels, so that tiny robots stay visible.
const MIN_BODY_PX: f64 = 4.0;
/// Most robot rows in a trajectory plot's legend: with more robots, the first
/// `LEGEND_ROBOTS - 1` are listed and a last row says how many more there are, so that
/// the image size and the legend do not grow with the number of robots.
pub const LEGEND_ROBOTS: usize = 24;
/// The last legend row of a trajectory plot with more than [`LEGEND_ROBOTS`] robots.
fn more_robots(n: usize) -> String {
    format!("+ {n} more robots")
}
/// Path points closer than this to the last drawn one are skipped, metres.
const DECIMATE_M: f64 = 0.001;

/// Colour of the walls.
const WALL_COLOR: RGBColor = RGBColor(40, 40, 40);
/// Colour of the grid lines.
const GRID_COLOR: RGBColor = RGBColor(225, 225, 225);
/// Colour of the axes and of the text.
const INK: RGBColor = RGBColor(30, 30, 30);
/// Colour of the legend's generic start and end markers.
const NEUTRAL: RGBColor = RGBColor(110, 110, 110);

/// An sRGB colour, 8 bits a channel (red, green, blue).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl Rgb {
    fn plotters(self) -> RGBColor {
        RGBColor(self.0, self.1, self.2)
    }
}

/// One robot of a trajectory plot.
#[derive(Debug, Clone, Copy)]
pub struct PlotRobot<'a> {
    /// Name shown in the legend.
    pub name: &'a str,
    /// Colour of its path and pose markers.
    pub color: Rgb,
    /// Positions of its reference point over time, world frame, metres. Non-finite points break the
    /// line.
    pub path: &'a [[f64; 2]],
    /// Start pose: x, y in metres, heading theta in radians. Drawn as a hollow circle (paths under it
    /// keep their colours) with a heading tick from its centre out past the rim; not drawn unless all
    /// three are finite.
    pub start: [f64; 3],
    /// End pose: x, y in metres, heading theta in radians. Drawn as a filled circle with a heading
    /// tick, white inside the circle and in the robot's colour past the rim; not drawn unless all
    /// three are finite.
    pub end: [f64; 3],
    /// Body radius, metres (the pose circles are drawn at this size).
    pub radius_m: f64,
}

/// A map of walls and robot trajectories (the paper's Fig. 4 and Fig. 5).
#[derive(Debug, Clone, Copy)]
pub struct TrajectoryPlot<'a> {
    /// Title printed above the map.
    pub title: &'a str,
    /// Walls as polylines of vertices in metres; the flag is true for a closed polyline (its last
    /// vertex joins its first).
    pub walls: &'a [(Vec<[f64; 2]>, bool)],
    /// Robots, drawn in this order (later robots on top).
    pub robots: &'a [PlotRobot<'a>],
}

/// One line of an [`XyPlot`] or one colour of a [`BarPlot`].
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Name shown in the legend.
    pub label: &'a str,
    /// Colour of the line, markers and error bars.
    pub color: Rgb,
    /// Points as (x, centre, low, high) in the units of the axes: the line goes through (x, centre),
    /// usually a mean or median, and an error bar spans low..high. A non-finite centre breaks the line
    /// and drops the point; a non-finite low or high drops only its error bar.
    pub points: &'a [(f64, f64, f64, f64)],
}

/// A general chart of one or more series against a numeric x.
#[derive(Debug, Clone, Copy)]
pub struct XyPlot<'a> {
    /// Title printed above the chart.
    pub title: &'a str,
    /// Description of the x axis, units included, e.g. "noise σ (m)".
    pub x_label: &'a str,
    /// Description of the y axis, units included.
    pub y_label: &'a str,
    /// The series, drawn in this order.
    pub series: &'a [Series<'a>],
}

/// A grouped bar chart: one group of bars per category, one bar per series in each group (e.g. one
/// category per controller, one series per metric, or the other way round).
#[derive(Debug, Clone, Copy)]
pub struct BarPlot<'a> {
    /// Title printed above the chart.
    pub title: &'a str,
    /// Description of the y axis, units included.
    pub y_label: &'a str,
    /// Category names along the x axis.
    pub categories: &'a [&'a str],
    /// The series. Each point is (index, value, low, high): `index` is the category index (an integer
    /// stored as f64), the bar rises from 0 to `value` and an error bar spans low..high, all in the
    /// units of the y axis. Points with an out-of-range index or a non-finite value are skipped; a
    /// non-finite low or high drops only the error bar.
    pub series: &'a [Series<'a>],
}

/// Why a plot could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The plotting library failed while drawing or encoding.
    #[error("cannot draw plot: {0}")]
    Draw(String),
    /// The embedded font could not be parsed (it is part of the build, so this is a bug).
    #[error("the embedded plot font is invalid")]
    Font,
}

/// Colour of the robot with this index: red, green, blue, orange, purple, brown, pink, grey, olive and
/// cyan, then again from red. The first two match the paper's Fig. 5 (leader red, follower green).
pub fn default_color(index: usize) -> Rgb {
    const PALETTE: [Rgb; 10] = [
        Rgb(214, 39, 40),
        Rgb(44, 160, 44),
        Rgb(31, 119, 180),
        Rgb(255, 127, 14),
        Rgb(148, 103, 189),
        Rgb(140, 86, 75),
        Rgb(227, 119, 194),
        Rgb(127, 127, 127),
        Rgb(188, 189, 34),
        Rgb(23, 190, 207),
    ];
    PALETTE[index % PALETTE.len()]
}

/// Parses a colour: `#rrggbb` (hex digits, either case) or one of the CSS names red, green, blue,
/// black, white, orange, purple, brown, gray (or grey), cyan, magenta, with the CSS values. Surrounding
/// white space and the case of names are ignored. `None` for anything else.
pub fn parse_color(s: &str) -> Option<Rgb> {
    let s = s.trim();
    if let Some(hex) = s.strip_prefix('#') {
        if hex.len() != 6 || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
            return None;
        }
        let channel = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).ok();
        return Some(Rgb(channel(0)?, channel(2)?, channel(4)?));
    }
    let rgb = match s.to_ascii_lowercase().as_str() {
        "red" => Rgb(255, 0, 0),
        "green" => Rgb(0, 128, 0),
        "blue" => Rgb(0, 0, 255),
        "black" => Rgb(0, 0, 0),
        "white" => Rgb(255, 255, 255),
        "orange" => Rgb(255, 165, 0),
        "purple" => Rgb(128, 0, 128),
        "brown" => Rgb(165, 42, 42),
        "gray" | "grey" => Rgb(128, 128, 128),
        "cyan" => Rgb(0, 255, 255),
        "magenta" => Rgb(255, 0, 255),
        _ => return None,
    };
    Some(rgb)
}

/// Renders the trajectory map as an SVG document.
pub fn trajectory_svg(plot: &TrajectoryPlot) -> Result<String, PlotError> {
    let layout = TrajLayout::new(plot)?;
    render_svg(layout.size, |root| draw_trajectory(root, plot, &layout))
}

/// Renders the trajectory map as a PNG image (the bytes of the file), one pixel per SVG unit.
pub fn trajectory_png(plot: &TrajectoryPlot) -> Result<Vec<u8>, PlotError> {
    let layout = TrajLayout::new(plot)?;
    render_png(layout.size, |root| draw_trajectory(root, plot, &layout))
}

/// Renders the x–y chart as an SVG document: per series a line through the centre values, a marker
/// and a low..high error bar at every point, and a legend.
pub fn xy_svg(plot: &XyPlot) -> Result<String, PlotError> {
    let (size, legend) = xy_layout(plot)?;
    render_svg(size, |root| draw_xy(root, plot, legend))
}

/// Renders the x–y chart of [`xy_svg`] as a PNG image (the bytes of the file).
pub fn xy_png(plot: &XyPlot) -> Result<Vec<u8>, PlotError> {
    let (size, legend) = xy_layout(plot)?;
    render_png(size, |root| draw_xy(root, plot, legend))
}

/// Renders the grouped bar chart as an SVG document: bars from zero to the values, a low..high error
/// bar on each, category names under the groups and a legend.
pub fn bar_svg(plot: &BarPlot) -> Result<String, PlotError> {
    let (size, legend) = bar_layout(plot)?;
    render_svg(size, |root| draw_bars(root, plot, legend))
}

/// Renders the grouped bar chart of [`bar_svg`] as a PNG image (the bytes of the file).
pub fn bar_png(plot: &BarPlot) -> Result<Vec<u8>, PlotError> {
    let (size, legend) = bar_layout(plot)?;
    render_png(size, |root| draw_bars(root, plot, legend))
}

/// Image size and legend width of an x–y chart, pixels.
fn xy_layout(plot: &XyPlot) -> Result<((u32, u32), u32), PlotError> {
    ensure_font()?;
    let legend = legend_width(plot.series.iter().map(|s| s.label))?;
    Ok(((Y_LABEL_AREA + 2 * MARGIN + 720 + legend, TITLE_H + X_LABEL_AREA + 2 * MARGIN + 420), legend))
}

/// Image size and legend width of a bar chart, pixels: wider with more bars.
fn bar_layout(plot: &BarPlot) -> Result<((u32, u32), u32), PlotError> {
    ensure_font()?;
    let legend = legend_width(plot.series.iter().map(|s| s.label))?;
    let per_group = 40 + 28 * plot.series.len().max(1) as u32;
    let plot_w = (per_group * plot.categories.len().max(1) as u32).clamp(420, 1100);
    Ok(((Y_LABEL_AREA + 2 * MARGIN + plot_w + legend, TITLE_H + BAR_X_LABEL_AREA + 2 * MARGIN + 420), legend))
}

// ---------------------------------------------------------------------------------------------------
// Fonts, errors, rendering

fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT_TTF).is_ok()
            && plotters::style::register_font(FAMILY, FontStyle::Bold, FONT_TTF).is_ok()
    });
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

fn draw_err(e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw(e.to_string())
}

fn font(size: f64) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&INK)
}

fn render_svg<F>(size: (u32, u32), draw: F) -> Result<String, PlotError>
where
    F: FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<(), PlotError>,
{
    ensure_font()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        draw(&root)?;
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

/// Renders into an RGB buffer and encodes it with the `png` crate (lighter than plotters' encoder,
/// which pulls in the whole `image` crate).
fn render_png<F>(size: (u32, u32), draw: F) -> Result<Vec<u8>, PlotError>
where
    F: FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<(), PlotError>,
{
    ensure_font()?;
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        draw(&root)?;
        root.present().map_err(draw_err)?;
    }
    let mut encoded = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut encoded, size.0, size.1);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Balanced);
        let mut writer = encoder.write_header().map_err(draw_err)?;
        writer.write_image_data(&rgb).map_err(draw_err)?;
        writer.finish().map_err(draw_err)?;
    }
    Ok(encoded)
}

// ---------------------------------------------------------------------------------------------------
// Strokes

/// A backend the plots are drawn on, and who strokes its lines wider than a pixel.
///
/// plotters strokes a wide polyline on a bitmap by turning all of it into one outline polygon and
/// filling that with its own scanline filler, which sweeps along the longer side of the polygon's
/// bounding box, drops the edges parallel to its sweep lines and pairs the remaining crossings in
/// order. That is fine for a short straight line but not for a long robot path: in a path wider than
/// tall the nearly vertical stretches came out as dots and dashes, and stretches that a later lap runs
/// over as pairs of hairlines. So on bitmaps such lines are rasterised here ([`stroke_coverage`]); SVG
/// keeps plotters' `<polyline>`, which the viewer strokes.
trait Canvas: DrawingBackend {
    /// Whether [`stroke`] rasterises lines wider than a pixel itself instead of asking plotters.
    const RASTER: bool;
}

impl Canvas for SVGBackend<'_> {
    const RASTER: bool = false;
}

impl Canvas for BitMapBackend<'_> {
    const RASTER: bool = true;
}

/// Draws a polyline `width` pixels wide through `points` (coordinates of `area`) in colour `c`. On
/// bitmaps a line wider than a pixel gets round joins and caps and an anti-aliased edge; hairlines
/// and vector output are plotters' own paths.
fn stroke<DB: Canvas, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    points: Vec<CT::From>,
    c: RGBColor,
    width: u32,
) -> Result<(), PlotError> {
    if !DB::RASTER || width <= 1 {
        return area.draw(&PathElement::new(points, c.stroke_width(width))).map_err(draw_err);
    }
    let base = area.get_base_pixel();
    let px: Vec<(f64, f64)> = points
        .iter()
        .map(|p| {
            let (x, y) = area.map_coordinate(p);
            (f64::from(x) - f64::from(base.0), f64::from(y) - f64::from(base.1))
        })
        .collect();
    let flat = area.strip_coord_spec();
    for (x, y, cover) in stroke_coverage(&px, f64::from(width), area.dim_in_pixel()) {
        flat.draw_pixel((x, y), &c.mix(cover)).map_err(draw_err)?;
    }
    Ok(())
}

/// The pixels that a polyline `width` pixels wide through `points` covers, with round joins and caps,
/// inside an image of `size` pixels: (x, y, coverage in 0..=1), each pixel once.
///
/// Points are continuous image coordinates, as in SVG: pixel (x, y) spans x..x+1 × y..y+1, so a line
/// of even width along integer coordinates covers whole pixels. Coverage is estimated from the
/// distance of a pixel's centre to the nearest segment (1 up to half the width less half a pixel,
/// 0 from half the width plus half a pixel on). Where segments overlap a pixel takes the largest
/// value, so overlaps and the many short segments of a decimated path neither thicken nor darken it.
/// Fewer than two points draw nothing, as in SVG.
fn stroke_coverage(points: &[(f64, f64)], width: f64, size: (u32, u32)) -> Vec<(i32, i32, f64)> {
    let reach = width / 2.0 + 0.5;
    let finite = points.iter().all(|p| p.0.is_finite() && p.1.is_finite());
    if points.len() < 2 || !finite || width.is_nan() || width <= 0.0 || size.0 == 0 || size.1 == 0 {
        return Vec::new();
    }
    // Pixel index range of [lo, hi] grown by the reach, clipped to 0..n.
    let clip = |lo: f64, hi: f64, n: u32| {
        let last = f64::from(n) - 1.0;
        ((lo - reach).floor().clamp(0.0, last) as usize, (hi + reach).floor().clamp(0.0, last) as usize)
    };
    let span = |f: fn(&(f64, f64)) -> f64| {
        points.iter().map(f).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
    };
    let ((x_lo, x_hi), (y_lo, y_hi)) = (span(|p| p.0), span(|p| p.1));
    let (gx0, gx1) = clip(x_lo, x_hi, size.0);
    let (gy0, gy1) = clip(y_lo, y_hi, size.1);
    let gw = gx1 - gx0 + 1;
    let mut cover = vec![0f32; gw * (gy1 - gy0 + 1)];
    for seg in points.windows(2) {
        let (a, b) = (seg[0], seg[1]);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        let (i0, i1) = clip(a.0.min(b.0), a.0.max(b.0), size.0);
        let (j0, j1) = clip(a.1.min(b.1), a.1.max(b.1), size.1);
        for j in j0..=j1 {
            let cy = j as f64 + 0.5;
            for i in i0..=i1 {
                let cx = i as f64 + 0.5;
                let t = if len2 > 0.0 {
                    (((cx - a.0) * dx + (cy - a.1) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let d = (a.0 + t * dx - cx).hypot(a.1 + t * dy - cy);
                let c = (reach - d).clamp(0.0, 1.0) as f32;
                let k = (j - gy0) * gw + (i - gx0);
                if c > cover[k] {
                    cover[k] = c;
                }
            }
        }
    }
    cover
        .iter()
        .enumerate()
        .filter(|&(_, &c)| c > 0.0)
        .map(|(k, &c)| ((gx0 + k % gw) as i32, (gy0 + k / gw) as i32, f64::from(c)))
        .collect()
}

// ---------------------------------------------------------------------------------------------------
// Axes helpers

/// A closed interval that grows to hold finite values.
#[derive(Debug, Clone, Copy)]
struct Span {
    lo: f64,
    hi: f64,
}

impl Span {
    const EMPTY: Span = Span { lo: f64::INFINITY, hi: f64::NEG_INFINITY };

    fn add(&mut self, v: f64) {
        if v.is_finite() {
            self.lo = self.lo.min(v);
            self.hi = self.hi.max(v);
        }
    }

    fn is_empty(&self) -> bool {
        self.lo > self.hi
    }

    fn len(&self) -> f64 {
        self.hi - self.lo
    }

    /// Pads by `frac` of the length on each side; a point grows to `min_len`, an empty span becomes
    /// `0..1`.
    fn padded(self, frac: f64, min_len: f64) -> Span {
        if self.is_empty() {
            return Span { lo: 0.0, hi: 1.0 };
        }
        let len = self.len();
        if len < 1e-12 {
            let half = (self.lo.abs() * 0.1).max(min_len / 2.0);
            return Span { lo: self.lo - half, hi: self.hi + half };
        }
        let pad = len * frac;
        Span { lo: self.lo - pad, hi: self.hi + pad }
    }
}

/// A "nice" tick step (1, 2 or 5 times a power of ten) giving about `count` ticks over `len`.
fn nice_step(len: f64, count: f64) -> f64 {
    let raw = (len / count.max(1.0)).max(1e-300);
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    // Round to the nearest nice value on a log scale (so the count lands within about ×1.6 of the wish).
    let nice = if norm < 1.5 {
        1.0
    } else if norm < 3.3 {
        2.0
    } else if norm < 7.0 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

/// A linear f64 axis over a span with tick marks (and grid lines) exactly at the given values.
struct TickAxis {
    span: Span,
    ticks: Vec<f64>,
}

impl TickAxis {
    /// An axis over `span` with ticks at the multiples of `step` inside it.
    fn new(span: Span, step: f64) -> Self {
        TickAxis { span, ticks: ticks(span, step) }
    }
}

impl Ranged for TickAxis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let t = (value - self.span.lo) / self.span.len();
        let px = limit.0 as f64 + t * (limit.1 - limit.0) as f64;
        // `as` saturates, so far-away points stay far away instead of wrapping round.
        (px + 1e-3).floor() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() { Vec::new() } else { self.ticks.clone() }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.span.lo..self.span.hi
    }
}

/// Multiples of `step` inside `span`.
fn ticks(span: Span, step: f64) -> Vec<f64> {
    let first = (span.lo / step).ceil() as i64;
    let last = (span.hi / step).floor() as i64;
    if last < first || last - first > 1000 {
        return Vec::new();
    }
    (first..=last).map(|i| i as f64 * step).collect()
}

/// Formats tick values that are multiples of `step`.
fn tick_formatter(step: f64) -> impl Fn(&f64) -> String {
    move |v: &f64| {
        // Snap values that are zero up to rounding, so that no "-0.0" appears.
        let v = if v.abs() < step * 1e-6 { 0.0 } else { *v };
        if !(1e-4..1e6).contains(&step) {
            return format!("{v:.1e}");
        }
        let decimals = (-step.log10().floor()).max(0.0) as usize;
        format!("{v:.decimals$}")
    }
}

/// Width of the legend strip for these labels, pixels (0 when there is nothing to list).
fn legend_width<'a>(labels: impl Iterator<Item = &'a str>) -> Result<u32, PlotError> {
    let mut widest = 0;
    let mut any = false;
    for label in labels {
        any = true;
        let (w, _) = font(LABEL_FONT)
            .font
            .layout_box(label)
            .map(|((x0, _), (x1, _))| (x1 - x0, 0))
            .map_err(draw_err)?;
        widest = widest.max(w.max(0) as u32);
    }
    Ok(if any { (widest + 66).clamp(120, 360) } else { 0 })
}

/// Splits off the title strip and draws the title centred in it; returns the area below.
fn titled<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>, PlotError> {
    root.fill(&WHITE).map_err(draw_err)?;
    let (top, rest) = root.split_vertically(TITLE_H);
    let (w, h) = top.dim_in_pixel();
    let style = font(TITLE_FONT).pos(Pos::new(HPos::Center, VPos::Center));
    top.draw_text(title, &style, ((w / 2) as i32, (h / 2 + 4) as i32)).map_err(draw_err)?;
    Ok(rest)
}

/// One entry of a legend: its marker and its label.
enum LegendKey {
    /// A robot: a short line in its colour with a filled dot.
    Robot(RGBColor),
    /// A series: a line in its colour with a dot and an error bar.
    Line(RGBColor),
    /// A bar series: a filled square.
    Bar(RGBColor),
    /// The robots not listed: no marker.
    More,
    /// A wall: a short thick dark line.
    Wall,
    /// A start pose: hollow circle with a heading tick.
    Start,
    /// An end pose: filled circle with a heading tick.
    End,
}

/// Draws the legend entries from the top of `area`, starting `top` pixels down.
fn draw_legend<DB: Canvas>(
    area: &DrawingArea<DB, Shift>,
    top: i32,
    entries: &[(LegendKey, &str)],
) -> Result<(), PlotError> {
    const ROW: i32 = 26;
    let x0 = 14;
    let text_x = x0 + 46;
    let text_style = font(LABEL_FONT).pos(Pos::new(HPos::Left, VPos::Center));
    let mut y = top + ROW / 2;
    for (key, label) in entries {
        let mid = (x0 + 18, y);
        match key {
            LegendKey::Robot(c) => {
                stroke(area, vec![(x0, y), (x0 + 36, y)], *c, 2)?;
                area.draw(&Circle::new(mid, 4, c.filled())).map_err(draw_err)?;
            }
            LegendKey::Line(c) => {
                stroke(area, vec![(x0, y), (x0 + 36, y)], *c, 2)?;
                stroke(area, vec![(mid.0, y - 8), (mid.0, y + 8)], *c, 1)?;
                area.draw(&Circle::new(mid, 4, c.filled())).map_err(draw_err)?;
            }
            LegendKey::Bar(c) => {
                area.draw(&Rectangle::new([(x0 + 8, y - 8), (x0 + 28, y + 8)], c.filled()))
                    .map_err(draw_err)?;
            }
            LegendKey::More => {}
            LegendKey::Wall => stroke(area, vec![(x0, y), (x0 + 36, y)], WALL_COLOR, 4)?,
            LegendKey::Start => {
                area.draw(&Circle::new(mid, 8, NEUTRAL.stroke_width(2))).map_err(draw_err)?;
                stroke(area, vec![mid, (mid.0 + 13, y)], NEUTRAL, 2)?;
            }
            LegendKey::End => {
                area.draw(&Circle::new(mid, 8, NEUTRAL.filled())).map_err(draw_err)?;
                stroke(area, vec![mid, (mid.0 + 8, y)], WHITE, 2)?;
                stroke(area, vec![(mid.0 + 8, y), (mid.0 + 13, y)], NEUTRAL, 2)?;
            }
        }
        area.draw_text(label, &text_style, (text_x, y)).map_err(draw_err)?;
        y += ROW;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------------
// Trajectory map

/// Pixel layout of a trajectory plot with an equal-aspect world window.
struct TrajLayout {
    /// Image size, pixels.
    size: (u32, u32),
    /// World window shown, metres (same metres per pixel on both axes).
    x: Span,
    y: Span,
    /// Width of the legend strip on the right, pixels.
    legend: u32,
    /// Common tick step of both axes, metres.
    step: f64,
}

impl TrajLayout {
    fn new(plot: &TrajectoryPlot) -> Result<Self, PlotError> {
        ensure_font()?;
        let (mut x, mut y) = (Span::EMPTY, Span::EMPTY);
        for (wall, _) in plot.walls {
            for p in wall {
                if p[0].is_finite() && p[1].is_finite() {
                    x.add(p[0]);
                    y.add(p[1]);
                }
            }
        }
        for r in plot.robots {
            for p in r.path {
                if p[0].is_finite() && p[1].is_finite() {
                    x.add(p[0]);
                    y.add(p[1]);
                }
            }
            let reach = if r.radius_m.is_finite() { r.radius_m.max(0.0) * 1.7 } else { 0.0 };
            for pose in [r.start, r.end] {
                if pose[0].is_finite() && pose[1].is_finite() {
                    x.add(pose[0] - reach);
                    x.add(pose[0] + reach);
                    y.add(pose[1] - reach);
                    y.add(pose[1] + reach);
                }
            }
        }
        if x.is_empty() || y.is_empty() {
            x = Span { lo: -1.0, hi: 1.0 };
            y = Span { lo: -1.0, hi: 1.0 };
        }
        // A margin of 4 % of the larger side (at least 5 cm) around everything.
        let pad = (x.len().max(y.len()) * 0.04).max(0.05);
        x = Span { lo: x.lo - pad, hi: x.hi + pad };
        y = Span { lo: y.lo - pad, hi: y.hi + pad };

        // Plotting area in pixels: the long side fixed, the short side from the aspect ratio, but not
        // thinner than TRAJ_SHORT_SIDE_PX; the world window then grows along the axis with slack so
        // that metres per pixel are the same on both axes.
        let (dx, dy) = (x.len(), y.len());
        let (pw, ph) = if dx >= dy {
            (TRAJ_LONG_SIDE_PX, (TRAJ_LONG_SIDE_PX * dy / dx).max(TRAJ_SHORT_SIDE_PX))
        } else {
            ((TRAJ_LONG_SIDE_PX * dx / dy).max(TRAJ_SHORT_SIDE_PX), TRAJ_LONG_SIDE_PX)
        };
        let (pw, ph) = (pw.round(), ph.round());
        let m_per_px = (dx / pw).max(dy / ph);
        let grow = |s: Span, px: f64| {
            let c = (s.lo + s.hi) / 2.0;
            Span { lo: c - px * m_per_px / 2.0, hi: c + px * m_per_px / 2.0 }
        };
        let (x, y) = (grow(x, pw), grow(y, ph));
        let step = nice_step(x.len().max(y.len()), TRAJ_LONG_SIDE_PX / 95.0);

        let (listed, more) = legend_robots(plot.robots.len());
        // room for "+ N more" up to 10 million robots, so that the width does not depend on N
        let widest_more = more.map(|_| more_robots(9_999_999));
        let mut names: Vec<&str> = plot.robots[..listed].iter().map(|r| r.name).collect();
        names.extend(widest_more.as_deref());
        names.extend(["wall", "start", "end"]);
        let legend = legend_width(names.into_iter())?;
        let rows = (listed + usize::from(more.is_some())) as u32;
        let size = (
            pw as u32 + Y_LABEL_AREA + 2 * MARGIN + legend,
            (ph as u32 + X_LABEL_AREA + 2 * MARGIN + TITLE_H).max(TITLE_H + 26 * (rows + 4)),
        );
        Ok(TrajLayout { size, x, y, legend, step })
    }
}

/// Robots listed by name in the legend of a plot of `n` robots, and how many more
/// there are when not all are listed (at most [`LEGEND_ROBOTS`] rows in all).
fn legend_robots(n: usize) -> (usize, Option<usize>) {
    if n <= LEGEND_ROBOTS { (n, None) } else { (LEGEND_ROBOTS - 1, Some(n - (LEGEND_ROBOTS - 1))) }
}

/// Drops points closer than `min_step` (metres) to the last kept one and splits at non-finite points;
/// the last point of every run is always kept.
fn decimate(path: &[[f64; 2]], min_step: f64) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut run: Vec<(f64, f64)> = Vec::new();
    let mut pending: Option<(f64, f64)> = None;
    let min2 = min_step * min_step;
    for p in path {
        if !(p[0].is_finite() && p[1].is_finite()) {
            if let Some(q) = pending.take() {
                run.push(q);
            }
            if !run.is_empty() {
                runs.push(std::mem::take(&mut run));
            }
            continue;
        }
        let q = (p[0], p[1]);
        match run.last() {
            Some(&(lx, ly)) if (q.0 - lx).powi(2) + (q.1 - ly).powi(2) < min2 => pending = Some(q),
            _ => {
                run.push(q);
                pending = None;
            }
        }
    }
    if let Some(q) = pending {
        run.push(q);
    }
    if !run.is_empty() {
        runs.push(run);
    }
    runs
}

fn draw_trajectory<DB: Canvas>(
    root: &DrawingArea<DB, Shift>,
    plot: &TrajectoryPlot,
    layout: &TrajLayout,
) -> Result<(), PlotError> {
    let body = titled(root, plot.title)?;
    let (w, _) = body.dim_in_pixel();
    let (chart_area, legend_area) = body.split_horizontally(w - layout.legend);

    let (x, y) = (layout.x, layout.y);
    let mut chart = ChartBuilder::on(&chart_area)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(TickAxis::new(x, layout.step), TickAxis::new(y, layout.step))
        .map_err(draw_err)?;
    let fmt = tick_formatter(layout.step);
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .x_label_formatter(&fmt)
        .y_label_formatter(&fmt)
        .bold_line_style(GRID_COLOR.stroke_width(1))
        .light_line_style(TRANSPARENT)
        .axis_style(INK.stroke_width(1))
        .label_style(font(LABEL_FONT))
        .axis_desc_style(font(DESC_FONT))
        .draw()
        .map_err(draw_err)?;

    let area = chart.plotting_area();
    let (plot_w, _) = area.dim_in_pixel();
    let px_per_m = plot_w as f64 / x.len();

    for (wall, closed) in plot.walls {
        let mut pts: Vec<[f64; 2]> = wall.clone();
        if *closed && pts.len() > 2 {
            pts.push(pts[0]);
        }
        for run in decimate(&pts, 0.0) {
            stroke(area, run, WALL_COLOR, 4)?;
        }
    }

    let min_step = DECIMATE_M.max(0.5 / px_per_m);
    for r in plot.robots {
        for run in decimate(r.path, min_step) {
            stroke(area, run, r.color.plotters(), 2)?;
        }
    }

    for r in plot.robots {
        let c = r.color.plotters();
        let radius = if r.radius_m.is_finite() { r.radius_m.max(0.0) } else { 0.0 };
        let r_px = (radius * px_per_m).max(MIN_BODY_PX);
        // A heading tick of the pose from `from` to `to` pixels off its centre, image coordinates
        // (the ticks are drawn on `root`, whose coordinates are those of the image).
        let tick = |pose: [f64; 3], from: f64, to: f64| {
            let at = area.map_coordinate(&(pose[0], pose[1]));
            let (s, co) = pose[2].sin_cos();
            let a = (co * from).round() as i32;
            let b = (-s * from).round() as i32;
            let e = (co * to).round() as i32;
            let f = (-s * to).round() as i32;
            vec![(at.0 + a, at.1 + b), (at.0 + e, at.1 + f)]
        };
        let finite = |p: [f64; 3]| p.iter().all(|v| v.is_finite());
        // Start: a hollow circle (paths inside it keep their colours) with a tick from the centre out
        // past the rim.
        if finite(r.start) {
            let at = (r.start[0], r.start[1]);
            area.draw(&(EmptyElement::at(at) + Circle::new((0, 0), r_px.round() as i32, c.stroke_width(2))))
                .map_err(draw_err)?;
            stroke(root, tick(r.start, 0.0, r_px * 1.6), c, 2)?;
        }
        // End: a filled circle with a tick, white inside it and in the colour outside.
        if finite(r.end) {
            let at = (r.end[0], r.end[1]);
            area.draw(&(EmptyElement::at(at) + Circle::new((0, 0), r_px.round() as i32, c.filled())))
                .map_err(draw_err)?;
            stroke(root, tick(r.end, 0.0, r_px), WHITE, 2)?;
            stroke(root, tick(r.end, r_px, r_px * 1.6), c, 2)?;
        }
    }

    let (listed, more) = legend_robots(plot.robots.len());
    let more = more.map(more_robots);
    let mut entries: Vec<(LegendKey, &str)> =
        plot.robots[..listed].iter().map(|r| (LegendKey::Robot(r.color.plotters()), r.name)).collect();
    if let Some(more) = &more {
        entries.push((LegendKey::More, more));
    }
    if !plot.walls.is_empty() {
        entries.push((LegendKey::Wall, "wall"));
    }
    if !plot.robots.is_empty() {
        entries.push((LegendKey::Start, "start"));
        entries.push((LegendKey::End, "end"));
    }
    draw_legend(&legend_area, MARGIN as i32, &entries)
}

// ---------------------------------------------------------------------------------------------------
// x–y chart

fn draw_xy<DB: Canvas>(root: &DrawingArea<DB, Shift>, plot: &XyPlot, legend: u32) -> Result<(), PlotError> {
    let body = titled(root, plot.title)?;
    let (w, _) = body.dim_in_pixel();
    let (chart_area, legend_area) = body.split_horizontally(w - legend);

    let (mut xs, mut ys) = (Span::EMPTY, Span::EMPTY);
    for s in plot.series {
        for &(x, c, lo, hi) in s.points {
            if x.is_finite() && c.is_finite() {
                xs.add(x);
                ys.add(c);
                ys.add(lo);
                ys.add(hi);
            }
        }
    }
    let xs = xs.padded(0.04, 1.0);
    let ys = ys.padded(0.08, 1.0);
    let (xstep, ystep) = (nice_step(xs.len(), 8.0), nice_step(ys.len(), 6.0));

    let mut chart = ChartBuilder::on(&chart_area)
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(TickAxis::new(xs, xstep), TickAxis::new(ys, ystep))
        .map_err(draw_err)?;
    let (xfmt, yfmt) = (tick_formatter(xstep), tick_formatter(ystep));
    chart
        .configure_mesh()
        .x_desc(plot.x_label)
        .y_desc(plot.y_label)
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .bold_line_style(GRID_COLOR.stroke_width(1))
        .light_line_style(TRANSPARENT)
        .axis_style(INK.stroke_width(1))
        .label_style(font(LABEL_FONT))
        .axis_desc_style(font(DESC_FONT))
        .draw()
        .map_err(draw_err)?;

    let (plot_w, _) = chart.plotting_area().dim_in_pixel();
    let x_per_px = xs.len() / plot_w.max(1) as f64;
    for s in plot.series {
        let c = s.color.plotters();
        // Error bars first, so that lines and markers stay on top.
        for &(x, mid, lo, hi) in s.points {
            if x.is_finite() && mid.is_finite() && lo.is_finite() && hi.is_finite() {
                chart.draw_series(error_bar(x, lo, hi, c, 5.0 * x_per_px)).map_err(draw_err)?;
            }
        }
        let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for &(x, mid, _, _) in s.points {
            if x.is_finite() && mid.is_finite() {
                runs.last_mut().expect("never empty").push((x, mid));
            } else if !runs.last().expect("never empty").is_empty() {
                runs.push(Vec::new());
            }
        }
        for run in runs.iter().filter(|r| r.len() > 1) {
            stroke(chart.plotting_area(), run.clone(), c, 2)?;
        }
        chart.draw_series(runs.iter().flatten().map(|&p| Circle::new(p, 4, c.filled()))).map_err(draw_err)?;
    }

    let entries: Vec<(LegendKey, &str)> =
        plot.series.iter().map(|s| (LegendKey::Line(s.color.plotters()), s.label)).collect();
    draw_legend(&legend_area, MARGIN as i32, &entries)
}

/// A vertical error bar from `lo` to `hi` at `x`, with caps `cap` x-units to each side.
fn error_bar(x: f64, lo: f64, hi: f64, c: RGBColor, cap: f64) -> [PathElement<(f64, f64)>; 3] {
    let (lo, hi) = (lo.min(hi), lo.max(hi));
    let style = c.stroke_width(1);
    [
        PathElement::new(vec![(x, lo), (x, hi)], style),
        PathElement::new(vec![(x - cap, lo), (x + cap, lo)], style),
        PathElement::new(vec![(x - cap, hi), (x + cap, hi)], style),
    ]
}

// ---------------------------------------------------------------------------------------------------
// Bar chart

fn draw_bars<DB: Canvas>(
    root: &DrawingArea<DB, Shift>,
    plot: &BarPlot,
    legend: u32,
) -> Result<(), PlotError> {
    let body = titled(root, plot.title)?;
    let (w, _) = body.dim_in_pixel();
    let (chart_area, legend_area) = body.split_horizontally(w - legend);

    let n_cat = plot.categories.len().max(1);
    let category = |v: f64| -> Option<usize> {
        let i = v.round();
        (v.is_finite() && (v - i).abs() < 1e-9 && i >= 0.0 && (i as usize) < plot.categories.len())
            .then_some(i as usize)
    };
    let mut ys = Span::EMPTY;
    ys.add(0.0);
    for s in plot.series {
        for &(i, v, lo, hi) in s.points {
            if category(i).is_some() && v.is_finite() {
                ys.add(v);
                ys.add(lo);
                ys.add(hi);
            }
        }
    }
    // Bars grow from zero: pad only away from it.
    let ys = if ys.len() < 1e-12 {
        Span { lo: 0.0, hi: 1.0 }
    } else {
        let pad = ys.len() * 0.08;
        Span {
            lo: if ys.lo < 0.0 { ys.lo - pad } else { 0.0 },
            hi: if ys.hi > 0.0 { ys.hi + pad } else { 0.0 },
        }
    };
    let ystep = nice_step(ys.len(), 6.0);

    let xs = Span { lo: 0.0, hi: n_cat as f64 };
    let centres: Vec<f64> = (0..plot.categories.len()).map(|i| i as f64 + 0.5).collect();
    let mut chart = ChartBuilder::on(&chart_area)
        .margin(MARGIN)
        .x_label_area_size(BAR_X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(TickAxis { span: xs, ticks: centres }, TickAxis::new(ys, ystep))
        .map_err(draw_err)?;
    let xfmt =
        |v: &f64| plot.categories.get(v.floor().max(0.0) as usize).map(|s| s.to_string()).unwrap_or_default();
    let yfmt = tick_formatter(ystep);
    chart
        .configure_mesh()
        .disable_x_mesh()
        .y_desc(plot.y_label)
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .bold_line_style(GRID_COLOR.stroke_width(1))
        .light_line_style(TRANSPARENT)
        .axis_style(INK.stroke_width(1))
        .label_style(font(LABEL_FONT))
        .axis_desc_style(font(DESC_FONT))
        .draw()
        .map_err(draw_err)?;

    let n_series = plot.series.len().max(1) as f64;
    let group = 0.8;
    let bar_w = group / n_series;
    for (k, s) in plot.series.iter().enumerate() {
        let c = s.color.plotters();
        for &(i, v, lo, hi) in s.points {
            let (Some(i), true) = (category(i), v.is_finite()) else { continue };
            let left = i as f64 + (1.0 - group) / 2.0 + k as f64 * bar_w;
            let gap = bar_w * 0.08;
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(left + gap, 0.0), (left + bar_w - gap, v)],
                    c.filled(),
                )))
                .map_err(draw_err)?;
            if lo.is_finite() && hi.is_finite() {
                chart
                    .draw_series(error_bar(left + bar_w / 2.0, lo, hi, INK, bar_w * 0.2))
                    .map_err(draw_err)?;
            }
        }
    }
    if ys.lo < 0.0 {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(xs.lo, 0.0), (xs.hi, 0.0)],
                INK.stroke_width(1),
            )))
            .map_err(draw_err)?;
    }

    let entries: Vec<(LegendKey, &str)> =
        plot.series.iter().map(|s| (LegendKey::Bar(s.color.plotters()), s.label)).collect();
    draw_legend(&legend_area, MARGIN as i32, &entries)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With `WALLFOLLOW_KEEP_PLOTS` set, keeps a rendered picture for a look in
    /// `<temp dir>/wallfollow-plot-tests/`.
    fn keep(name: &str, bytes: &[u8]) {
        if std::env::var_os("WALLFOLLOW_KEEP_PLOTS").is_some() {
            let dir = std::env::temp_dir().join("wallfollow-plot-tests");
            std::fs::create_dir_all(&dir).expect("create the kept plots' directory");
            std::fs::write(dir.join(name), bytes).expect("keep a plot");
        }
    }

    /// A wall polyline and whether it is closed, as in [`TrajectoryPlot::walls`].
    type Wall = (Vec<[f64; 2]>, bool);

    /// An L-shaped room (3 m × 2 m with a 1.5 m × 1 m corner cut away, plus a free-standing corner)
    /// and two robots going most of the way round it, `n` path points each: the leader 10 cm from the
    /// walls, the follower 20 cm from them and a little behind, both with a small wiggle.
    fn l_room(n: usize) -> (Vec<Wall>, Vec<Vec<[f64; 2]>>) {
        let room = vec![[0.0, 0.0], [3.0, 0.0], [3.0, 1.0], [1.5, 1.0], [1.5, 2.0], [0.0, 2.0]];
        let pillar = vec![[0.6, 0.6], [0.9, 0.6], [0.9, 0.9]];
        let along = |d: f64, lag: f64| -> Vec<[f64; 2]> {
            let inner = [
                [d, d],
                [3.0 - d, d],
                [3.0 - d, 1.0 - d],
                [1.5 - d, 1.0 - d],
                [1.5 - d, 2.0 - d],
                [d, 2.0 - d],
            ];
            (0..n)
                .map(|i| {
                    let t = (i as f64 / n as f64) * (inner.len() as f64 - 0.6 - lag) + 0.3;
                    let k = t.floor() as usize % inner.len();
                    let f = t.fract();
                    let (a, b) = (inner[k], inner[(k + 1) % inner.len()]);
                    let wiggle = 0.01 * (t * 37.0).sin();
                    [a[0] + (b[0] - a[0]) * f + wiggle, a[1] + (b[1] - a[1]) * f - wiggle]
                })
                .collect()
        };
        (vec![(room, true), (pillar, false)], vec![along(0.1, 0.0), along(0.2, 0.25)])
    }

    fn robots<'a>(paths: &'a [Vec<[f64; 2]>]) -> Vec<PlotRobot<'a>> {
        let names = ["leader", "follower"];
        paths
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let heading = |a: [f64; 2], b: [f64; 2]| (b[1] - a[1]).atan2(b[0] - a[0]);
                let (a, b) = (p[0], p[p.len() - 1]);
                PlotRobot {
                    name: names[i],
                    color: default_color(i),
                    path: p,
                    start: [a[0], a[1], heading(p[0], p[10])],
                    end: [b[0], b[1], heading(p[p.len() - 11], b)],
                    radius_m: 0.04,
                }
            })
            .collect()
    }

    fn assert_svg(name: &str, text: &str, must_contain: &[&str]) {
        keep(name, text.as_bytes());
        assert!(text.starts_with("<svg") || text.starts_with("<?xml"), "not an svg: {}", &text[..80]);
        assert!(text.trim_end().ends_with("</svg>"));
        for s in must_contain {
            assert!(text.contains(s), "svg lacks {s:?}");
        }
    }

    #[test]
    fn plot_trajectory_svg_and_png() {
        let (walls, paths) = l_room(4000);
        let robots = robots(&paths);
        let plot = TrajectoryPlot { title: "Two robots in an L-shaped room", walls: &walls, robots: &robots };
        let text = trajectory_svg(&plot).unwrap();
        assert_svg("traj.svg", &text, &["leader", "follower", "x (m)", "y (m)", "<polyline", "<circle"]);
        assert!(text.contains("Two robots in an L-shaped room"));
        let bytes = trajectory_png(&plot).unwrap();
        keep("traj.png", &bytes);
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "not a png");
        // Rendered again: the same bytes.
        assert_eq!(trajectory_svg(&plot).unwrap(), text);
        assert_eq!(trajectory_png(&plot).unwrap(), bytes);
    }

    #[test]
    fn plot_trajectory_has_equal_aspect() {
        let (walls, paths) = l_room(100);
        let robots = robots(&paths);
        let plot = TrajectoryPlot { title: "t", walls: &walls, robots: &robots };
        let l = TrajLayout::new(&plot).unwrap();
        let pw = l.size.0 - Y_LABEL_AREA - 2 * MARGIN - l.legend;
        let ph = l.size.1 - X_LABEL_AREA - 2 * MARGIN - TITLE_H;
        let (sx, sy) = (pw as f64 / l.x.len(), ph as f64 / l.y.len());
        assert!((sx / sy - 1.0).abs() < 1e-9, "{sx} px/m vs {sy} px/m");
        assert!(l.x.lo < 0.0 && l.x.hi > 3.0 && l.y.lo < 0.0 && l.y.hi > 2.0);
    }

    #[test]
    fn plot_long_path_svg_stays_small() {
        // 120 s at 32 ms is 3750 steps; draw ten times that, with a wiggle below a millimetre.
        let (walls, paths) = l_room(40_000);
        let robots = robots(&paths);
        let plot = TrajectoryPlot { title: "long run", walls: &walls, robots: &robots };
        let len = trajectory_svg(&plot).unwrap().len();
        assert!(len < 1_000_000, "svg of {len} bytes");
    }

    #[test]
    fn plot_degenerate_inputs_still_render() {
        let empty = TrajectoryPlot { title: "", walls: &[], robots: &[] };
        trajectory_svg(&empty).unwrap();
        let path = [[0.0, 0.0], [f64::NAN, 1.0], [1.0, 1.0]];
        let robot = PlotRobot {
            name: "odd",
            color: Rgb(0, 0, 0),
            path: &path,
            start: [f64::NAN, 0.0, 0.0],
            end: [1.0, 1.0, 1.0],
            radius_m: f64::NAN,
        };
        let one = [robot];
        let odd = TrajectoryPlot { title: "odd", walls: &[], robots: &one };
        trajectory_png(&odd).unwrap();
        let flat = [(vec![[0.0, 0.0], [5.0, 0.0]], false)];
        trajectory_svg(&TrajectoryPlot { title: "flat", walls: &flat, robots: &[] }).unwrap();
        xy_svg(&XyPlot { title: "none", x_label: "x", y_label: "y", series: &[] }).unwrap();
        let pt = [(1.0, 2.0, f64::NAN, 3.0)];
        let single = [Series { label: "one", color: Rgb(0, 0, 255), points: &pt }];
        xy_svg(&XyPlot { title: "one", x_label: "x", y_label: "y", series: &single }).unwrap();
    }

    #[test]
    fn plot_xy_and_bars() {
        let a: Vec<_> = (0..8)
            .map(|i| i as f64 * 0.05)
            .map(|x| (x, 0.02 + x * x, 0.01 + x * x * 0.8, 0.03 + x * x * 1.3))
            .collect();
        let b: Vec<_> = (0..8)
            .map(|i| i as f64 * 0.05)
            .map(|x| (x, 0.05 + x * 0.3, 0.04 + x * 0.25, 0.07 + x * 0.4))
            .collect();
        let series = [
            Series { label: "wall following", color: default_color(0), points: &a },
            Series { label: "leader–follower", color: default_color(1), points: &b },
        ];
        let plot = XyPlot {
            title: "Tracking error vs noise",
            x_label: "noise σ (m)",
            y_label: "error (m)",
            series: &series,
        };
        let svg = xy_svg(&plot).unwrap();
        assert_svg(
            "xy.svg",
            &svg,
            &["wall following", "leader", "noise", "error (m)", "<polyline", "<circle"],
        );
        let png = xy_png(&plot).unwrap();
        keep("xy.png", &png);
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"));

        let m1 = [(0.0, 0.8, 0.7, 0.9), (1.0, 0.6, 0.5, 0.75), (2.0, -0.2, -0.3, -0.1)];
        let m2 = [(0.0, 0.5, 0.45, 0.55), (2.0, 0.3, 0.2, 0.4), (7.0, 1.0, 0.0, 2.0)];
        let bars = [
            Series { label: "ours", color: default_color(0), points: &m1 },
            Series { label: "baseline", color: default_color(2), points: &m2 },
        ];
        let bar = BarPlot {
            title: "Controllers",
            y_label: "score",
            categories: &["P", "PD", "fuzzy"],
            series: &bars,
        };
        let svg = bar_svg(&bar).unwrap();
        assert_svg("bar.svg", &svg, &["ours", "baseline", "fuzzy", "<rect"]);
        let png = bar_png(&bar).unwrap();
        keep("bar.png", &png);
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"));
    }

    #[test]
    fn plot_colors() {
        assert_eq!(parse_color("#FF8000"), Some(Rgb(255, 128, 0)));
        assert_eq!(parse_color(" #00ff7f "), Some(Rgb(0, 255, 127)));
        assert_eq!(parse_color("Red"), Some(Rgb(255, 0, 0)));
        assert_eq!(parse_color("grey"), parse_color("gray"));
        for name in ["green", "blue", "black", "orange", "purple", "brown", "cyan", "magenta"] {
            assert!(parse_color(name).is_some(), "{name}");
        }
        for bad in ["", "#fff", "#12345g", "#1234567", "reddish", "#+12345"] {
            assert_eq!(parse_color(bad), None, "{bad}");
        }
        let (r, g) = (default_color(0), default_color(1));
        assert!(r.0 > r.1 && r.0 > r.2, "first robot red");
        assert!(g.1 > g.0 && g.1 > g.2, "second robot green");
        assert_eq!(default_color(10), default_color(0));
    }

    #[test]
    fn plot_decimate_keeps_shape() {
        let path: Vec<[f64; 2]> = (0..=1000).map(|i| [i as f64 * 1e-4, 0.0]).collect();
        let runs = decimate(&path, 1e-3);
        assert_eq!(runs.len(), 1);
        assert_eq!(runs[0].first(), Some(&(0.0, 0.0)));
        assert_eq!(runs[0].last(), Some(&(0.1, 0.0)));
        assert!(runs[0].len() <= 102, "{}", runs[0].len());
        let gap = [[0.0, 0.0], [1.0, 0.0], [f64::INFINITY, 0.0], [2.0, 0.0], [3.0, 0.0]];
        assert_eq!(decimate(&gap, 1e-3).len(), 2);
    }

    /// Renders `plot` as a PNG through [`trajectory_png`] and decodes it: width, height and RGB bytes.
    fn decoded_png(plot: &TrajectoryPlot, tag: &str) -> (usize, usize, Vec<u8>) {
        let bytes = trajectory_png(plot).unwrap();
        keep(&format!("{tag}.png"), &bytes);
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.color_type, info.bit_depth), (png::ColorType::Rgb, png::BitDepth::Eight));
        buf.truncate(info.buffer_size());
        (info.width as usize, info.height as usize, buf)
    }

    /// Pixels of exactly colour `c` left of column `x_end` (so not in the legend), as (x, y).
    fn pixels_of(img: &(usize, usize, Vec<u8>), c: Rgb, x_end: usize) -> Vec<(usize, usize)> {
        let (w, h, rgb) = img;
        let mut found = Vec::new();
        for y in 0..*h {
            for x in 0..x_end.min(*w) {
                let k = (y * w + x) * 3;
                if rgb[k..k + 3] == [c.0, c.1, c.2] {
                    found.push((x, y));
                }
            }
        }
        found
    }

    /// Asserts that the values cover every integer between their minimum and maximum; returns both.
    fn assert_no_gaps(values: impl Iterator<Item = usize>, what: &str) -> (usize, usize) {
        let mut v: Vec<usize> = values.collect();
        v.sort_unstable();
        v.dedup();
        assert!(!v.is_empty(), "no {what} at all");
        let missing: Vec<usize> = (v[0]..=v[v.len() - 1]).filter(|i| v.binary_search(i).is_err()).collect();
        assert!(
            missing.is_empty(),
            "{} {what} of {}..={} lack the colour: {missing:?}",
            missing.len(),
            v[0],
            v[v.len() - 1]
        );
        (v[0], v[v.len() - 1])
    }

    #[test]
    fn plot_stroke_coverage_is_solid() {
        // A vertical 2-px line along x = 10 covers columns 9 and 10 fully on every row it spans,
        // whatever the number of (here partly zero-length) segments it is made of.
        let line = [(10.0, 2.0), (10.0, 2.0), (10.0, 3.0), (10.0, 20.0), (10.0, 40.0)];
        let px = stroke_coverage(&line, 2.0, (30, 50));
        for y in 2..40 {
            let full: Vec<i32> = px.iter().filter(|p| p.1 == y && p.2 == 1.0).map(|p| p.0).collect();
            assert_eq!(full, [9, 10], "row {y}");
        }
        assert!(px.iter().all(|p| (8..=11).contains(&p.0) && (0..=42).contains(&p.1)), "{px:?}");
        // Every pixel once, however often the path runs over it; clipped to the image.
        let zigzag = [(-5.0, 5.0), (25.0, 5.0), (-5.0, 5.5), (25.0, 6.0), (12.0, -9.0)];
        let px = stroke_coverage(&zigzag, 4.0, (20, 12));
        let mut at: Vec<(i32, i32)> = px.iter().map(|p| (p.0, p.1)).collect();
        at.sort_unstable();
        at.dedup();
        assert_eq!(at.len(), px.len());
        assert!(
            px.iter().all(|p| (0..20).contains(&p.0) && (0..12).contains(&p.1) && p.2 > 0.0 && p.2 <= 1.0)
        );
        // Steep diagonal: some pixel of every row is fully covered.
        let px = stroke_coverage(&[(3.0, 0.0), (13.0, 47.0)], 2.0, (20, 50));
        for y in 1..46 {
            assert!(px.iter().any(|p| p.1 == y && p.2 == 1.0), "row {y}");
        }
        assert!(stroke_coverage(&[(1.0, 1.0)], 2.0, (5, 5)).is_empty());
        assert!(stroke_coverage(&line, 2.0, (0, 0)).is_empty());
    }

    /// Pixel position of world point `p` in a trajectory plot of this layout.
    fn world_px(layout: &TrajLayout, p: [f64; 2]) -> (f64, f64) {
        let pw = layout.size.0 - Y_LABEL_AREA - 2 * MARGIN - layout.legend;
        let px_per_m = pw as f64 / layout.x.len();
        let x0 = (MARGIN + Y_LABEL_AREA) as f64;
        let y0 = (TITLE_H + MARGIN) as f64;
        (x0 + (p[0] - layout.x.lo) * px_per_m, y0 + (layout.y.hi - p[1]) * px_per_m)
    }

    #[test]
    fn plot_png_steep_path_is_continuous() {
        // One and a half laps round a 1 m × 0.7 m rectangle in steps of 2.5 mm, wandering sideways by
        // a pixel or two, like a wall follower. plotters filled such a 2-px path as one polygon, swept
        // column by column because the path is wider than tall: the near-vertical legs came out as
        // dots and dashes (and the rest as double hairlines where the laps overlap).
        let color = Rgb(230, 20, 160);
        let corners: [[f64; 2]; 4] = [[0.1, 0.1], [1.1, 0.1], [1.1, 0.8], [0.1, 0.8]];
        let perimeter = 2.0 * (1.0 + 0.7);
        let path: Vec<[f64; 2]> = (0..(1.5 * perimeter / 0.0025) as usize)
            .map(|i| {
                let s = i as f64 * 0.0025;
                let mut rest = s % perimeter;
                let mut k = 0;
                loop {
                    let (a, b) = (corners[k], corners[(k + 1) % 4]);
                    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
                    if rest <= len || k == 3 {
                        let f = rest / len;
                        let (tx, ty) = ((b[0] - a[0]) / len, (b[1] - a[1]) / len);
                        let side = 0.0015 * (s * 9.0).sin() + 0.0004 * ((i * 7919 % 13) as f64 / 13.0 - 0.5);
                        break [a[0] + (b[0] - a[0]) * f - ty * side, a[1] + (b[1] - a[1]) * f + tx * side];
                    }
                    rest -= len;
                    k += 1;
                }
            })
            .collect();
        let robot = PlotRobot {
            name: "loop",
            color,
            path: &path,
            start: [f64::NAN; 3],
            end: [f64::NAN; 3],
            radius_m: 0.04,
        };
        let robots = [robot];
        let plot = TrajectoryPlot { title: "loop", walls: &[], robots: &robots };
        let layout = TrajLayout::new(&plot).unwrap();
        let img = decoded_png(&plot, "steep");
        assert_eq!((img.0, img.1), (layout.size.0 as usize, layout.size.1 as usize));
        let px = pixels_of(&img, color, img.0 - layout.legend as usize);
        // Every pixel row along the vertical sides, and every column along the horizontal ones, holds
        // the colour within a few pixels of the side (corners excluded).
        let band = 6.0;
        for (a, b) in [
            (corners[0], corners[3]),
            (corners[1], corners[2]),
            (corners[0], corners[1]),
            (corners[3], corners[2]),
        ] {
            let (pa, pb) = (world_px(&layout, a), world_px(&layout, b));
            let vertical = a[0] == b[0];
            let (lo, hi) =
                if vertical { (pa.1.min(pb.1), pa.1.max(pb.1)) } else { (pa.0.min(pb.0), pa.0.max(pb.0)) };
            let (lo, hi) = ((lo + band) as usize, (hi - band) as usize);
            let across = if vertical { pa.0 } else { pa.1 };
            let near: Vec<usize> = px
                .iter()
                .filter(|p| {
                    let (along, off) = if vertical { (p.1, p.0) } else { (p.0, p.1) };
                    (lo..=hi).contains(&along) && (off as f64 - across).abs() <= band
                })
                .map(|p| if vertical { p.1 } else { p.0 })
                .collect();
            let what = if vertical { "rows of a vertical side" } else { "columns of a horizontal side" };
            assert_eq!(assert_no_gaps(near.into_iter(), what), (lo, hi), "{what}");
        }
    }

    #[test]
    fn plot_png_start_marker_is_hollow() {
        // A start pose in the middle of a horizontal path, heading up: inside the hollow start circle
        // the path keeps its own colour (a translucent white fill used to wash it out to a pastel).
        let color = Rgb(214, 39, 40);
        let path: Vec<[f64; 2]> = (0..=100).map(|i| [i as f64 * 0.01, 0.0]).collect();
        let robot = PlotRobot {
            name: "r",
            color,
            path: &path,
            start: [0.5, 0.0, std::f64::consts::FRAC_PI_2],
            end: [f64::NAN; 3],
            radius_m: 0.05,
        };
        let robots = [robot];
        let plot = TrajectoryPlot { title: "hollow", walls: &[], robots: &robots };
        let layout = TrajLayout::new(&plot).unwrap();
        let img = decoded_png(&plot, "hollow");
        let px = pixels_of(&img, color, img.0 - layout.legend as usize);
        // The rows of the path are the two with the most pixels of its colour.
        let mut per_row = std::collections::BTreeMap::<usize, usize>::new();
        for p in &px {
            *per_row.entry(p.1).or_default() += 1;
        }
        let mut rows: Vec<(usize, usize)> = per_row.into_iter().map(|(y, n)| (n, y)).collect();
        rows.sort_unstable();
        let path_rows: Vec<usize> = rows.iter().rev().take(2).map(|r| r.1).collect();
        let on_path = px.iter().filter(|p| path_rows.contains(&p.1));
        let (left, right) = assert_no_gaps(on_path.map(|p| p.0), "columns of the path");
        let px_per_m = (layout.size.0 - Y_LABEL_AREA - 2 * MARGIN - layout.legend) as f64 / layout.x.len();
        assert!((right - left) as f64 > 0.95 * px_per_m, "path spans columns {left}..={right}");
    }
}
