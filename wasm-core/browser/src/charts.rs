//! Time-series charts drawn with plotters (on an HTML canvas through plotters-canvas in the
//! browser). Generic over the drawing backend; long series are decimated to a min/max pair
//! per pixel column so drawing cost follows the canvas width, not the run length.

use crate::ticks;
use plotters::coord::combinators::BindKeyPoints;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use ridelab_model::measured::Measured;
use ridelab_model::modes::Mode;
use ridelab_model::series::Series;
use std::borrow::Cow;

/// One line on a chart (its values borrowed from a run, or computed for the chart).
pub struct Line<'a> {
    pub t: &'a [f64],
    pub y: Cow<'a, [f64]>,
    pub color: RGBColor,
    pub dashed: bool,
    /// × [`TIME_LINE_WIDTH`].
    pub width: f64,
    pub label: Cow<'a, str>,
    /// A kept run's line (drawn for comparison; the time shown is the live runs').
    pub kept: bool,
}

/// The time charts the app shows, one per concept.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChartKind {
    /// Cab vertical acceleration, every mode.
    Cabin,
    /// Load pressure p_L = p_A − α·p_B in bar, every mode.
    Pressure,
    /// Boom angle relative to the chassis, every mode.
    Boom,
    /// ARC's valve command, the PD loop's active spans shaded.
    Valve,
    /// The road height under each axle.
    Road,
}

impl ChartKind {
    pub const ALL: [ChartKind; 5] =
        [ChartKind::Cabin, ChartKind::Pressure, ChartKind::Boom, ChartKind::Valve, ChartKind::Road];

    pub const fn name(self) -> &'static str {
        match self {
            ChartKind::Cabin => "cabin",
            ChartKind::Pressure => "pressure",
            ChartKind::Boom => "boom",
            ChartKind::Valve => "valve",
            ChartKind::Road => "road",
        }
    }

    pub fn parse(name: &str) -> Option<ChartKind> {
        ChartKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The chart's row: its title, the quantity on its y axis, the quantity's symbol and its
    /// unit. Every label below is made from it.
    pub const fn axis(self) -> (&'static str, &'static str, &'static str, &'static str) {
        match self {
            ChartKind::Cabin => ("Cab vertical acceleration", "acceleration", "a", "m/s^2"),
            ChartKind::Pressure => ("Load pressure p_L = p_A − α·p_B", "p_L", "p_L", "bar"),
            ChartKind::Boom => ("Boom angle (relative to the chassis)", "angle", "angle", "°"),
            ChartKind::Valve => ("Valve command (shaded: PD loop active)", "command", "u", "V"),
            ChartKind::Road => ("Road under each axle (front solid, rear dashed)", "height", "height", "m"),
        }
    }

    /// The unit of the chart's y axis.
    pub const fn unit(self) -> &'static str {
        self.axis().3
    }

    /// The y-axis label: the quantity and its unit.
    pub fn y_label(self) -> String {
        let (_, quantity, _, unit) = self.axis();
        format!("{quantity} ({unit})")
    }

    /// The y-axis label of a chart without a title (the presentation's strip chart): the
    /// quantity's symbol and unit.
    pub fn short_label(self) -> String {
        let (_, _, symbol, unit) = self.axis();
        format!("{symbol} ({unit})")
    }
}

/// A mode's colour on every chart (the modes table's).
pub fn mode_color(mode: Mode) -> RGBColor {
    let (r, g, b) = mode.rgb();
    RGBColor(r, g, b)
}

/// Mode `m`'s line of values `y` over its run's time: the mode's colour and width, its name.
fn mode_line<'a>(m: Mode, s: &'a Series, y: Cow<'a, [f64]>) -> Line<'a> {
    Line {
        t: &s.t,
        y,
        color: mode_color(m),
        dashed: false,
        width: m.info().line_width,
        label: Cow::Borrowed(m.label()),
        kept: false,
    }
}

/// The spans of time where a 0/1 series is 1 (the PD loop active), s.
pub fn active_spans(t: &[f64], flag: &[f64]) -> Vec<(f64, f64)> {
    let mut spans = Vec::new();
    let mut start = None;
    for (&ti, &v) in t.iter().zip(flag) {
        match (start, v > 0.5) {
            (None, true) => start = Some(ti),
            (Some(s0), false) => {
                spans.push((s0, ti));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s0) = start {
        spans.push((s0, *t.last().unwrap_or(&s0)));
    }
    spans
}

/// Compose time chart `kind` from the runs shown (mode and series, in drawing order) and an
/// optional measured run overlaid dashed (with the cylinders' area ratio α for its p_L):
/// titles, units, colours, the PD spans. Drawing it is [`draw`]'s job.
pub fn time_chart<'a>(
    kind: ChartKind,
    runs: &[(Mode, &'a Series)],
    measured: Option<(&'a Measured, f64)>,
    cursor: f64,
    scale: f64,
) -> ChartSpec<'a> {
    let title = kind.axis().0;
    let (y_label, unit) = (kind.y_label(), kind.unit());
    let line = mode_line;
    let mut spans = Vec::new();
    let mut lines: Vec<Line<'a>> = match kind {
        ChartKind::Cabin => runs.iter().map(|&(m, s)| line(m, s, Cow::Borrowed(&s.cabin_acc[..]))).collect(),
        ChartKind::Pressure => runs
            .iter()
            .map(|&(m, s)| line(m, s, Cow::Owned(s.pressure_load.iter().map(|p| p / 1e5).collect())))
            .collect(),
        ChartKind::Boom => runs.iter().map(|&(m, s)| line(m, s, Cow::Borrowed(&s.boom_angle[..]))).collect(),
        ChartKind::Valve => {
            let arc: Vec<_> = runs.iter().filter(|(m, _)| *m == Mode::Arc).collect();
            if let Some(pd) = arc.first().and_then(|(_, s)| s.pd_active.as_ref().map(|pd| (&s.t, pd))) {
                spans = active_spans(pd.0, pd.1);
            }
            arc.iter().map(|&&(m, s)| line(m, s, Cow::Borrowed(&s.valve_cmd[..]))).collect()
        }
        ChartKind::Road => runs
            .first()
            .map(|&(_, s)| {
                vec![
                    Line {
                        t: &s.t,
                        y: Cow::Borrowed(&s.road_front[..]),
                        color: RGBColor(22, 101, 52),
                        dashed: false,
                        width: 1.0,
                        label: Cow::Borrowed("front"),
                        kept: false,
                    },
                    Line {
                        t: &s.t,
                        y: Cow::Borrowed(&s.road_rear[..]),
                        color: RGBColor(120, 53, 15),
                        dashed: true,
                        width: 1.0,
                        label: Cow::Borrowed("rear"),
                        kept: false,
                    },
                ]
            })
            .unwrap_or_default(),
    };
    if let Some((m, alpha)) = measured {
        if let Some((label, y)) = m.chart_line(kind.name(), alpha) {
            lines.push(Line {
                t: &m.t,
                y: Cow::Owned(y),
                color: RGBColor(17, 24, 39),
                dashed: true,
                width: 1.0,
                label: Cow::Borrowed(label),
                kept: false,
            });
        }
    }
    ChartSpec {
        title,
        y_label: Cow::Owned(y_label),
        unit,
        lines,
        spans,
        span_color: RGBColor(37, 99, 235),
        cursor,
        cursor_b: f64::NAN,
        window: None,
        scale,
    }
}

/// Add runs kept to compare with (`kept`: each set's name, mode and series) to a time chart of
/// `kind`, under its live lines: dashed, in their mode's colour lightened, named "name: mode".
/// (The road chart has none: a kept run's road is drawn by the live one's.)
pub fn with_kept<'a>(spec: ChartSpec<'a>, kind: ChartKind, kept: &[(&'a str, Mode, &'a Series)]) -> ChartSpec<'a> {
    if kind == ChartKind::Road {
        return spec;
    }
    let scale = spec.scale;
    with_kept_lines(spec, kept, |m, s| time_chart(kind, &[(m, s)], None, f64::NAN, scale).lines)
}

/// Kept runs' lines (made by `lines` for a mode's series) under a chart's live ones.
fn with_kept_lines<'a>(
    mut spec: ChartSpec<'a>,
    kept: &[(&'a str, Mode, &'a Series)],
    lines_of: impl Fn(Mode, &'a Series) -> Vec<Line<'a>>,
) -> ChartSpec<'a> {
    if kept.is_empty() {
        return spec;
    }
    let mut lines = Vec::new();
    for &(name, m, s) in kept {
        for mut l in lines_of(m, s) {
            l.dashed = true;
            l.width = 1.0;
            l.color = lighten(l.color, 0.35);
            l.label = Cow::Owned(format!("{name}: {}", l.label));
            l.kept = true;
            lines.push(l);
        }
    }
    lines.append(&mut spec.lines);
    spec.lines = lines;
    spec
}

/// How a series' SI unit is shown on a chart: the unit and the factor from SI (pressures in
/// bar, flows in L/min, as the page's cards and charts show them).
pub fn display_unit(unit: &str) -> (&str, f64) {
    match unit {
        "Pa" => ("bar", 1e-5),
        "m^3/s" => ("L/min", 6e4),
        "m/s^2" => ("m/s^2", 1.0),
        "deg" => ("°", 1.0),
        u => (u, 1.0),
    }
}

/// The series the signal chart offers: every output series but time ([`ridelab_model::series::SERIES`]),
/// each with its display unit and a short title (its meaning up to the first comma or period).
pub fn signals() -> Vec<(&'static str, &'static str, String)> {
    ridelab_model::series::SERIES
        .iter()
        .filter(|(n, _, _)| *n != "t")
        .map(|(n, u, doc)| {
            let title = doc.split([',', '.']).next().unwrap_or(doc).trim();
            (*n, display_unit(u).0, title.to_string())
        })
        .collect()
}

/// A time chart of output series `name` (see [`signals`]) of the runs shown, kept runs of
/// the same modes dashed under them; None for a name that is no series.
pub fn signal_chart<'a>(
    name: &str,
    runs: &[(Mode, &'a Series)],
    kept: &[(&'a str, Mode, &'a Series)],
    cursor: f64,
    scale: f64,
) -> Option<ChartSpec<'a>> {
    let &(key, unit, doc) = ridelab_model::series::SERIES.iter().find(|(n, _, _)| *n == name && *n != "t")?;
    let (shown, k) = display_unit(unit);
    let column = move |s: &'a Series| -> Option<Cow<'a, [f64]>> {
        let (_, v) = s.columns().into_iter().find(|(n, _)| *n == key)?;
        Some(if k == 1.0 { Cow::Borrowed(&v[..]) } else { Cow::Owned(v.iter().map(|x| x * k).collect()) })
    };
    let line =
        move |m: Mode, s: &'a Series| -> Vec<Line<'a>> { column(s).map(|y| mode_line(m, s, y)).into_iter().collect() };
    let title = doc.split([',', '.']).next().unwrap_or(doc).trim();
    let spec = ChartSpec {
        title,
        y_label: Cow::Owned(format!("{key} ({shown})")),
        unit: shown,
        lines: runs.iter().flat_map(|&(m, s)| line(m, s)).collect(),
        spans: Vec::new(),
        span_color: RGBColor(37, 99, 235),
        cursor,
        cursor_b: f64::NAN,
        window: None,
        scale,
    };
    Some(with_kept_lines(spec, kept, line))
}

/// `c` mixed with white by `f` (0: itself, 1: white).
fn lighten(c: RGBColor, f: f64) -> RGBColor {
    let mix = |v: u8| (v as f64 + (255.0 - v as f64) * f).round() as u8;
    RGBColor(mix(c.0), mix(c.1), mix(c.2))
}

/// What to draw.
pub struct ChartSpec<'a> {
    pub title: &'a str,
    pub y_label: Cow<'a, str>,
    /// The y axis's unit (the readouts show it).
    pub unit: &'a str,
    pub lines: Vec<Line<'a>>,
    /// Spans of time to shade (e.g. PD active), s.
    pub spans: Vec<(f64, f64)>,
    pub span_color: RGBColor,
    /// Cursor time, s (NaN: none).
    pub cursor: f64,
    /// A second cursor, s (NaN: none): drawn dashed, its readout beside the first's.
    pub cursor_b: f64,
    /// The time window shown, s (None: the whole run); the y axis fits what is inside it.
    pub window: Option<(f64, f64)>,
    /// Device pixel ratio (fonts and lines scale with it).
    pub scale: f64,
}

/// A time chart's lines, CSS px (times the device pixel ratio and the presentation's zoom).
/// One pixel, as dense time plots draw them (three modes overlap less): on a plain screen
/// Firefox strokes a one-pixel line by its hairline rasteriser, several times faster than a
/// wider one: what keeps a slider's redraw inside a frame.
pub const TIME_LINE_WIDTH: f64 = 1.0;

/// Min/max decimation: for `width` columns over [t0, t1], the points (t, min) and (t, max) of
/// each column in time order, so that every extreme of the series survives.
pub fn minmax(t: &[f64], y: &[f64], t0: f64, t1: f64, width: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(y.len());
    if n <= 2 * width.max(1) {
        return t.iter().zip(y).map(|(a, b)| (*a, *b)).collect();
    }
    let w = width.max(1);
    let dt = (t1 - t0) / w as f64;
    let mut out = Vec::with_capacity(2 * w + 2);
    let mut i = 0;
    for col in 0..w {
        let end = if col + 1 == w { f64::INFINITY } else { t0 + dt * (col + 1) as f64 };
        let start = i;
        let (mut lo, mut hi) = (usize::MAX, usize::MAX);
        while i < n && t[i] < end {
            if lo == usize::MAX || y[i] < y[lo] {
                lo = i;
            }
            if hi == usize::MAX || y[i] > y[hi] {
                hi = i;
            }
            i += 1;
        }
        if i == start {
            continue;
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push((t[a], y[a]));
        if b != a {
            out.push((t[b], y[b]));
        }
    }
    out
}

/// The points of a polyline (in pixels, x non-decreasing) that draw it to within `tol` pixels:
/// every point left out lies within `tol` of the segment drawn across it, the first and last
/// always kept. Zhao and Saalfeld's sleeve: from the last kept point, the directions a chord
/// may take to pass within `tol` of every point since form a cone, narrowed by each point; the
/// first point outside it closes the chord at the one before. A 10-s series decimated to two
/// points a pixel column (see [`minmax`]) keeps its oscillations point for point and draws
/// its quiet stretches (before the bump, the decay) as a few segments: fewer canvas calls.
pub fn simplify(p: &[(f64, f64)], tol: f64) -> Vec<usize> {
    let n = p.len();
    if n <= 2 || tol.is_nan() || tol <= 0.0 {
        return (0..n).collect();
    }
    let cross = |a: (f64, f64), b: (f64, f64)| a.0 * b.1 - a.1 * b.0;
    let tol2 = tol * tol;
    let mut keep = vec![0];
    let mut anchor = 0;
    // The cone as its two bounding unit directions, clockwise `lo` to counterclockwise `hi`
    // (None: no point beyond `tol` yet, every direction open); `empty` once they cross.
    let mut cone: Option<((f64, f64), (f64, f64))> = None;
    let mut empty = false;
    // The squared distance from the anchor of the last point taken (the farthest so far).
    let mut reach2 = 0.0f64;
    let mut i = 1;
    while i < n {
        let v = (p[i].0 - p[anchor].0, p[i].1 - p[anchor].1);
        let d2 = v.0 * v.0 + v.1 * v.1;
        let beyond = d2 > tol2;
        // A chord ending at p[i] must reach every point since (so that each lies beside it,
        // not beyond its end) and point into the cone.
        let outside = beyond
            && (empty
                || cone.is_some_and(|(lo, hi)| {
                    let mid = (lo.0 + hi.0, lo.1 + hi.1);
                    v.0 * mid.0 + v.1 * mid.1 <= 0.0 || cross(lo, v) < 0.0 || cross(v, hi) < 0.0
                }));
        if d2 < reach2 || outside {
            // p[i] cannot end this chord: it ends at p[i − 1], which starts the next.
            anchor = i - 1;
            keep.push(anchor);
            (cone, empty, reach2) = (None, false, 0.0);
            continue;
        }
        if beyond {
            // The tangents from the anchor to the circle of radius `tol` about p[i]: v turned
            // by ∓δ, sin δ = tol/d, as unit vectors.
            let inv_d = 1.0 / d2.sqrt();
            let (sn, cs) = (tol * inv_d, (1.0 - tol2 / d2).sqrt());
            let (ux, uy) = (v.0 * inv_d, v.1 * inv_d);
            let lo_new = (ux * cs + uy * sn, uy * cs - ux * sn);
            let hi_new = (ux * cs - uy * sn, uy * cs + ux * sn);
            let (lo, hi) = match cone {
                None => (lo_new, hi_new),
                Some((lo, hi)) => (
                    if cross(lo, lo_new) > 0.0 { lo_new } else { lo },
                    if cross(hi_new, hi) > 0.0 { hi_new } else { hi },
                ),
            };
            empty = cross(lo, hi) < 0.0;
            cone = Some((lo, hi));
        }
        reach2 = d2;
        i += 1;
    }
    if keep.last() != Some(&(n - 1)) {
        keep.push(n - 1);
    }
    keep
}

/// The time the live lines span together, s (every line's when all are kept runs; None: no
/// samples). A kept run of another duration does not move the time axis: the charts keep one.
fn time_span(lines: &[Line]) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
    let live = lines.iter().any(|l| !l.kept);
    for l in lines.iter().filter(|l| !live || !l.kept) {
        if let (Some(a), Some(b)) = (l.t.first(), l.t.last()) {
            t0 = t0.min(*a);
            t1 = t1.max(*b);
        }
    }
    t0.is_finite().then_some((t0, t1))
}

/// The time shown: `window` inside the lines' span (at least one sample interval wide), or
/// the whole span.
fn shown_span(lines: &[Line], window: Option<(f64, f64)>) -> Option<(f64, f64)> {
    let (t0, t1) = time_span(lines)?;
    let Some((a, b)) = window.filter(|(a, b)| a.is_finite() && b.is_finite() && b > a) else {
        return Some((t0, t1));
    };
    let (a, b) = (a.max(t0), b.min(t1));
    let least = lines.iter().find_map(|l| (l.t.len() > 1).then(|| l.t[1] - l.t[0])).unwrap_or(0.0);
    if b - a > least.max(1e-9) {
        Some((a, b))
    } else {
        Some((t0, t1))
    }
}

/// A line's points inside [a, b]: its samples there, and its values interpolated at both
/// edges, so that a zoomed line meets the plot's edges.
fn points_within(l: &Line, a: f64, b: f64) -> Vec<(f64, f64)> {
    let n = l.t.len().min(l.y.len());
    let (t, y) = (&l.t[..n], &l.y[..n]);
    let lo = t.partition_point(|v| *v < a);
    let hi = t.partition_point(|v| *v <= b);
    let mut pts = Vec::with_capacity(hi.saturating_sub(lo) + 2);
    let edge = |at: f64| ridelab_model::measured::interpolate(t, y, at).map(|v| (at, v));
    if lo > 0 && t.get(lo).is_none_or(|v| *v > a) {
        pts.extend(edge(a));
    }
    pts.extend(t[lo..hi].iter().zip(&y[lo..hi]).map(|(a, b)| (*a, *b)));
    if hi < n && hi > 0 && t[hi - 1] < b {
        pts.extend(edge(b));
    }
    pts
}

fn range(lines: &[Line], window: Option<(f64, f64)>) -> (f64, f64, f64, f64) {
    let Some((t0, t1)) = shown_span(lines, window) else {
        return (0.0, 1.0, -1.0, 1.0);
    };
    let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
    for l in lines {
        for (_, v) in points_within(l, t0, t1) {
            y0 = y0.min(v);
            y1 = y1.max(v);
        }
    }
    if !y0.is_finite() {
        return (t0, t1, -1.0, 1.0);
    }
    if y1 - y0 < 1e-12 {
        let c = 0.5 * (y0 + y1);
        let h = c.abs().max(1e-6) * 0.05 + 1e-9;
        return (t0, t1, c - h, c + h);
    }
    let pad = 0.06 * (y1 - y0);
    (t0, t1, y0 - pad, y1 + pad)
}

/// A chart's sizes at its scale (the device pixel ratio): pixels and fonts.
#[derive(Clone, Copy, Debug)]
struct Pen {
    s: f64,
}

impl Pen {
    /// The pen of a chart drawn at `scale` on `area`, which it clears to white.
    fn start<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, scale: f64) -> Result<Pen, String>
    where
        DB::ErrorType: 'static,
    {
        area.fill(&WHITE).map_err(err)?;
        Ok(Pen { s: scale.max(0.5) })
    }

    fn px(self, v: f64) -> u32 {
        (v * self.s).round() as u32
    }

    fn font(self, size: f64) -> (&'static str, f64) {
        ("sans-serif", size * self.s)
    }
}

fn err<E: std::fmt::Debug>(x: E) -> String {
    format!("{x:?}")
}

/// The page's look of a chart's mesh: label and description fonts, light and bold grid lines.
trait PageMesh {
    fn page(&mut self, pen: Pen) -> &mut Self;
}

impl<X: plotters::coord::ranged1d::Ranged, Y: plotters::coord::ranged1d::Ranged, DB: DrawingBackend> PageMesh
    for plotters::chart::MeshStyle<'_, '_, X, Y, DB>
{
    fn page(&mut self, pen: Pen) -> &mut Self {
        self.label_style(pen.font(11.0))
            .axis_desc_style(pen.font(12.0))
            .light_line_style(RGBColor(241, 245, 249))
            .bold_line_style(RGBColor(226, 232, 240))
    }
}

/// A chart's title at the top centre of `area` inside its margins (`margin` on the left and the
/// top, `margin_right` on the right, px), as plotters' `caption` places it; returns the top margin
/// the chart's builder takes (the margin, the title and its padding). Plotters' `caption` measures
/// the title first, and on the web a measurement lays out a hidden element in the document
/// (plotters' `estimate_layout` appends a span and reads its `offsetHeight`): a forced layout of
/// the whole page for every chart, most of a redraw's time. The title's height here is its line
/// box, 1.2 × the font size (CSS `line-height: normal` of the common sans-serif fonts is
/// 1.15-1.2), so drawing a chart measures no text. No title takes no room.
fn caption<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    size: f64,
    margin: u32,
    margin_right: u32,
) -> Result<u32, String>
where
    DB::ErrorType: 'static,
{
    if title.is_empty() {
        return Ok(margin);
    }
    let text_h = (1.2 * size).ceil() as u32;
    let pad = (text_h / 2).min(5);
    let width = area.dim_in_pixel().0;
    let x = margin as i32 + (width.saturating_sub(margin + margin_right) / 2) as i32;
    let font = ("sans-serif", size).into_font().color(&RGBColor(17, 24, 39)).pos(Pos::new(HPos::Center, VPos::Top));
    area.draw(&Text::new(title.to_string(), (x, (margin + pad) as i32), font)).map_err(|x| format!("{x:?}"))?;
    Ok(margin + 2 * pad + text_h)
}

/// An axis as a chart draws it: its range, where its ticks are and what each reads (from
/// [`crate::ticks`], the one rule for every chart's labels).
pub struct Scale {
    pub lo: f64,
    pub hi: f64,
    pub ticks: Vec<f64>,
    pub labels: Vec<String>,
}

impl Scale {
    /// A linear axis over [lo, hi], at most `max` ticks at 1-2-5 steps.
    pub fn linear(lo: f64, hi: f64, max: usize) -> Scale {
        let a = ticks::linear(lo, hi, max);
        Scale { lo: a.lo, hi: a.hi, labels: a.labels(), ticks: a.ticks }
    }

    /// An axis whose ticks sit at given positions with given labels (cells, categories).
    pub fn at(lo: f64, hi: f64, ticks: Vec<f64>, labels: Vec<String>) -> Scale {
        Scale { lo, hi, ticks, labels }
    }

    /// An axis drawn over log10 of its values (lo, hi > 0): ticks at the decades inside it
    /// ("1, 10, 100" or "10⁻⁶"), or, spanning less than two, at 1-2-5 steps of the values.
    pub fn log10(lo: f64, hi: f64) -> Scale {
        let decades = ticks::decades(lo, hi);
        if decades.len() >= 2 {
            let labels = decades.iter().map(|d| ticks::decade_label(*d)).collect();
            return Scale::at(lo.log10(), hi.log10(), decades.iter().map(|d| d.log10()).collect(), labels);
        }
        let a = ticks::linear(lo, hi, 6);
        let inside: Vec<f64> = a.ticks.iter().copied().filter(|t| *t > 0.0).collect();
        let labels = inside.iter().map(|t| ticks::label(*t, a.step)).collect();
        Scale::at(lo.log10(), hi.log10(), inside.iter().map(|t| t.log10()).collect(), labels)
    }

    /// The label of tick `v` (empty for a value that is not one of the ticks).
    fn label_at(&self, v: f64) -> String {
        self.ticks.iter().position(|t| *t == v).map(|i| self.labels[i].clone()).unwrap_or_default()
    }

    /// The widest label, characters.
    fn widest(&self) -> usize {
        self.labels.iter().map(|l| l.chars().count()).max().unwrap_or(1)
    }

    /// The axis as plotters takes it: the range with exactly these ticks.
    fn ranged(&self) -> Ticked {
        Ticked { linear: (self.lo..self.hi).into(), ticks: self.ticks.clone() }
    }
}

/// A linear axis with the ticks of its [`Scale`] (plotters' own f64 axis places them itself,
/// and its key-point combinator cannot take a label formatter).
#[derive(Clone)]
struct Ticked {
    linear: plotters::coord::types::RangedCoordf64,
    ticks: Vec<f64>,
}

impl plotters::coord::ranged1d::Ranged for Ticked {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.linear.map(value, limit)
    }

    fn key_points<Hint: plotters::coord::ranged1d::KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        // No minor grid lines: each would be a canvas call.
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.linear.range()
    }
}

/// A chart whose two axes are [`Scale`]s.
type Plot<'a, DB> = ChartContext<'a, DB, Cartesian2d<Ticked, Ticked>>;

/// The room a y axis needs beside the plot, px at scale 1: its widest label (0.6 em a
/// character at 11 px), the gap and tick, and the axis title's line (12 px × 1.2), so that the
/// title never covers a label's sign; at least 62.
fn y_label_room(y: &Scale) -> f64 {
    label_room(y.widest())
}

/// [`y_label_room`] for labels of at most `chars` characters.
fn label_room(chars: usize) -> f64 {
    (0.6 * 11.0 * chars as f64 + 14.0 + 1.2 * 12.0 + 4.0).max(62.0)
}

/// The chart frame every plot here shares: caption, margins and label areas scaled by the
/// device pixel ratio, the axes' ticks and labels from their [`Scale`]s and their titles
/// (`desc`: x, y), the grid (`grid`: lines at the ticks).
fn frame<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: &str,
    x: &Scale,
    y: &Scale,
    desc: (&str, &str),
    grid: bool,
    pen: Pen,
) -> Result<Plot<'a, DB>, String>
where
    DB::ErrorType: 'static,
{
    let top = caption(area, title, 14.0 * pen.s, pen.px(8.0), pen.px(22.0))?;
    let mut chart = ChartBuilder::on(area)
        .margin(pen.px(8.0))
        .margin_right(pen.px(22.0))
        .margin_top(top)
        .x_label_area_size(pen.px(34.0))
        .y_label_area_size(pen.px(y_label_room(y)))
        .build_cartesian_2d(x.ranged(), y.ranged())
        .map_err(|x| format!("{x:?}"))?;
    let (fx, fy) = (|v: &f64| x.label_at(*v), |v: &f64| y.label_at(*v));
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(desc.0).y_desc(desc.1).page(pen).x_label_formatter(&fx).y_label_formatter(&fy);
    if !grid {
        mesh.disable_mesh();
    }
    mesh.draw().map_err(err)?;
    Ok(chart)
}

/// What a legend entry's key shows.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Key {
    /// A line (dashed or solid), its width × [`TIME_LINE_WIDTH`].
    Line { dashed: bool, width: f64 },
    /// A filled dot, as a scatter's points.
    Dot,
    /// A cross, as a marked point.
    Cross,
    /// A ring, as a marked gain.
    Ring,
    /// A hollow square, as a marked limit.
    Square,
}

/// Where a legend sits in the plot.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Corner {
    UpperRight,
    MiddleRight,
    LowerLeft,
}

/// A legend in a corner of the plot (`plot`: left, top, right, bottom, px): a key and the label
/// of every entry. Drawn by hand with the labels' widths estimated from the font size (0.6 em
/// a character), so that drawing a chart asks the page to measure no text: plotters' series
/// labels measure each label, which in the browser lays out a hidden element in the page (a
/// layout of the whole page each, about 1 ms a chart).
fn key_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(&str, RGBColor, Key)],
    plot: [i32; 4],
    corner: Corner,
    s: f64,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    if entries.is_empty() {
        return Ok(());
    }
    let p = |v: f64| (v * s).round() as i32;
    let size = 11.0 * s;
    let chars = entries.iter().map(|e| e.0.chars().count()).max().unwrap_or(0) as f64;
    let (key, gap, pad, row) = (p(16.0), p(5.0), p(5.0), p(14.0));
    let w = pad * 2 + key + gap + (chars * 0.6 * size).ceil() as i32;
    let h = pad * 2 + row * entries.len() as i32;
    let [left, top, right, bottom] = plot;
    let (x0, y0) = match corner {
        Corner::UpperRight => (right - w - p(6.0), top + p(6.0)),
        Corner::MiddleRight => (right - w - p(6.0), (top + bottom - h) / 2),
        Corner::LowerLeft => (left + p(6.0), bottom - h - p(6.0)),
    };
    area.draw(&Rectangle::new([(x0, y0), (x0 + w, y0 + h)], WHITE.mix(0.85).filled()))?;
    area.draw(&Rectangle::new([(x0, y0), (x0 + w, y0 + h)], RGBColor(203, 213, 225)))?;
    for (i, (label, color, kind)) in entries.iter().enumerate() {
        let y = y0 + pad + row * i as i32 + row / 2;
        let x = x0 + pad;
        let width = match kind {
            Key::Line { width, .. } => *width,
            _ => 1.0,
        };
        let style = ShapeStyle {
            color: color.to_rgba(),
            filled: false,
            stroke_width: p(TIME_LINE_WIDTH * width).max(1) as u32,
        };
        match kind {
            Key::Line { dashed: true, .. } => {
                let dash = key / 3;
                area.draw(&PathElement::new(vec![(x, y), (x + dash, y)], style))?;
                area.draw(&PathElement::new(vec![(x + 2 * dash, y), (x + key, y)], style))?;
            }
            Key::Line { dashed: false, .. } => area.draw(&PathElement::new(vec![(x, y), (x + key, y)], style))?,
            Key::Dot => area.draw(&Circle::new((x + key / 2, y), p(4.0).max(1) as u32, color.filled()))?,
            Key::Cross => area.draw(&Cross::new(
                (x + key / 2, y),
                p(5.0).max(1) as u32,
                ShapeStyle { color: color.to_rgba(), filled: false, stroke_width: p(2.0).max(1) as u32 },
            ))?,
            Key::Ring => area.draw(&Circle::new(
                (x + key / 2, y),
                p(5.0).max(1) as u32,
                ShapeStyle { color: color.to_rgba(), filled: false, stroke_width: p(2.0).max(1) as u32 },
            ))?,
            Key::Square => area.draw(&Rectangle::new(
                [(x + key / 2 - p(5.0), y - p(5.0)), (x + key / 2 + p(5.0), y + p(5.0))],
                ShapeStyle { color: color.to_rgba(), filled: false, stroke_width: p(2.0).max(1) as u32 },
            ))?,
        }
        let font =
            ("sans-serif", size).into_font().color(&RGBColor(17, 24, 39)).pos(Pos::new(HPos::Left, VPos::Center));
        area.draw(&Text::new(label.to_string(), (x + key + gap, y), font))?;
    }
    Ok(())
}

/// The plot rectangle of a chart in its drawing area's pixels: left, top, right, bottom.
fn plot_rect<DB: DrawingBackend, C: plotters::coord::CoordTranslate>(chart: &ChartContext<'_, DB, C>) -> [i32; 4] {
    let plot = chart.plotting_area();
    let (bx, by) = plot.get_base_pixel();
    let (w, h) = plot.dim_in_pixel();
    [bx, by, bx + w as i32, by + h as i32]
}

/// Where a drawn time chart's plot sits and what it shows at the cursor, for the page's pointer
/// handling and readout (so it need not guess the chart's insets).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Drawn {
    /// The plotting rectangle in device pixels of the canvas: left, top, right, bottom.
    pub plot: [i32; 4],
    /// The time axis's range, s: the plot's left and right edges.
    pub t_range: [f64; 2],
    /// Each line's value at the cursor (none without a cursor inside the time range).
    pub readout: Vec<Readout>,
    /// Each line's value at the second cursor (none without one inside the time range).
    pub readout_b: Vec<Readout>,
    /// The whole run's time span, s (what a reset of the zoom shows).
    pub t_full: [f64; 2],
    /// Each line's least and largest value in the time shown: the chart's text summary.
    pub extent: Vec<Extent>,
    /// The y axis's label, with its unit.
    pub y_label: String,
    /// The y axis's unit alone.
    pub unit: String,
}

/// A line's least and largest value over the time shown, and when each falls, s.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Extent {
    pub label: String,
    pub min: f64,
    pub t_min: f64,
    pub max: f64,
    pub t_max: f64,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Readout {
    pub label: String,
    /// CSS colour of the line.
    pub color: String,
    pub value: f64,
}

/// Each line's value at time `t` (linear between samples; none outside a line's time span).
pub fn readout(spec: &ChartSpec, t: f64) -> Vec<Readout> {
    if !t.is_finite() {
        return Vec::new();
    }
    spec.lines
        .iter()
        .filter_map(|l| {
            ridelab_model::measured::interpolate(l.t, &l.y, t).map(|value| Readout {
                label: l.label.to_string(),
                color: format!("rgb({}, {}, {})", l.color.0, l.color.1, l.color.2),
                value,
            })
        })
        .collect()
}

/// Draw a chart on a drawing area: title, axes with units, a legend naming every line, the
/// shaded spans and the cursor. Returns where the plot sits and the readout at the cursor.
pub fn draw<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, spec: &ChartSpec) -> Result<Drawn, String>
where
    DB::ErrorType: 'static,
{
    let pen = Pen::start(area, spec.scale)?;
    let (t0, t1, y0, y1) = range(&spec.lines, spec.window);
    let (d0, d1) = (t0, t1);
    let t_full = time_span(&spec.lines).map_or([t0, t1], |(a, b)| [a, b]);
    let (xs, ys) = (Scale::linear(t0, t1, 10), Scale::linear(y0, y1, 6));
    let (t0, t1, y0, y1) = (xs.lo, xs.hi, ys.lo, ys.hi);
    let mut chart = frame(area, spec.title, &xs, &ys, ("time (s)", spec.y_label.as_ref()), true, pen)?;
    for (a, b) in spec.spans.iter().filter(|(a, b)| *b > t0 && *a < t1) {
        let (a, b) = (a.max(t0), b.min(t1));
        chart
            .draw_series(std::iter::once(Rectangle::new([(a, y0), (b, y1)], spec.span_color.mix(0.18).filled())))
            .map_err(err)?;
    }
    let mut extent = Vec::with_capacity(spec.lines.len());
    // Two points a pixel column, then only those that move the line by a quarter pixel.
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let (sx, sy) = (pw.max(1) as f64 / (t1 - t0), ph.max(1) as f64 / (y1 - y0));
    for l in &spec.lines {
        let within = points_within(l, d0, d1);
        if let Some(e) = within.iter().fold(None::<Extent>, |e, &(t, y)| {
            Some(match e {
                None => Extent { label: l.label.to_string(), min: y, t_min: t, max: y, t_max: t },
                Some(mut e) => {
                    if y < e.min {
                        (e.min, e.t_min) = (y, t);
                    }
                    if y > e.max {
                        (e.max, e.t_max) = (y, t);
                    }
                    e
                }
            })
        }) {
            extent.push(e);
        }
        let (wt, wy): (Vec<f64>, Vec<f64>) = within.into_iter().unzip();
        let pts = minmax(&wt, &wy, t0, t1, pw as usize);
        // (A single sample spans no time: nothing to simplify, and no finite scale.)
        let pts: Vec<(f64, f64)> = if sx.is_finite() && sy.is_finite() {
            let in_px: Vec<(f64, f64)> = pts.iter().map(|&(t, y)| ((t - t0) * sx, (y - y0) * sy)).collect();
            simplify(&in_px, 0.25).into_iter().map(|i| pts[i]).collect()
        } else {
            pts
        };
        let style = ShapeStyle {
            color: l.color.to_rgba(),
            filled: false,
            stroke_width: pen.px(TIME_LINE_WIDTH * l.width).max(1),
        };
        if l.dashed {
            chart.draw_series(DashedLineSeries::new(pts, pen.px(6.0), pen.px(4.0), style)).map_err(err)?;
        } else {
            chart.draw_series(LineSeries::new(pts, style)).map_err(err)?;
        }
    }
    let inside = |c: f64| c.is_finite() && c >= t0 && c <= t1;
    let (cursor_in, b_in) = (inside(spec.cursor), inside(spec.cursor_b));
    let ink = ShapeStyle { color: RGBColor(15, 23, 42).mix(0.6), filled: false, stroke_width: pen.px(1.0).max(1) };
    if cursor_in {
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(spec.cursor, y0), (spec.cursor, y1)], ink)))
            .map_err(err)?;
    }
    if b_in {
        let b = spec.cursor_b;
        chart.draw_series(DashedLineSeries::new(vec![(b, y0), (b, y1)], pen.px(5.0), pen.px(3.0), ink)).map_err(err)?;
    }
    let plot = chart.plotting_area();
    let (bx, by) = plot.get_base_pixel();
    let (w, h) = plot.dim_in_pixel();
    let keys: Vec<(&str, RGBColor, Key)> = spec
        .lines
        .iter()
        .map(|l| (l.label.as_ref(), l.color, Key::Line { dashed: l.dashed, width: l.width }))
        .collect();
    key_legend(area, &keys, [bx, by, bx + w as i32, by + h as i32], Corner::UpperRight, pen.s).map_err(err)?;
    area.present().map_err(err)?;
    Ok(Drawn {
        plot: [bx, by, bx + w as i32, by + h as i32],
        t_range: [t0, t1],
        readout: if cursor_in { readout(spec, spec.cursor) } else { Vec::new() },
        readout_b: if b_in { readout(spec, spec.cursor_b) } else { Vec::new() },
        t_full,
        extent,
        y_label: spec.y_label.to_string(),
        unit: spec.unit.to_string(),
    })
}

/// A spectrum chart: one line per mode on log-log axes.
pub struct SpectrumSpec<'a> {
    pub title: &'a str,
    pub y_label: &'a str,
    /// (mode, frequencies Hz, values).
    pub lines: Vec<(Mode, &'a [f64], &'a [f64])>,
    pub scale: f64,
}

/// Draw spectra on log-log axes (frequency 0.2 Hz to the data's top; zero and negative values
/// are left out), a legend naming each mode.
pub fn draw_spectrum<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, spec: &SpectrumSpec) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let pen = Pen::start(area, spec.scale)?;
    let f_lo = 0.2;
    let pts = |f: &[f64], v: &[f64]| -> Vec<(f64, f64)> {
        f.iter().zip(v).filter(|(f, v)| **f >= f_lo && **v > 0.0 && v.is_finite()).map(|(f, v)| (*f, *v)).collect()
    };
    let all: Vec<(f64, f64)> = spec.lines.iter().flat_map(|(_, f, v)| pts(f, v)).collect();
    let f_hi = all.iter().map(|p| p.0).fold(f_lo * 10.0, f64::max);
    let (mut lo, mut hi) = all.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| (a.min(p.1), b.max(p.1)));
    if !lo.is_finite() || hi <= 0.0 {
        (lo, hi) = (1e-6, 1.0);
    }
    // At most ten decades below the top: the floor of a spectrum is numerical noise.
    let lo = lo.max(hi * 1e-10) * 0.5;
    let top = caption(area, spec.title, 14.0 * pen.s, pen.px(8.0), pen.px(22.0))?;
    let (xt, yt) = (ticks::log_ticks(f_lo, f_hi), ticks::log_ticks(lo, hi * 2.0));
    let widest = yt.iter().map(|v| ticks::log_label(*v).chars().count()).max().unwrap_or(1);
    let mut chart = ChartBuilder::on(area)
        .margin(pen.px(8.0))
        .margin_right(pen.px(22.0))
        .margin_top(top)
        .x_label_area_size(pen.px(34.0))
        .y_label_area_size(pen.px(label_room(widest)))
        .build_cartesian_2d(
            (f_lo..f_hi).log_scale().with_key_points(xt),
            (lo..hi * 2.0).log_scale().with_key_points(yt),
        )
        .map_err(|x| format!("{x:?}"))?;
    chart
        .configure_mesh()
        .x_desc("frequency (Hz, log axis)")
        .y_desc(spec.y_label)
        .x_label_formatter(&|v| ticks::log_label(*v))
        .y_label_formatter(&|v| ticks::log_label(*v))
        .page(pen)
        .draw()
        .map_err(err)?;
    for (m, f, v) in &spec.lines {
        let c = mode_color(*m);
        chart
            .draw_series(LineSeries::new(
                pts(f, v),
                ShapeStyle { color: c.to_rgba(), filled: false, stroke_width: pen.px(1.6).max(1) },
            ))
            .map_err(err)?;
    }
    let keys: Vec<(&str, RGBColor, Key)> = spec
        .lines
        .iter()
        .map(|(m, _, _)| (m.label(), mode_color(*m), Key::Line { dashed: false, width: 1.0 }))
        .collect();
    key_legend(area, &keys, plot_rect(&chart), Corner::UpperRight, pen.s).map_err(err)?;
    area.present().map_err(err)?;
    Ok(())
}

/// Box plots of a Monte Carlo study: per metric panel, one box per mode (5th to 95th
/// percentile, the median across it, whiskers to the extremes).
pub fn draw_robust<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    report: &ridelab_analysis::robust::RobustReport,
    metrics: &[&str],
    scale: f64,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let pen = Pen::start(area, scale)?;
    let panels = area.split_evenly((1, metrics.len().max(1)));
    for (panel, name) in panels.iter().zip(metrics) {
        let Some(def) = ridelab_model::metrics::METRICS.iter().find(|d| d.name == *name) else { continue };
        let k = def.display_scale;
        let boxes: Vec<(usize, Mode, &ridelab_analysis::robust::Spread)> = report
            .modes
            .iter()
            .enumerate()
            .filter_map(|(i, m)| report.metrics.get(m).and_then(|per| per.get(*name)).map(|sp| (i, *m, sp)))
            .collect();
        let (lo, hi) = boxes
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, _, sp)| (a.min(sp.min * k), b.max(sp.max * k)));
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let pad = 0.08 * (hi - lo).max(1e-9);
        let n = report.modes.len().max(1);
        let labels: Vec<String> = report.modes.iter().map(|m| m.label().to_string()).collect();
        let top =
            caption(panel, &format!("{} ({})", def.label, def.display_unit), 13.0 * pen.s, pen.px(8.0), pen.px(8.0))?;
        let (xs, ys) = (
            Scale::at(-0.5, n as f64 - 0.5, (0..n).map(|i| i as f64).collect(), labels),
            Scale::linear(lo - pad, hi + pad, 6),
        );
        let mut chart = ChartBuilder::on(panel)
            .margin(pen.px(8.0))
            .margin_top(top)
            .x_label_area_size(pen.px(28.0))
            .y_label_area_size(pen.px(y_label_room(&ys) - 1.2 * 12.0))
            .build_cartesian_2d(xs.ranged(), ys.ranged())
            .map_err(|x| format!("{x:?}"))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_label_formatter(&|v| xs.label_at(*v))
            .y_label_formatter(&|v| ys.label_at(*v))
            .label_style(pen.font(11.0))
            .draw()
            .map_err(err)?;
        for (i, m, sp) in &boxes {
            let c = mode_color(*m);
            let x = *i as f64;
            let line = ShapeStyle { color: c.to_rgba(), filled: false, stroke_width: pen.px(2.0).max(1) };
            chart
                .draw_series(std::iter::once(PathElement::new(vec![(x, sp.min * k), (x, sp.max * k)], line)))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(x - 0.25, sp.p5 * k), (x + 0.25, sp.p95 * k)],
                    c.mix(0.35).filled(),
                )))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Rectangle::new([(x - 0.25, sp.p5 * k), (x + 0.25, sp.p95 * k)], line)))
                .map_err(err)?;
            let median = ShapeStyle { color: BLACK.to_rgba(), filled: false, stroke_width: pen.px(2.5).max(1) };
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x - 0.25, sp.p50 * k), (x + 0.25, sp.p50 * k)],
                    median,
                )))
                .map_err(err)?;
        }
    }
    area.present().map_err(err)?;
    Ok(())
}

/// A root-locus plot: pole paths per branch (one colour each) and marked poles.
pub struct LocusSpec<'a> {
    pub title: &'a str,
    /// For each branch: label, colour, poles [re, im] (rad/s) along the gain sweep.
    pub branches: Vec<(String, RGBColor, Vec<[f64; 2]>)>,
    /// Poles at the current gain, marked.
    pub marked: Vec<[f64; 2]>,
    /// Gains of note on the current branch, each marked at its poles: label, poles (the 6 dB
    /// margin point and the sampled loop's limit).
    pub gains: Vec<(String, Vec<[f64; 2]>)>,
    /// The whole locus (zoomed out) instead of the poles that matter.
    pub all: bool,
    pub scale: f64,
}

/// The root locus's branch colours: none of the modes' (black, ARC's blue, PRC's orange).
pub const LOCUS_COLORS: [RGBColor; 3] = [RGBColor(13, 148, 136), RGBColor(124, 58, 237), RGBColor(219, 39, 119)];

/// Draw a root locus (real part vs imaginary part, rad/s).
pub fn draw_locus<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, spec: &LocusSpec) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let pen = Pen::start(area, spec.scale)?;
    let (x0, x1, y1) = locus_window(spec);
    let (xs, ys) = (Scale::linear(x0, x1, 8), Scale::linear(-y1, y1, 7));
    let (x0, x1, y1) = (xs.lo, xs.hi, ys.hi.min(-ys.lo));
    let mut chart = frame(area, spec.title, &xs, &ys, ("real part (rad/s)", "imaginary part (rad/s)"), true, pen)?;
    // The imaginary axis: poles right of it are unstable.
    if x0 < 0.0 && x1 > 0.0 {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(0.0, ys.lo), (0.0, ys.hi)],
                ShapeStyle { color: RGBColor(71, 85, 105).to_rgba(), filled: false, stroke_width: pen.px(1.5).max(1) },
            )))
            .map_err(err)?;
    }
    // Only what lies inside the window (plotters would pin the rest to its edges).
    let inside = |p: &&[f64; 2]| p[0] >= x0 && p[0] <= x1 && p[1].abs() <= y1;
    for (_, color, pts) in &spec.branches {
        chart
            .draw_series(pts.iter().filter(inside).map(|p| Circle::new((p[0], p[1]), pen.px(1.6), color.filled())))
            .map_err(err)?;
    }
    chart
        .draw_series(spec.marked.iter().filter(inside).map(|p| {
            Cross::new(
                (p[0], p[1]),
                pen.px(6.0),
                ShapeStyle { color: BLACK.to_rgba(), filled: false, stroke_width: pen.px(2.0) },
            )
        }))
        .map_err(err)?;
    // The gains of note: a ring (the 6 dB margin) and a square (the limit) at each pole.
    let ink = RGBColor(17, 24, 39);
    for (i, (_, poles)) in spec.gains.iter().enumerate() {
        let style = ShapeStyle { color: ink.to_rgba(), filled: false, stroke_width: pen.px(2.0).max(1) };
        let r = pen.px(6.0) as i32;
        for p in poles.iter().filter(inside) {
            if i == 0 {
                chart.draw_series(std::iter::once(Circle::new((p[0], p[1]), r as u32, style))).map_err(err)?;
            } else {
                let (x, y) = chart.backend_coord(&(p[0], p[1]));
                area.draw(&Rectangle::new([(x - r, y - r), (x + r, y + r)], style)).map_err(err)?;
            }
        }
    }
    // The legend in the lower left: the region of interest is the right half (the dominant
    // poles and the imaginary-axis crossing), and the locus is symmetric, so the lower left
    // quadrant repeats the upper one.
    let mut keys: Vec<(&str, RGBColor, Key)> =
        spec.branches.iter().map(|(l, c, _)| (l.as_str(), *c, Key::Dot)).collect();
    keys.push(("current K_f", BLACK, Key::Cross));
    for (i, (label, _)) in spec.gains.iter().enumerate() {
        keys.push((label.as_str(), ink, if i == 0 { Key::Ring } else { Key::Square }));
    }
    key_legend(area, &keys, plot_rect(&chart), Corner::LowerLeft, pen.s).map_err(err)?;
    area.present().map_err(err)?;
    Ok(())
}

/// The locus's window (real from, real to, ±imaginary), rad/s. Zoomed in (the default):
/// around the poles that matter, the branches' poles within 2.5 times the dominant marked pole
/// (the least-damped oscillatory one at the current K_f, else the slowest) and the marked
/// gains, the imaginary axis in view; the far poles (the valve's and the filter's) fall outside
/// and are clipped. Zoomed out ([`LocusSpec::all`]): every pole.
pub fn locus_window(spec: &LocusSpec) -> (f64, f64, f64) {
    let marks = spec.marked.iter().chain(spec.gains.iter().flat_map(|g| g.1.iter()));
    let all: Vec<[f64; 2]> = spec.branches.iter().flat_map(|b| b.2.iter().copied()).chain(marks.copied()).collect();
    if all.is_empty() {
        return (-1.0, 1.0, 1.0);
    }
    // Each marked gain's pole nearest instability (its least-damped oscillatory one).
    let critical = spec
        .gains
        .iter()
        .filter_map(|g| g.1.iter().filter(|p| p[1].abs() > 1e-9).max_by(|a, b| a[0].total_cmp(&b[0])).copied());
    let norm = |p: &[f64; 2]| (p[0] * p[0] + p[1] * p[1]).sqrt();
    let oscillatory = spec.marked.iter().filter(|p| p[1].abs() > 1e-9).map(norm).fold(0.0f64, f64::max);
    let reach =
        if oscillatory > 0.0 { oscillatory } else { spec.marked.iter().map(norm).fold(f64::INFINITY, f64::min) };
    let near: Vec<[f64; 2]> = if spec.all || !(reach.is_finite() && reach > 0.0) {
        all
    } else {
        all.into_iter().filter(|p| norm(p) <= 2.5 * reach).chain(critical).collect()
    };
    let (lo, hi) = near.iter().fold((0.0f64, 0.0f64), |(a, b), p| (a.min(p[0]), b.max(p[0])));
    let top = near.iter().map(|p| p[1].abs()).fold(0.0f64, f64::max);
    let width = (hi - lo).max(1e-9);
    // Room on both sides, the right side at least a tenth of the width (the unstable half).
    let (x0, x1) = (lo - 0.08 * width, hi.max(0.0) + 0.1 * width);
    (x0, x1, (1.1 * top).max(0.1 * width))
}

/// A sweep result: a line per mode over one axis, or a heatmap of one mode over two.
pub struct SweepSpec<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    /// A heatmap's value: its name and unit, over the colour scale.
    pub z_label: &'a str,
    pub xs: &'a [f64],
    /// Second axis values (empty: a line chart).
    pub ys: &'a [f64],
    /// Lines: (label, colour, values over xs). Heatmap: one entry, values row-major [iy][ix].
    pub data: Vec<(String, RGBColor, Vec<f64>)>,
    pub log_x: bool,
    /// The variant to mark: [ix] on lines, [ix, iy] on a heatmap.
    pub picked: Option<Vec<usize>>,
    /// ARC's pressure-loop gain margin of each variant, dB (laid out as a line's or the
    /// heatmap's values; empty: not known): ARC's points below the presets' 6 dB are marked,
    /// those below 0 dB (past the stability limit) crossed out.
    pub margins: Vec<f64>,
    pub scale: f64,
}

/// The gain margin under which a sweep marks a variant as near the stability limit, dB.
const NEAR_DB: f64 = 6.0;
/// Marks: past the stability limit (red), near it (amber).
const PAST: RGBColor = RGBColor(220, 38, 38);
const NEAR: RGBColor = RGBColor(217, 119, 6);

/// A sweep chart as a front end describes it (JSON): every field required, unknown ones
/// refused, so that a mistake is an error naming the field rather than a silent default.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepChart {
    pub title: String,
    /// The axes' labels, with their units.
    pub x_label: String,
    pub y_label: String,
    /// A heatmap's value, its name and unit (over the colour scale; unused by lines).
    #[serde(default)]
    pub z_label: String,
    /// First axis values.
    pub xs: Vec<f64>,
    /// Second axis values (empty: a line chart over `xs`).
    pub ys: Vec<f64>,
    pub log_x: bool,
    /// Lines: one per mode, `values` over `xs`. Heatmap: exactly one, row-major [iy][ix].
    pub data: Vec<SweepData>,
    /// The variant to mark (optional): [ix] on lines, [ix, iy] on a heatmap.
    #[serde(default)]
    pub picked: Option<Vec<usize>>,
    /// ARC's gain margin of each variant, dB, laid out as the values (optional; null: none).
    #[serde(default)]
    pub margins: Vec<Option<f64>>,
}

#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepData {
    pub label: String,
    /// Its colour is the mode's.
    pub mode: Mode,
    /// null: no value (the run failed).
    pub values: Vec<Option<f64>>,
}

impl SweepChart {
    /// Parse and check a sweep chart; the error names the field and the rule.
    pub fn from_json(text: &str) -> Result<SweepChart, String> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let c: SweepChart = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = ridelab_model::validate::plain_words(&e.into_inner().to_string());
            if path == "." {
                inner
            } else {
                format!("{path}: {inner}")
            }
        })?;
        c.check()?;
        Ok(c)
    }

    fn check(&self) -> Result<(), String> {
        let cells = if self.ys.is_empty() { self.xs.len() } else { self.xs.len() * self.ys.len() };
        if !self.margins.is_empty() && self.margins.len() != cells {
            return Err(format!("margins: {} for {cells} variants", self.margins.len()));
        }
        if self.xs.is_empty() {
            return Err("xs: a sweep needs at least one value".into());
        }
        if self.log_x && self.xs.iter().any(|x| *x <= 0.0) {
            return Err("xs: a log axis needs values > 0".into());
        }
        if self.ys.is_empty() {
            if let Some((i, d)) = self.data.iter().enumerate().find(|(_, d)| d.values.len() != self.xs.len()) {
                return Err(format!("data[{i}].values: {} values for {} xs", d.values.len(), self.xs.len()));
            }
        } else {
            if self.data.len() != 1 {
                return Err(format!("data: a heatmap shows exactly one series, not {}", self.data.len()));
            }
            let want = self.xs.len() * self.ys.len();
            if self.data[0].values.len() != want {
                return Err(format!("data[0].values: {} values for {want} cells (xs × ys)", self.data[0].values.len()));
            }
        }
        Ok(())
    }

    /// What [`draw_sweep`] draws (missing values as NaN).
    pub fn spec(&self, scale: f64) -> SweepSpec<'_> {
        SweepSpec {
            title: &self.title,
            x_label: &self.x_label,
            y_label: &self.y_label,
            z_label: &self.z_label,
            xs: &self.xs,
            ys: &self.ys,
            data: self
                .data
                .iter()
                .map(|d| {
                    (d.label.clone(), mode_color(d.mode), d.values.iter().map(|v| v.unwrap_or(f64::NAN)).collect())
                })
                .collect(),
            log_x: self.log_x,
            picked: self.picked.clone(),
            margins: self.margins.iter().map(|m| m.unwrap_or(f64::NAN)).collect(),
            scale,
        }
    }
}

fn heat(f: f64) -> RGBColor {
    // Blue (low) to amber (high).
    let f = f.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    RGBColor(lerp(37.0, 245.0), lerp(99.0, 158.0), lerp(235.0, 11.0))
}

/// Where a drawn sweep's plot sits, for the page to map a click to a variant.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SweepDrawn {
    /// The plotting rectangle in device pixels: left, top, right, bottom.
    pub plot: [i32; 4],
    /// The x axis's range at the plot's left and right edges: log10 of the values with a log
    /// axis; cell indices −0.5 … nx − 0.5 in a heatmap.
    pub x_range: [f64; 2],
    /// The y axis's range at the plot's bottom and top (a heatmap: −0.5 … ny − 0.5).
    pub y_range: [f64; 2],
}

/// A number as the page shows it, `digits` after the point: in exponent form (three
/// significant figures) below 1e-3 or from 1e5 in magnitude, "–" when it is not finite. The one
/// rule for the charts' ticks and the page's readouts (wasm `formatNumber`).
pub fn format_number(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        "–".into()
    } else if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e5) {
        format!("{v:.2e}")
    } else {
        format!("{v:.digits$}")
    }
}

/// Draw a sweep as lines (1 axis) or a heatmap (2 axes: a cell per variant, ticks at the cells'
/// centres, a colour scale with its values), the picked variant marked.
pub fn draw_sweep<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, spec: &SweepSpec) -> Result<SweepDrawn, String>
where
    DB::ErrorType: 'static,
{
    let pen = Pen::start(area, spec.scale)?;
    let tx = |x: f64| if spec.log_x { x.log10() } else { x };
    fn geometry<DB: DrawingBackend, C: plotters::coord::CoordTranslate>(
        plot: &DrawingArea<DB, C>,
        x: [f64; 2],
        y: [f64; 2],
    ) -> SweepDrawn {
        let (bx, by) = plot.get_base_pixel();
        let (w, h) = plot.dim_in_pixel();
        SweepDrawn { plot: [bx, by, bx + w as i32, by + h as i32], x_range: x, y_range: y }
    }
    let drawn;
    if spec.ys.is_empty() {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (_, _, v) in &spec.data {
            for z in v.iter().filter(|z| z.is_finite()) {
                lo = lo.min(*z);
                hi = hi.max(*z);
            }
        }
        if !lo.is_finite() {
            (lo, hi) = (0.0, 1.0);
        }
        let pad = 0.08 * (hi - lo).max(1e-9);
        let (a, b) = (spec.xs[0], *spec.xs.last().unwrap());
        let (a, b) = (a.min(b), a.max(b));
        let xs = if spec.log_x {
            Scale::log10(a, b * (1.0 + 1e-12))
        } else {
            Scale::linear(a, b + 1e-12 * b.abs().max(1e-300), 8)
        };
        let ys = Scale::linear(lo - pad, hi + pad, 6);
        let (x0, x1, lo, hi) = (xs.lo, xs.hi, ys.lo + pad, ys.hi - pad);
        let x_desc = if spec.log_x { format!("{} (log axis)", spec.x_label) } else { spec.x_label.to_string() };
        let mut chart = frame(area, spec.title, &xs, &ys, (&x_desc, spec.y_label), true, pen)?;
        for (_, color, v) in &spec.data {
            let pts: Vec<(f64, f64)> =
                spec.xs.iter().zip(v).filter(|(_, z)| z.is_finite()).map(|(x, z)| (tx(*x), *z)).collect();
            let c = *color;
            chart
                .draw_series(LineSeries::new(
                    pts.clone(),
                    ShapeStyle { color: c.to_rgba(), filled: false, stroke_width: pen.px(2.0) },
                ))
                .map_err(err)?;
            chart.draw_series(pts.iter().map(|p| Circle::new(*p, pen.px(3.0), c.filled()))).map_err(err)?;
            if let Some(&[ix, ..]) = spec.picked.as_deref() {
                if let (Some(x), Some(z)) = (spec.xs.get(ix), v.get(ix).filter(|z| z.is_finite())) {
                    let ring = ShapeStyle { color: BLACK.to_rgba(), filled: false, stroke_width: pen.px(2.0) };
                    chart.draw_series(std::iter::once(Circle::new((tx(*x), *z), pen.px(7.0), ring))).map_err(err)?;
                }
            }
        }
        // ARC's variants near or past the pressure loop's stability limit.
        let arc = mode_color(Mode::Arc);
        let (mut past, mut near) = (false, false);
        if let Some((_, _, v)) = spec.data.iter().find(|(_, c, _)| *c == arc) {
            for (i, (x, z)) in spec.xs.iter().zip(v).enumerate() {
                let m = spec.margins.get(i).copied().unwrap_or(f64::NAN);
                if !z.is_finite() || m.is_nan() || m >= NEAR_DB {
                    continue;
                }
                let p = (tx(*x), *z);
                if m < 0.0 {
                    past = true;
                    let st = ShapeStyle { color: PAST.to_rgba(), filled: false, stroke_width: pen.px(2.5) };
                    chart.draw_series(std::iter::once(Cross::new(p, pen.px(7.0), st))).map_err(err)?;
                } else {
                    near = true;
                    let st = ShapeStyle { color: NEAR.to_rgba(), filled: false, stroke_width: pen.px(2.0) };
                    chart.draw_series(std::iter::once(Circle::new(p, pen.px(6.0), st))).map_err(err)?;
                }
            }
        }
        let mut keys: Vec<(&str, RGBColor, Key)> =
            spec.data.iter().map(|(l, c, _)| (l.as_str(), *c, Key::Line { dashed: false, width: 1.0 })).collect();
        if near {
            keys.push(("ARC: gain margin under 6 dB", NEAR, Key::Ring));
        }
        if past {
            keys.push(("ARC: past the stability limit", PAST, Key::Cross));
        }
        key_legend(area, &keys, plot_rect(&chart), Corner::MiddleRight, pen.s).map_err(err)?;
        drawn = geometry(chart.plotting_area(), [x0, x1], [lo - pad, hi + pad]);
    } else {
        let (nx, ny) = (spec.xs.len(), spec.ys.len());
        let z = &spec.data[0].2;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in z.iter().filter(|v| v.is_finite()) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        if !lo.is_finite() {
            (lo, hi) = (0.0, 1.0);
        }
        let span = (hi - lo).max(1e-12);
        // The colour scale takes a strip on the right.
        let width = area.dim_in_pixel().0;
        let (main, bar) = area.split_horizontally(width.saturating_sub(pen.px(96.0)));
        let (xr, yr) = (-0.5..nx as f64 - 0.5, -0.5..ny as f64 - 0.5);
        // Ticks at the cells' centres (at most ten an axis), labelled with the axis values.
        let cells = |values: &[f64], r: &std::ops::Range<f64>| {
            let n = values.len();
            let every = n.div_ceil(10).max(1);
            let labels = ticks::spaced_labels(values);
            let at: Vec<usize> = (0..n).step_by(every).collect();
            Scale::at(
                r.start,
                r.end,
                at.iter().map(|i| *i as f64).collect(),
                at.iter().map(|i| labels[*i].clone()).collect(),
            )
        };
        let (xs, ys) = (cells(spec.xs, &xr), cells(spec.ys, &yr));
        let mut chart = frame(&main, spec.title, &xs, &ys, (spec.x_label, spec.y_label), false, pen)?;
        for iy in 0..ny {
            for ix in 0..nx {
                let v = z.get(iy * nx + ix).copied().unwrap_or(f64::NAN);
                let c = if v.is_finite() { heat((v - lo) / span) } else { RGBColor(229, 231, 235) };
                let (x, y) = (ix as f64, iy as f64);
                chart
                    .draw_series(std::iter::once(Rectangle::new([(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)], c.filled())))
                    .map_err(err)?;
            }
        }
        // The heatmap of ARC: cells near the stability limit outlined, past it crossed out.
        if spec.data[0].1 == mode_color(Mode::Arc) {
            for iy in 0..ny {
                for ix in 0..nx {
                    let m = spec.margins.get(iy * nx + ix).copied().unwrap_or(f64::NAN);
                    if m.is_nan() || m >= NEAR_DB {
                        continue;
                    }
                    let (x, y) = (ix as f64, iy as f64);
                    let (c, w) = if m < 0.0 { (PAST, 2.5) } else { (NEAR, 2.0) };
                    let st = ShapeStyle { color: c.to_rgba(), filled: false, stroke_width: pen.px(w) };
                    let r = [(x - 0.38, y - 0.38), (x + 0.38, y + 0.38)];
                    chart.draw_series(std::iter::once(Rectangle::new(r, st))).map_err(err)?;
                    if m < 0.0 {
                        chart
                            .draw_series([
                                PathElement::new(vec![r[0], r[1]], st),
                                PathElement::new(vec![(r[0].0, r[1].1), (r[1].0, r[0].1)], st),
                            ])
                            .map_err(err)?;
                    }
                }
            }
        }
        if let Some(&[ix, iy]) = spec.picked.as_deref() {
            let (x, y) = (ix as f64, iy as f64);
            let edge = ShapeStyle { color: BLACK.to_rgba(), filled: false, stroke_width: pen.px(3.0) };
            chart
                .draw_series(std::iter::once(Rectangle::new([(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)], edge)))
                .map_err(err)?;
        }
        drawn = geometry(chart.plotting_area(), [xr.start, xr.end], [yr.start, yr.end]);
        // The colour scale: the metric's values from low (blue) to high (amber), its name and
        // unit above it, at least five ticks.
        let zs = Scale::linear(lo, lo + span, 7);
        let zs = if zs.ticks.len() < 5 { Scale::linear(lo, lo + span, 11) } else { zs };
        let (lo, span) = (zs.lo, zs.hi - zs.lo);
        let (bw, _) = bar.dim_in_pixel();
        let z_font = ("sans-serif", 11.0 * pen.s)
            .into_font()
            .color(&RGBColor(17, 24, 39))
            .pos(Pos::new(HPos::Center, VPos::Top));
        bar.draw(&Text::new(spec.z_label.to_string(), (bw as i32 / 2, pen.px(14.0) as i32), z_font)).map_err(err)?;
        let mut scale = ChartBuilder::on(&bar)
            .margin_top(pen.px(34.0))
            .margin_bottom(pen.px(40.0))
            .margin_right(pen.px(6.0))
            .y_label_area_size(pen.px(0.6 * 10.0 * zs.widest() as f64 + 12.0))
            .build_cartesian_2d(0.0..1.0, zs.ranged())
            .map_err(|x| format!("{x:?}"))?;
        scale
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_label_formatter(&|v| zs.label_at(*v))
            .label_style(pen.font(10.0))
            .draw()
            .map_err(err)?;
        let steps = 48;
        scale
            .draw_series((0..steps).map(|k| {
                let (a, b) = (lo + span * k as f64 / steps as f64, lo + span * (k + 1) as f64 / steps as f64);
                Rectangle::new([(0.0, a), (1.0, b)], heat((k as f64 + 0.5) / steps as f64).filled())
            }))
            .map_err(err)?;
    }
    area.present().map_err(err)?;
    Ok(drawn)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_keep_their_digits_and_switch_to_exponents_at_the_extremes() {
        assert_eq!(format_number(1.23456, 3), "1.235");
        assert_eq!(format_number(7.94e-8, 3), "7.94e-8");
        assert_eq!(format_number(123456.0, 1), "1.23e5");
        assert_eq!(format_number(-0.0042, 2), "-0.00");
        assert_eq!(format_number(-0.00042, 2), "-4.20e-4");
        assert_eq!(format_number(0.0, 2), "0.00");
        assert_eq!(format_number(f64::NAN, 2), "–");
        assert_eq!(format_number(f64::INFINITY, 2), "–");
    }

    #[test]
    fn minmax_keeps_every_extreme_and_time_order() {
        let t: Vec<f64> = (0..10_000).map(|i| i as f64 * 1e-3).collect();
        let mut y: Vec<f64> = t.iter().map(|t| (7.0 * t).sin()).collect();
        y[1234] = 5.0; // a one-sample spike
        y[8765] = -4.0;
        let d = minmax(&t, &y, 0.0, 10.0, 300);
        assert!(d.len() <= 600);
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));
        let max = d.iter().fold(f64::NEG_INFINITY, |m, p| m.max(p.1));
        let min = d.iter().fold(f64::INFINITY, |m, p| m.min(p.1));
        assert_eq!(max, 5.0);
        assert_eq!(min, -4.0);
        // Short series pass through untouched.
        assert_eq!(minmax(&t[..100], &y[..100], 0.0, 0.1, 300).len(), 100);
    }

    /// Distance from q to the segment a–b.
    fn to_segment(q: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
        let (vx, vy) = (b.0 - a.0, b.1 - a.1);
        let len2 = vx * vx + vy * vy;
        let u = if len2 > 0.0 { (((q.0 - a.0) * vx + (q.1 - a.1) * vy) / len2).clamp(0.0, 1.0) } else { 0.0 };
        (q.0 - a.0 - u * vx).hypot(q.1 - a.1 - u * vy)
    }

    #[test]
    fn the_simplified_line_stays_within_its_tolerance_and_drops_the_quiet_stretches() {
        // A flat start, a decaying 8-Hz ring with a spike, as a 600-px chart decimates it.
        let t: Vec<f64> = (0..2500).map(|i| i as f64 * 4e-3).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| if t < 2.0 { 0.0 } else { (-(t - 2.0) / 1.5).exp() * (50.0 * (t - 2.0)).sin() })
            .collect();
        let mut y = y;
        y[1500] = 3.0;
        let pts = minmax(&t, &y, 0.0, 10.0, 600);
        let px: Vec<(f64, f64)> = pts.iter().map(|&(t, y)| (t * 60.0, y * 100.0)).collect();
        for tol in [0.25, 1.0] {
            let keep = simplify(&px, tol);
            assert_eq!((keep[0], *keep.last().unwrap()), (0, px.len() - 1));
            assert!(keep.windows(2).all(|w| w[0] < w[1]));
            for w in keep.windows(2) {
                for q in &px[w[0] + 1..w[1]] {
                    let d = to_segment(*q, px[w[0]], px[w[1]]);
                    assert!(d <= tol + 1e-9, "a point {d} px off its segment (tolerance {tol})");
                }
            }
            // The spike survives; the flat 2 s are one segment; the whole far fewer points.
            assert!(keep.iter().any(|&i| pts[i].1 == 3.0));
            assert!(keep.iter().filter(|&&i| pts[i].0 < 1.99).count() <= 1, "{tol}");
            assert!(keep.len() < px.len() * 3 / 4, "{} of {}", keep.len(), px.len());
        }
        // A rough line (a deterministic random walk with jumps), every point checked.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut walk = Vec::new();
        let mut yv = 0.0;
        for k in 0..5000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            yv += if k % 97 == 0 { 40.0 * u } else { 0.6 * u };
            walk.push((k as f64 * 0.13 * (k % 3) as f64 / 2.0 + k as f64 * 0.1, yv));
        }
        let keep = simplify(&walk, 0.25);
        for w in keep.windows(2) {
            for q in &walk[w[0] + 1..w[1]] {
                assert!(to_segment(*q, walk[w[0]], walk[w[1]]) <= 0.25 + 1e-9);
            }
        }
        // Nothing to simplify: two points, or no tolerance.
        assert_eq!(simplify(&px[..2], 0.25), [0, 1]);
        assert_eq!(simplify(&px[..50], 0.0).len(), 50);
    }
}

/// A tuning's Pareto front to draw (JSON from the page): the front's points in two
/// objectives, the reference (the set's own gains) and the picked point.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrontChart {
    pub title: String,
    /// The objectives' labels, with their units.
    pub x_label: String,
    pub y_label: String,
    /// Each front point's (objective 1, objective 2).
    pub points: Vec<[f64; 2]>,
    /// The reference point, when known.
    #[serde(default)]
    pub reference: Option<[f64; 2]>,
    /// The front point to mark.
    #[serde(default)]
    pub picked: Option<usize>,
}

impl FrontChart {
    /// Parse and check a front chart; the error names the field and the rule.
    pub fn from_json(text: &str) -> Result<FrontChart, String> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let c: FrontChart = serde_path_to_error::deserialize(de).map_err(|e| format!("{}: {}", e.path(), e.inner()))?;
        if let Some(i) = c.points.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return Err(format!("points[{i}]: must be two finite numbers"));
        }
        if c.picked.is_some_and(|k| k >= c.points.len()) {
            return Err(format!(
                "picked: {} is not a point index (there are {})",
                c.picked.unwrap_or(0),
                c.points.len()
            ));
        }
        Ok(c)
    }
}

/// Draw a Pareto front: its points joined in order of the first objective, the reference as
/// a cross, the picked point ringed; an empty front gets a note. Returns where the plot sits
/// (for mapping a click to the nearest point).
pub fn draw_front<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    c: &FrontChart,
    scale: f64,
) -> Result<SweepDrawn, String>
where
    DB::ErrorType: 'static,
{
    let pen = Pen::start(area, scale)?;
    let all: Vec<[f64; 2]> = c.points.iter().copied().chain(c.reference).collect();
    let range = |k: usize| {
        let (lo, hi) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p[k]), b.max(p[k])));
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let pad = 0.08 * (hi - lo).max(1e-6 * lo.abs().max(1.0));
        (lo - pad, hi + pad)
    };
    let ((x0, x1), (y0, y1)) = (range(0), range(1));
    let (xs, ys) = (Scale::linear(x0, x1, 8), Scale::linear(y0, y1, 6));
    let (x0, x1, y0, y1) = (xs.lo, xs.hi, ys.lo, ys.hi);
    let mut chart = frame(area, &c.title, &xs, &ys, (c.x_label.as_str(), c.y_label.as_str()), true, pen)?;
    let arc = mode_color(Mode::Arc);
    let pts: Vec<(f64, f64)> = c.points.iter().map(|p| (p[0], p[1])).collect();
    chart
        .draw_series(LineSeries::new(
            pts.clone(),
            ShapeStyle { color: arc.mix(0.5), filled: false, stroke_width: pen.px(1.5) },
        ))
        .map_err(err)?;
    let mut keys: Vec<(&str, RGBColor, Key)> = vec![("Pareto front (click a point to load its gains)", arc, Key::Dot)];
    chart.draw_series(pts.iter().map(|p| Circle::new(*p, pen.px(4.0), arc.filled()))).map_err(err)?;
    if let Some(r) = c.reference {
        let ink = RGBColor(17, 24, 39);
        chart
            .draw_series(std::iter::once(Cross::new(
                (r[0], r[1]),
                pen.px(6.0),
                ShapeStyle { color: ink.to_rgba(), filled: false, stroke_width: pen.px(2.0) },
            )))
            .map_err(err)?;
        keys.push(("reference: the gains the tuning started from", ink, Key::Cross));
    }
    if let Some(k) = c.picked {
        let ring = ShapeStyle { color: BLACK.to_rgba(), filled: false, stroke_width: pen.px(2.0) };
        chart.draw_series(std::iter::once(Circle::new(pts[k], pen.px(8.0), ring))).map_err(err)?;
    }
    if c.points.is_empty() {
        let (l, t) = chart.plotting_area().get_base_pixel();
        let (w, h) = chart.plotting_area().dim_in_pixel();
        area.draw(&Text::new(
            "no feasible point yet",
            (l + w as i32 / 2, t + h as i32 / 2),
            TextStyle::from(pen.font(13.0)).color(&RGBColor(107, 114, 128)).pos(Pos::new(HPos::Center, VPos::Center)),
        ))
        .map_err(err)?;
    }
    key_legend(area, &keys, plot_rect(&chart), Corner::MiddleRight, pen.s).map_err(err)?;
    let (bx, by) = chart.plotting_area().get_base_pixel();
    let (w, h) = chart.plotting_area().dim_in_pixel();
    Ok(SweepDrawn { plot: [bx, by, bx + w as i32, by + h as i32], x_range: [x0, x1], y_range: [y0, y1] })
}
