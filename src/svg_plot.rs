//! A tiny, dependency-free SVG chart writer for the `poise` CLI.
//!
//! Why not `plotters`? Its bitmap backends rasterise text themselves and so
//! need system fonts (and `fontconfig`) at build and run time, which CI boxes
//! and robot computers often lack. SVG `<text>` elements defer font choice to
//! whoever views the file, so this module needs nothing beyond `std`.
//!
//! The model is deliberately small: a [`Figure`] is a vertical stack of
//! independent [`Panel`]s; each panel has its own axes (linear x, linear or
//! log10 y), any number of [`Series`] polylines and [`HLine`] reference lines.
//!
//! Robustness rules (the CLI plots solver diagnostics, which may contain
//! NaNs, zeros on log axes, or nothing at all):
//! * non-finite points, and points with `y <= 0` on a log axis, are skipped
//!   and *break* the polyline, so a gap is visible instead of a fake segment;
//! * empty or fully skipped data fall back to a default range, constant data
//!   get a widened range, so a valid SVG is always produced;
//! * all text is XML-escaped and the output is well-formed XML.
//!
//! ```ignore
//! let fig = Figure::new("solver")
//!     .with_panel(
//!         Panel::new("KKT residual", "iteration", "residual")
//!             .log_y(true)
//!             .with_series(Series::new("primal", vec![(0.0, 1.0), (1.0, 1e-3)]))
//!             .with_hline(HLine::new(1e-6, "tolerance")),
//!     );
//! fig.write(std::path::Path::new("out.svg"))?;
//! ```

// This is a small general-purpose API compiled into the binary as a private
// module; the CLI need not use every builder, and that is not dead code
// worth a warning.
#![allow(dead_code)]

use std::fmt::{self, Write as _};
use std::path::Path;

/// The matplotlib "tab10" palette: ten colours chosen to be mutually
/// distinguishable (also reasonably so for common colour-vision deficiencies).
/// Series cycle through it in order.
pub const PALETTE: [&str; 10] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
];

/// Approximate advance width of one character at [`FONT_SIZE`] in a generic
/// sans-serif font. We cannot measure text (no fonts!), so layout reserves
/// space from this estimate; it errs on the wide side.
const CHAR_W: f64 = 7.0;
/// Base font size in px for tick labels, axis labels and the legend.
const FONT_SIZE: f64 = 12.0;
/// Height of one legend row in px.
const LEGEND_ROW: f64 = 16.0;
/// Labels longer than this are truncated in the legend so that one long name
/// cannot squeeze the plot area to nothing. Narrow figures truncate further,
/// see [`LEGEND_MAX_FRACTION`].
const LEGEND_MAX_CHARS: usize = 30;
/// The legend takes at most about this fraction of the figure width.
const LEGEND_MAX_FRACTION: f64 = 0.3;
/// Legend width in px besides the label text: swatch, gaps and padding.
const LEGEND_PAD: f64 = 44.0;
/// Smallest figure dimensions we lay out; anything smaller would give
/// negative plot areas.
const MIN_WIDTH: u32 = 240;
const MIN_PANEL_HEIGHT: u32 = 140;

/// How a series is stroked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LineStyle {
    /// Continuous line.
    #[default]
    Solid,
    /// Long dashes.
    Dashed,
    /// Round dots.
    Dotted,
    /// No line, a small circle at every point (for sparse or unordered data).
    Markers,
}

impl LineStyle {
    /// The SVG `stroke-dasharray` for this style, if any.
    fn dasharray(self) -> Option<&'static str> {
        match self {
            LineStyle::Solid | LineStyle::Markers => None,
            LineStyle::Dashed => Some("7 4"),
            // A zero-length dash with round caps renders as a dot.
            LineStyle::Dotted => Some("0 4"),
        }
    }
}

/// One data series: a labelled sequence of `(x, y)` points drawn in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points in drawing order; non-finite points break the line.
    pub points: Vec<(f64, f64)>,
    /// Stroke style.
    pub style: LineStyle,
}

impl Series {
    /// A solid series.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            style: LineStyle::Solid,
        }
    }

    /// Builder: set the line style.
    pub fn styled(mut self, style: LineStyle) -> Self {
        self.style = style;
        self
    }
}

/// A horizontal reference line across the whole plot (e.g. a tolerance or
/// `1/eps`), drawn dashed in dark grey and labelled at its right end. Its `y`
/// is included in the y range so the reference is always visible.
#[derive(Clone, Debug, PartialEq)]
pub struct HLine {
    /// Height in data coordinates.
    pub y: f64,
    /// Text drawn just above the line; may be empty.
    pub label: String,
}

impl HLine {
    /// A reference line at `y`.
    pub fn new(y: f64, label: impl Into<String>) -> Self {
        Self { y, label: label.into() }
    }
}

/// One set of axes with its own ranges; panels in a figure share nothing.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Title above the plot area.
    pub title: String,
    /// Text below the x axis.
    pub x_label: String,
    /// Text (rotated) left of the y axis.
    pub y_label: String,
    /// Log10 y axis; points with `y <= 0` are then skipped.
    pub log_y: bool,
    /// Data series, coloured from [`PALETTE`] in order.
    pub series: Vec<Series>,
    /// Horizontal reference lines.
    pub hlines: Vec<HLine>,
}

impl Panel {
    /// An empty panel with linear axes.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_y: false,
            series: Vec::new(),
            hlines: Vec::new(),
        }
    }

    /// Builder: choose a log10 (`true`) or linear y axis.
    pub fn log_y(mut self, log_y: bool) -> Self {
        self.log_y = log_y;
        self
    }

    /// Builder: append a series.
    pub fn with_series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    /// Builder: append a horizontal reference line.
    pub fn with_hline(mut self, hline: HLine) -> Self {
        self.hlines.push(hline);
        self
    }
}

/// A titled stack of panels, rendered to one SVG document.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Title on top of the figure; may be empty.
    pub title: String,
    /// Width in px (at least 240 is used).
    pub width: u32,
    /// Height of each panel in px (at least 140 is used).
    pub panel_height: u32,
    /// Panels, top to bottom.
    pub panels: Vec<Panel>,
}

impl Figure {
    /// An empty figure, 900 px wide with 420 px per panel.
    pub fn new(title: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            width: 900,
            panel_height: 420,
            panels: Vec::new(),
        }
    }

    /// Builder: override the default size.
    pub fn with_size(mut self, width: u32, panel_height: u32) -> Self {
        self.width = width;
        self.panel_height = panel_height;
        self
    }

    /// Builder: append a panel below the existing ones.
    pub fn with_panel(mut self, panel: Panel) -> Self {
        self.panels.push(panel);
        self
    }

    /// Render the whole figure as a standalone SVG document.
    pub fn to_svg(&self) -> String {
        let mut out = String::new();
        // Writing into a `String` cannot fail, so the `fmt::Result` carries
        // no information here.
        let _ = self.render(&mut out);
        out
    }

    /// Render and write to `path` (overwriting it).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        std::fs::write(path, self.to_svg())
    }

    fn render(&self, out: &mut String) -> fmt::Result {
        let width = f64::from(self.width.max(MIN_WIDTH));
        let panel_h = f64::from(self.panel_height.max(MIN_PANEL_HEIGHT));
        let title_h = if self.title.is_empty() { 8.0 } else { 36.0 };
        let height = title_h + panel_h * self.panels.len() as f64 + 8.0;

        writeln!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="{FONT_SIZE}">"#,
            w = width,
            h = height,
        )?;
        writeln!(
            out,
            r##"<rect x="0" y="0" width="{width}" height="{height}" fill="#ffffff"/>"##
        )?;
        if !self.title.is_empty() {
            writeln!(
                out,
                r#"<text x="{:.1}" y="24" text-anchor="middle" font-size="17" font-weight="bold">{}</text>"#,
                width / 2.0,
                escape(&self.title)
            )?;
        }
        for (i, panel) in self.panels.iter().enumerate() {
            let frame = Rect {
                left: 0.0,
                top: title_h + panel_h * i as f64,
                right: width,
                bottom: title_h + panel_h * (i as f64 + 1.0),
            };
            render_panel(out, panel, i, frame)?;
        }
        out.push_str("</svg>\n");
        Ok(())
    }
}

/// An axis-aligned pixel rectangle.
#[derive(Clone, Copy, Debug)]
struct Rect {
    left: f64,
    top: f64,
    right: f64,
    bottom: f64,
}

impl Rect {
    fn width(&self) -> f64 {
        self.right - self.left
    }
    fn height(&self) -> f64 {
        self.bottom - self.top
    }
}

/// An axis in *transformed* coordinates (log10 of the data on log axes), so
/// that mapping to pixels is the same affine map for both kinds.
#[derive(Clone, Debug, PartialEq)]
struct Axis {
    lo: f64,
    hi: f64,
    /// Labelled ticks with gridlines: (position, label).
    major: Vec<(f64, String)>,
    /// Unlabelled, lighter gridlines (intermediate decades or 2..9 × 10^k).
    minor: Vec<f64>,
}

impl Axis {
    /// Fraction 0..=1 of the way from `lo` to `hi`. Halving first keeps
    /// `hi - lo` finite even for ranges spanning most of `f64`.
    fn frac(&self, t: f64) -> f64 {
        let span = self.hi * 0.5 - self.lo * 0.5;
        if span > 0.0 {
            (t * 0.5 - self.lo * 0.5) / span
        } else {
            0.5
        }
    }
}

/// Map a data value into axis coordinates, or `None` if it cannot be drawn
/// (non-finite, or not positive on a log axis).
fn transform(v: f64, log: bool) -> Option<f64> {
    if !v.is_finite() {
        None
    } else if log {
        (v > 0.0).then(|| v.log10())
    } else {
        Some(v)
    }
}

/// Split `points` into maximal runs of drawable points, in axis coordinates.
/// A skipped point ends the current run, so the polyline has a gap there
/// rather than a segment bridging over missing data.
fn segments(points: &[(f64, f64)], log_y: bool) -> Vec<Vec<(f64, f64)>> {
    let mut segs = Vec::new();
    let mut cur = Vec::new();
    for &(x, y) in points {
        match (transform(x, false), transform(y, log_y)) {
            (Some(x), Some(y)) => cur.push((x, y)),
            _ => {
                if !cur.is_empty() {
                    segs.push(std::mem::take(&mut cur));
                }
            }
        }
    }
    if !cur.is_empty() {
        segs.push(cur);
    }
    segs
}

/// Pick a "nice" step (1, 2 or 5 × 10^k) not smaller than `raw`.
/// Returns the step and its decimal exponent `k` (used to choose how many
/// decimals the tick labels need, which avoids printing float noise such as
/// `0.30000000000000004`).
fn nice_step(raw: f64) -> (f64, i32) {
    if !(raw.is_finite() && raw > 0.0) {
        return (1.0, 0);
    }
    let mut exp = raw.log10().floor() as i32;
    let mag = 10f64.powi(exp);
    let norm = raw / mag;
    let mantissa = if norm <= 1.0 + 1e-9 {
        1.0
    } else if norm <= 2.0 + 1e-9 {
        2.0
    } else if norm <= 5.0 + 1e-9 {
        5.0
    } else {
        exp += 1;
        1.0
    };
    let step = mantissa * 10f64.powi(exp);
    if step.is_finite() {
        (step, exp)
    } else {
        (raw, exp)
    }
}

/// Widen an empty or (numerically) zero-width range so ticks and the pixel
/// map have something to work with. Constant data end up mid-axis.
fn widen_degenerate(min: f64, max: f64) -> (f64, f64) {
    let scale = min.abs().max(max.abs());
    if max - min > scale * 1e-9 {
        return (min, max);
    }
    let mid = min * 0.5 + max * 0.5;
    let half = if mid == 0.0 { 1.0 } else { mid.abs() * 0.1 };
    (mid - half, mid + half)
}

/// A linear axis covering `[min, max]` with about `target` 1-2-5 ticks. The
/// range is extended outward to whole steps so the frame starts and ends on
/// a labelled tick.
fn linear_axis(min: f64, max: f64, target: usize) -> Axis {
    let (min, max) = widen_degenerate(min, max);
    let target = target.max(1) as f64;
    // Halves again: `max - min` may overflow for extreme data.
    let raw = ((max * 0.5 - min * 0.5) / target * 2.0).min(f64::MAX);
    let (step, exp) = nice_step(raw);
    let lo_i = (min / step).floor();
    let hi_i = (max / step).ceil();
    let count = hi_i - lo_i;
    if !(count.is_finite() && (1.0..=1000.0).contains(&count)) {
        // Cannot happen for finite inputs, but never loop on garbage.
        return Axis {
            lo: min,
            hi: max,
            major: vec![(min, format_sci(min, 17)), (max, format_sci(max, 17))],
            minor: Vec::new(),
        };
    }
    let lo = (lo_i * step).max(-f64::MAX);
    let hi = (hi_i * step).min(f64::MAX);
    let ticks: Vec<f64> = (0..=count as i64)
        .map(|i| ((lo_i + i as f64) * step).clamp(-f64::MAX, f64::MAX))
        .collect();
    // Plain decimals read best, but beyond about six digits or below 1e-4
    // they get long; switch every label of the axis to scientific notation
    // then, so labels stay comparable.
    let sci = lo.abs().max(hi.abs()) >= 1e6 || exp <= -5;
    let major = ticks
        .iter()
        .map(|&v| {
            let label = if sci {
                let digits = if v == 0.0 {
                    1
                } else {
                    (v.abs().log10().floor() as i32 - exp + 1).clamp(1, 17) as usize
                };
                format_sci(v, digits)
            } else {
                format_fixed(v, (-exp).max(0) as usize)
            };
            (v, label)
        })
        .collect();
    Axis {
        lo,
        hi,
        major,
        minor: Vec::new(),
    }
}

/// A log10 axis covering `[min_exp, max_exp]` (already in log10 units), with
/// decade ticks labelled `1e<k>`. Wide ranges label every 2nd/5th/10th/...
/// decade so at most `target + 1` labels appear; unlabelled decades and,
/// on narrow ranges, the 2..9 sub-decade values get light gridlines.
///
/// Unlike [`linear_axis`] the frame is kept tight to whole decades instead
/// of being extended to a labelled tick: with thinned labels that extension
/// could waste several decades (e.g. 1e16 would be stretched to 1e20).
fn log_axis(min_exp: f64, max_exp: f64, target: usize) -> Axis {
    let mut lo = min_exp.floor();
    let mut hi = max_exp.ceil();
    if hi <= lo {
        lo -= 1.0;
        hi += 1.0;
    }
    let (mut lo, mut hi) = (lo as i64, hi as i64);
    let decades = (hi - lo) as f64;
    // Dividing by `target + 1` lets the label count reach `target + 1`, which
    // avoids jumping straight to a sparse step of 5 decades on mid ranges.
    let step = nice_step(decades / (target + 1) as f64).0.round().max(1.0) as i64;
    let labelled = |lo: i64, hi: i64| (lo..=hi).filter(|k| k % step == 0).count();
    if labelled(lo, hi) < 2 {
        // Too few labels to read the scale: fall back to a frame that starts
        // and ends on a labelled decade.
        lo = lo.div_euclid(step) * step;
        hi = -((-hi).div_euclid(step)) * step;
    }
    let major = (lo..=hi)
        .filter(|k| k % step == 0)
        .map(|k| (k as f64, format!("1e{k}")))
        .collect();
    let mut minor = Vec::new();
    if step > 1 {
        if hi - lo <= 200 {
            minor.extend((lo..=hi).filter(|k| k % step != 0).map(|k| k as f64));
        }
    } else if hi - lo <= 6 {
        for k in lo..hi {
            minor.extend((2..=9).map(|m| k as f64 + f64::from(m).log10()));
        }
    }
    Axis {
        lo: lo as f64,
        hi: hi as f64,
        major,
        minor,
    }
}

/// Fixed-point label; never prints `-0`.
fn format_fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        format!("{:.decimals$}", 0.0)
    } else {
        s
    }
}

/// Scientific label with at most `digits` significant digits and trailing
/// zeros removed (`2.5e6`, not `2.500e6`).
fn format_sci(v: f64, digits: usize) -> String {
    if v == 0.0 {
        return "0".to_owned();
    }
    let s = format!("{:.*e}", digits.saturating_sub(1), v);
    match s.split_once('e') {
        Some((mant, exp)) if mant.contains('.') => {
            format!("{}e{exp}", mant.trim_end_matches('0').trim_end_matches('.'))
        }
        _ => s,
    }
}

/// Escape text for use in XML character data and double-quoted attributes.
/// Characters that XML 1.0 forbids outright (most C0 controls) are dropped,
/// since no escape can make them well-formed.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' | '\r' => out.push(c),
            c if (c as u32) < 0x20 || c == '\u{FFFE}' || c == '\u{FFFF}' => {}
            c => out.push(c),
        }
    }
    out
}

/// Shorten `s` to at most `max` characters, marking the cut with an ellipsis.
fn truncate(s: &str, max: usize) -> String {
    if s.chars().count() <= max {
        s.to_owned()
    } else {
        let mut t: String = s.chars().take(max.saturating_sub(1)).collect();
        t.push('…');
        t
    }
}

/// Estimated rendered width of `s` in px at the base font size.
fn text_width(s: &str) -> f64 {
    s.chars().count() as f64 * CHAR_W
}

/// Everything needed to draw one panel, derived from the data before any
/// output, because the margins depend on tick-label and legend sizes.
struct PanelLayout {
    segs: Vec<Vec<Vec<(f64, f64)>>>,
    hlines: Vec<(f64, String)>,
    legend: Vec<String>,
    legend_w: f64,
    y_axis: Axis,
}

impl PanelLayout {
    fn new(panel: &Panel, width: f64, plot_h_guess: f64) -> Self {
        let segs: Vec<_> = panel.series.iter().map(|s| segments(&s.points, panel.log_y)).collect();
        let hlines: Vec<(f64, String)> = panel
            .hlines
            .iter()
            .filter_map(|h| transform(h.y, panel.log_y).map(|y| (y, h.label.clone())))
            .collect();
        let (mut ymin, mut ymax) = (f64::INFINITY, f64::NEG_INFINITY);
        for &(_, y) in segs.iter().flatten().flatten() {
            ymin = ymin.min(y);
            ymax = ymax.max(y);
        }
        for &(y, _) in &hlines {
            ymin = ymin.min(y);
            ymax = ymax.max(y);
        }
        if ymin > ymax {
            // No drawable data: 0..1 linear, 1e0..1e1 log.
            (ymin, ymax) = (0.0, 1.0);
        }
        let y_target = ((plot_h_guess / 45.0) as usize).clamp(2, 10);
        let y_axis = if panel.log_y {
            log_axis(ymin, ymax, y_target)
        } else {
            linear_axis(ymin, ymax, y_target)
        };
        let max_chars = (((width * LEGEND_MAX_FRACTION - LEGEND_PAD) / CHAR_W) as usize).clamp(8, LEGEND_MAX_CHARS);
        let legend: Vec<String> = panel
            .series
            .iter()
            .zip(&segs)
            .map(|(s, seg)| {
                let label = truncate(&s.label, max_chars);
                if seg.is_empty() {
                    format!("{label} (no data)")
                } else {
                    label
                }
            })
            .collect();
        let legend_w = legend.iter().map(|l| text_width(l)).fold(0.0, f64::max) + LEGEND_PAD;
        Self {
            segs,
            hlines,
            legend,
            legend_w,
            y_axis,
        }
    }
}

/// Draw one panel into `frame` (the full panel area including margins).
fn render_panel(out: &mut String, panel: &Panel, index: usize, frame: Rect) -> fmt::Result {
    const TITLE_H: f64 = 30.0;
    const BOTTOM_H: f64 = 48.0;
    let plot_h_guess = frame.height() - TITLE_H - BOTTOM_H;
    let layout = PanelLayout::new(panel, frame.width(), plot_h_guess);
    let y_axis = &layout.y_axis;

    let y_label_w = y_axis.major.iter().map(|(_, l)| text_width(l)).fold(0.0, f64::max);
    let left = (if panel.y_label.is_empty() { 8.0 } else { 26.0 }) + y_label_w + 12.0;
    // Legend sits outside, right of the plot: with many series an inside
    // legend would hide exactly the data one is trying to read.
    let right = if layout.legend.is_empty() {
        24.0
    } else {
        layout.legend_w + 24.0
    };
    let mut plot = Rect {
        left: frame.left + left.max(48.0),
        top: frame.top + TITLE_H,
        right: frame.right - right,
        bottom: frame.bottom - BOTTOM_H,
    };
    if plot.width() < 60.0 {
        plot.right = plot.left + 60.0;
    }

    let (mut xmin, mut xmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for &(x, _) in layout.segs.iter().flatten().flatten() {
        xmin = xmin.min(x);
        xmax = xmax.max(x);
    }
    if xmin > xmax {
        (xmin, xmax) = (0.0, 1.0);
    }
    let x_target = ((plot.width() / 90.0) as usize).clamp(2, 12);
    let x_axis = linear_axis(xmin, xmax, x_target);

    let px = |t: f64| plot.left + x_axis.frac(t) * plot.width();
    let py = |t: f64| plot.bottom - y_axis.frac(t) * plot.height();

    writeln!(out, "<g>")?;
    let clip_id = format!("plot-clip-{index}");
    writeln!(
        out,
        r#"<defs><clipPath id="{clip_id}"><rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}"/></clipPath></defs>"#,
        plot.left,
        plot.top,
        plot.width(),
        plot.height()
    )?;

    // Gridlines first so data are drawn over them.
    for &t in &y_axis.minor {
        let y = py(t);
        writeln!(
            out,
            r##"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#ececec" stroke-width="1"/>"##,
            plot.left, plot.right
        )?;
    }
    for (t, label) in &y_axis.major {
        let y = py(*t);
        writeln!(
            out,
            r##"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#d0d0d0" stroke-width="1"/>"##,
            plot.left, plot.right
        )?;
        writeln!(
            out,
            r##"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#333333" stroke-width="1"/>"##,
            plot.left - 5.0,
            plot.left
        )?;
        writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
            plot.left - 8.0,
            y + FONT_SIZE * 0.35,
            escape(label)
        )?;
    }
    for (t, label) in &x_axis.major {
        let x = px(*t);
        writeln!(
            out,
            r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#d0d0d0" stroke-width="1"/>"##,
            plot.top, plot.bottom
        )?;
        writeln!(
            out,
            r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#333333" stroke-width="1"/>"##,
            plot.bottom,
            plot.bottom + 5.0
        )?;
        writeln!(
            out,
            r#"<text x="{x:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            plot.bottom + 8.0 + FONT_SIZE,
            escape(label)
        )?;
    }

    writeln!(out, r#"<g clip-path="url(#{clip_id})">"#)?;
    for (y, _) in &layout.hlines {
        let y = py(*y);
        writeln!(
            out,
            r##"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#444444" stroke-width="1.3" stroke-dasharray="6 4"/>"##,
            plot.left, plot.right
        )?;
    }
    for (i, (series, segs)) in panel.series.iter().zip(&layout.segs).enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        for seg in segs {
            // A lone point, or a run of identical points, has no extent as a
            // polyline and would be invisible: draw circles instead (as for
            // the marker style), one per distinct point.
            let degenerate = seg.first().is_some_and(|first| seg.iter().all(|p| p == first));
            if series.style == LineStyle::Markers || degenerate {
                let dots = if degenerate { &seg[..1] } else { &seg[..] };
                for &(x, y) in dots {
                    writeln!(
                        out,
                        r#"<circle cx="{:.1}" cy="{:.1}" r="2.5" fill="{color}"/>"#,
                        px(x),
                        py(y)
                    )?;
                }
                continue;
            }
            write!(
                out,
                r#"<polyline fill="none" stroke="{color}" stroke-width="1.6" stroke-linejoin="round" stroke-linecap="round""#
            )?;
            if let Some(d) = series.style.dasharray() {
                write!(out, r#" stroke-dasharray="{d}""#)?;
            }
            out.push_str(r#" points=""#);
            for (k, &(x, y)) in seg.iter().enumerate() {
                if k > 0 {
                    out.push(' ');
                }
                write!(out, "{:.1},{:.1}", px(x), py(y))?;
            }
            out.push_str("\"/>\n");
        }
    }
    writeln!(out, "</g>")?;

    // Reference-line labels go above everything inside the plot, on a
    // white halo so they stay legible over data. Normally just above the
    // line; below it when the line is too close to the top of the frame.
    for (y, label) in &layout.hlines {
        if label.is_empty() {
            continue;
        }
        let line_y = py(*y);
        let text_y = if line_y - 15.0 >= plot.top {
            line_y - 4.0
        } else {
            line_y + 13.0
        };
        writeln!(
            out,
            r##"<text x="{:.1}" y="{:.1}" text-anchor="end" font-size="11" fill="#333333" stroke="#ffffff" stroke-width="3" stroke-linejoin="round" paint-order="stroke">{}</text>"##,
            plot.right - 4.0,
            text_y,
            escape(label)
        )?;
    }

    writeln!(
        out,
        r##"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#333333" stroke-width="1"/>"##,
        plot.left,
        plot.top,
        plot.width(),
        plot.height()
    )?;

    if !panel.title.is_empty() {
        writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle" font-size="14" font-weight="bold">{}</text>"#,
            (plot.left + plot.right) / 2.0,
            frame.top + 20.0,
            escape(&panel.title)
        )?;
    }
    if !panel.x_label.is_empty() {
        writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            (plot.left + plot.right) / 2.0,
            plot.bottom + 38.0,
            escape(&panel.x_label)
        )?;
    }
    if !panel.y_label.is_empty() {
        let (x, y) = (frame.left + 16.0, (plot.top + plot.bottom) / 2.0);
        writeln!(
            out,
            r#"<text x="{x:.1}" y="{y:.1}" text-anchor="middle" transform="rotate(-90 {x:.1} {y:.1})">{}</text>"#,
            escape(&panel.y_label)
        )?;
    }

    render_legend(out, panel, &layout, plot)?;
    writeln!(out, "</g>")
}

/// Legend to the right of the plot, one row per series; rows that do not fit
/// the plot height are summarised as "+N more" rather than overflowing into
/// the next panel.
fn render_legend(out: &mut String, panel: &Panel, layout: &PanelLayout, plot: Rect) -> fmt::Result {
    if layout.legend.is_empty() {
        return Ok(());
    }
    let fit = (((plot.height() - 8.0) / LEGEND_ROW).floor() as usize).max(1);
    let (shown, more) = if layout.legend.len() <= fit {
        (layout.legend.len(), 0)
    } else {
        (fit - 1, layout.legend.len() - (fit - 1))
    };
    let rows = shown + usize::from(more > 0);
    let x0 = plot.right + 12.0;
    let y0 = plot.top;
    writeln!(
        out,
        r##"<rect x="{x0:.1}" y="{y0:.1}" width="{:.1}" height="{:.1}" fill="#ffffff" stroke="#bbbbbb" stroke-width="1"/>"##,
        layout.legend_w,
        rows as f64 * LEGEND_ROW + 8.0
    )?;
    for (i, (series, label)) in panel.series.iter().zip(&layout.legend).take(shown).enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let cy = y0 + 4.0 + LEGEND_ROW * (i as f64 + 0.5);
        if series.style == LineStyle::Markers {
            writeln!(
                out,
                r#"<circle cx="{:.1}" cy="{cy:.1}" r="3" fill="{color}"/>"#,
                x0 + 20.0
            )?;
        } else {
            write!(
                out,
                r#"<line x1="{:.1}" y1="{cy:.1}" x2="{:.1}" y2="{cy:.1}" stroke="{color}" stroke-width="2" stroke-linecap="round""#,
                x0 + 8.0,
                x0 + 32.0
            )?;
            if let Some(d) = series.style.dasharray() {
                write!(out, r#" stroke-dasharray="{d}""#)?;
            }
            out.push_str("/>\n");
        }
        writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}">{}</text>"#,
            x0 + 38.0,
            cy + FONT_SIZE * 0.35,
            escape(label)
        )?;
    }
    if more > 0 {
        let cy = y0 + 4.0 + LEGEND_ROW * (shown as f64 + 0.5);
        writeln!(
            out,
            r##"<text x="{:.1}" y="{:.1}" fill="#555555">+{more} more</text>"##,
            x0 + 38.0,
            cy + FONT_SIZE * 0.35
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Minimal XML well-formedness check: tags balance and nest, attribute
    /// values are quoted, and character data / attributes contain no raw `<`
    /// and only known entities. Returns the names of all opened elements.
    fn check_xml(doc: &str) -> Result<Vec<String>, String> {
        fn check_entities(s: &str) -> Result<(), String> {
            let mut rest = s;
            while let Some(i) = rest.find('&') {
                let tail = &rest[i..];
                let ok = ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;"]
                    .iter()
                    .any(|e| tail.starts_with(e));
                if !ok {
                    return Err(format!("bad entity near {:?}", &tail[..tail.len().min(12)]));
                }
                rest = &tail[1..];
            }
            Ok(())
        }
        let mut stack: Vec<String> = Vec::new();
        let mut seen = Vec::new();
        let mut rest = doc;
        let mut root_closed = false;
        while !rest.is_empty() {
            let Some(lt) = rest.find('<') else {
                if !rest.trim().is_empty() {
                    return Err("text after root".into());
                }
                break;
            };
            let text = &rest[..lt];
            if stack.is_empty() && !text.trim().is_empty() {
                return Err(format!("text outside root: {text:?}"));
            }
            check_entities(text)?;
            rest = &rest[lt + 1..];
            // Find the end of the tag, skipping over quoted attribute values.
            let mut in_quote = false;
            let mut end = None;
            for (i, c) in rest.char_indices() {
                match c {
                    '"' => in_quote = !in_quote,
                    '<' if in_quote => return Err("raw < in attribute".into()),
                    '<' => return Err("nested <".into()),
                    '>' if !in_quote => {
                        end = Some(i);
                        break;
                    }
                    _ => {}
                }
            }
            let end = end.ok_or("unterminated tag")?;
            let tag = &rest[..end];
            rest = &rest[end + 1..];
            if root_closed {
                return Err("element after root".into());
            }
            if let Some(name) = tag.strip_prefix('/') {
                let open = stack.pop().ok_or("close without open")?;
                if open != name.trim() {
                    return Err(format!("</{name}> closes <{open}>"));
                }
                root_closed = stack.is_empty();
                continue;
            }
            let self_closing = tag.ends_with('/');
            let body = tag.trim_end_matches('/');
            let name: String = body.chars().take_while(|c| !c.is_whitespace()).collect();
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-') {
                return Err(format!("bad element name {name:?}"));
            }
            // Attributes: name="value" pairs.
            let mut attrs = body[name.len()..].trim();
            while !attrs.is_empty() {
                let eq = attrs.find('=').ok_or(format!("attr without = in <{name}>"))?;
                let after = attrs[eq + 1..].strip_prefix('"').ok_or("unquoted attr")?;
                let close = after.find('"').ok_or("unterminated attr")?;
                check_entities(&after[..close])?;
                attrs = after[close + 1..].trim_start();
            }
            seen.push(name.clone());
            if self_closing {
                if stack.is_empty() {
                    root_closed = true;
                }
            } else {
                stack.push(name);
            }
        }
        if !stack.is_empty() {
            return Err(format!("unclosed: {stack:?}"));
        }
        Ok(seen)
    }

    fn assert_valid_svg(svg: &str) -> Vec<String> {
        assert!(svg.starts_with("<svg"), "must start with <svg");
        assert!(svg.trim_end().ends_with("</svg>"), "must end with </svg>");
        for bad in ["NaN", "inf"] {
            assert!(!svg.contains(bad), "output contains {bad}");
        }
        match check_xml(svg) {
            Ok(seen) => seen,
            Err(e) => panic!("not well-formed: {e}\n{svg}"),
        }
    }

    fn mantissa_is_125(step: f64) -> bool {
        let m = step / 10f64.powf(step.log10().floor());
        [1.0, 2.0, 5.0, 10.0].iter().any(|&n| (m - n).abs() < 1e-9)
    }

    #[test]
    fn nice_step_picks_1_2_5() {
        assert_eq!(nice_step(0.9).0, 1.0);
        assert_eq!(nice_step(1.0).0, 1.0);
        assert_eq!(nice_step(1.5).0, 2.0);
        assert_eq!(nice_step(3.0).0, 5.0);
        assert_eq!(nice_step(7.0).0, 10.0);
        assert_eq!(nice_step(7.0).1, 1);
        assert!((nice_step(0.03).0 - 0.05).abs() < 1e-15);
        assert_eq!(nice_step(0.03).1, -2);
        assert_eq!(nice_step(f64::NAN), (1.0, 0));
        assert_eq!(nice_step(0.0), (1.0, 0));
    }

    #[test]
    fn linear_ticks_unit_interval() {
        let a = linear_axis(0.0, 1.0, 5);
        let labels: Vec<&str> = a.major.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        assert_eq!((a.lo, a.hi), (0.0, 1.0));
    }

    #[test]
    fn linear_ticks_cover_and_are_nice() {
        // Deterministic pseudo-random ranges over many magnitudes.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..2000 {
            let scale = 10f64.powf(next() * 24.0 - 12.0);
            let a = (next() - 0.5) * scale;
            let b = a + next() * scale;
            let axis = linear_axis(a, b, 6);
            assert!(axis.lo <= a && axis.hi >= b, "{a}..{b} not covered");
            let n = axis.major.len();
            assert!((2..=16).contains(&n), "{n} ticks for {a}..{b}");
            let step = axis.major[1].0 - axis.major[0].0;
            assert!(mantissa_is_125(step), "step {step} for {a}..{b}");
            let labels: std::collections::HashSet<_> = axis.major.iter().map(|(_, l)| l).collect();
            assert_eq!(labels.len(), n, "duplicate labels {:?}", axis.major);
            let negative_zero = |l: &str| {
                l.strip_prefix('-')
                    .is_some_and(|m| m.chars().all(|c| c == '0' || c == '.'))
            };
            assert!(!axis.major.iter().any(|(_, l)| negative_zero(l)));
        }
    }

    #[test]
    fn linear_labels_have_no_float_noise() {
        let a = linear_axis(0.1, 0.7, 6);
        for (_, l) in &a.major {
            assert!(l.len() <= 4, "noisy label {l}");
        }
        let a = linear_axis(-1.0, 1.0, 4);
        assert!(a.major.iter().any(|(_, l)| l == "0.0" || l == "0"));
        assert!(!a.major.iter().any(|(_, l)| l == "-0.0" || l == "-0"));
    }

    #[test]
    fn large_and_tiny_values_use_scientific_labels() {
        let a = linear_axis(0.0, 3e7, 6);
        assert!(a.major.iter().any(|(_, l)| l == "1e7"), "{:?}", a.major);
        let a = linear_axis(0.0, 3e-6, 6);
        assert!(a.major.iter().any(|(_, l)| l == "1e-6"), "{:?}", a.major);
        assert_eq!(format_sci(2.5e6, 4), "2.5e6");
        assert_eq!(format_sci(-1.0e-7, 3), "-1e-7");
    }

    #[test]
    fn constant_and_extreme_linear_ranges() {
        let a = linear_axis(5.0, 5.0, 6);
        assert!(a.lo < 5.0 && a.hi > 5.0);
        let a = linear_axis(0.0, 0.0, 6);
        assert!(a.lo < 0.0 && a.hi > 0.0);
        let a = linear_axis(1e20, 1e20, 6);
        assert!(a.lo < 1e20 && a.hi > 1e20);
        let a = linear_axis(-f64::MAX, f64::MAX, 6);
        assert!(a.lo.is_finite() && a.hi.is_finite());
        assert!(a.major.iter().all(|(v, _)| v.is_finite()));
        assert!((a.frac(0.0) - 0.5).abs() < 1e-9);
    }

    #[test]
    fn log_ticks_decades() {
        let a = log_axis(0.3, 2.7, 8); // ~2 .. ~500
        let labels: Vec<&str> = a.major.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, ["1e0", "1e1", "1e2", "1e3"]);
        // Narrow ranges get 2..9 sub-decade gridlines.
        assert_eq!(a.minor.len(), 3 * 8);
        assert!((a.minor[0] - 2f64.log10()).abs() < 1e-12);
    }

    #[test]
    fn log_ticks_huge_range_are_thinned() {
        let a = log_axis(0.0, 40.0, 8);
        let labels: Vec<&str> = a.major.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(
            labels,
            ["1e0", "1e5", "1e10", "1e15", "1e20", "1e25", "1e30", "1e35", "1e40"]
        );
        // Unlabelled decades still get light gridlines.
        assert_eq!(a.minor.len(), 40 - 8);
        let a = log_axis(-320.0, 308.0, 8);
        assert!(a.major.len() <= 10);
        assert!(a.lo <= -320.0 && a.hi >= 308.0);
    }

    #[test]
    fn log_frame_is_tight_but_always_labelled() {
        // 1e1 .. 4.5e15 with thinned labels: frame stays 1e1..1e16.
        let a = log_axis(1.05, 15.65, 3);
        assert_eq!((a.lo, a.hi), (1.0, 16.0));
        let labels: Vec<&str> = a.major.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(labels, ["1e5", "1e10", "1e15"]);
        // 7 decades at target 2 gives a step of 5; a tight 1..8 frame would
        // carry a single label, so it is widened to 0..10.
        let a = log_axis(1.0, 8.0, 2);
        assert_eq!((a.lo, a.hi), (0.0, 10.0));
        assert_eq!(a.major.len(), 3);
        // With a step of 2, 15 decades get 8 labels rather than 3.
        assert_eq!(log_axis(1.05, 15.65, 7).major.len(), 8);
    }

    #[test]
    fn log_ticks_constant_and_negative_exponents() {
        let a = log_axis(3.0, 3.0, 8);
        assert_eq!((a.lo, a.hi), (2.0, 4.0));
        let a = log_axis(-7.5, -2.2, 8);
        assert_eq!(a.major.first().map(|m| m.1.as_str()), Some("1e-8"));
        assert_eq!(a.major.last().map(|m| m.1.as_str()), Some("1e-2"));
    }

    #[test]
    fn non_finite_points_break_polyline() {
        let pts = vec![
            (0.0, 1.0),
            (1.0, f64::NAN),
            (2.0, 3.0),
            (3.0, 4.0),
            (f64::INFINITY, 1.0),
            (5.0, f64::NEG_INFINITY),
            (6.0, 2.0),
            (7.0, 2.5),
        ];
        let segs = segments(&pts, false);
        assert_eq!(
            segs,
            vec![
                vec![(0.0, 1.0)],
                vec![(2.0, 3.0), (3.0, 4.0)],
                vec![(6.0, 2.0), (7.0, 2.5)]
            ]
        );
        let svg = Figure::new("t")
            .with_panel(Panel::new("p", "x", "y").with_series(Series::new("s", pts)))
            .to_svg();
        assert_valid_svg(&svg);
        assert_eq!(svg.matches("<polyline").count(), 2);
        // The lone leading point is drawn as a marker, not lost.
        assert_eq!(svg.matches("<circle").count(), 1);
    }

    #[test]
    fn log_axis_skips_non_positive() {
        let pts = vec![
            (0.0, 10.0),
            (1.0, 100.0),
            (2.0, 0.0),
            (3.0, -5.0),
            (4.0, 1.0),
            (5.0, 1e3),
        ];
        let segs = segments(&pts, true);
        assert_eq!(segs, vec![vec![(0.0, 1.0), (1.0, 2.0)], vec![(4.0, 0.0), (5.0, 3.0)]]);
        // On a linear axis the same data are one line.
        assert_eq!(segments(&pts, false).len(), 1);
    }

    #[test]
    fn escaping() {
        assert_eq!(escape(r#"a<b & c>"d"'"#), "a&lt;b &amp; c&gt;&quot;d&quot;&apos;");
        assert_eq!(escape("bell\u{7}x\ty"), "bellx\ty");
        let nasty = r#"<script>&"</script>"#;
        let svg = Figure::new(nasty)
            .with_panel(
                Panel::new(nasty, nasty, nasty)
                    .with_series(Series::new(nasty, vec![(0.0, 0.0), (1.0, 1.0)]))
                    .with_hline(HLine::new(0.5, nasty)),
            )
            .to_svg();
        let seen = assert_valid_svg(&svg);
        assert!(!seen.iter().any(|n| n == "script"));
        assert!(!svg.contains("<script"));
        assert!(svg.contains("&lt;script&gt;&amp;&quot;&lt;/script&gt;"));
    }

    #[test]
    fn empty_figures_are_valid() {
        assert_valid_svg(&Figure::new("").to_svg());
        assert_valid_svg(&Figure::new("only title").to_svg());
        let svg = Figure::new("empty")
            .with_panel(Panel::new("", "", ""))
            .with_panel(Panel::new("no data", "x", "y").with_series(Series::new("e", vec![])))
            .with_panel(
                Panel::new("all skipped", "x", "y")
                    .log_y(true)
                    .with_series(Series::new("neg", vec![(0.0, -1.0), (1.0, 0.0), (2.0, f64::NAN)]))
                    .with_hline(HLine::new(-3.0, "invisible")),
            )
            .to_svg();
        assert_valid_svg(&svg);
        assert!(svg.contains("(no data)"));
        assert!(!svg.contains("invisible"));
        assert!(svg.contains(">1e0<") && svg.contains(">1e1<"));
    }

    #[test]
    fn constant_and_huge_data_are_valid() {
        let svg = Figure::new("edge")
            .with_size(10, 10)
            .with_panel(Panel::new("const", "x", "y").with_series(Series::new("c", vec![(1.0, 2.0), (1.0, 2.0)])))
            .with_panel(
                Panel::new("huge log", "x", "y")
                    .log_y(true)
                    .with_series(Series::new("h", (0..=40).map(|k| (k as f64, 10f64.powi(k))).collect()))
                    .with_hline(HLine::new(f64::MAX, "max")),
            )
            .with_panel(Panel::new("extreme lin", "x", "y").with_series(Series::new(
                "e",
                vec![(-f64::MAX, -f64::MAX), (f64::MAX, f64::MAX), (0.0, f64::MIN_POSITIVE)],
            )))
            .to_svg();
        assert_valid_svg(&svg);
        // The hline at f64::MAX stretches the axis to ~1e308: still labelled.
        assert!(svg.contains(">1e0<"));
    }

    #[test]
    fn constant_series_is_visible() {
        let svg = Figure::new("c")
            .with_panel(Panel::new("p", "x", "y").with_series(Series::new("c", vec![(3.0, 2.0); 5])))
            .to_svg();
        assert_valid_svg(&svg);
        assert_eq!(svg.matches("<circle").count(), 1);
        assert_eq!(svg.matches("<polyline").count(), 0);
    }

    #[test]
    fn narrow_figures_truncate_legend_labels() {
        let long = "x".repeat(100);
        let panel = Panel::new("p", "x", "y").with_series(Series::new(long.clone(), vec![(0.0, 0.0), (1.0, 1.0)]));
        let wide = Figure::new("w").with_panel(panel.clone()).to_svg();
        assert!(wide.contains(&format!(">{}…<", "x".repeat(LEGEND_MAX_CHARS - 1))));
        let narrow = Figure::new("n").with_size(300, 200).with_panel(panel).to_svg();
        assert_valid_svg(&narrow);
        assert!(narrow.contains(&format!(">{}…<", "x".repeat(7))));
    }

    #[test]
    fn many_series_legend_fits_and_styles_apply() {
        let mut panel = Panel::new("many", "x", "y").log_y(true);
        let styles = [
            LineStyle::Solid,
            LineStyle::Dashed,
            LineStyle::Dotted,
            LineStyle::Markers,
        ];
        for i in 0..60 {
            let pts = (1..20).map(|k| (k as f64, (k * (i + 1)) as f64)).collect();
            panel = panel.with_series(Series::new(format!("series {i}"), pts).styled(styles[i % 4]));
        }
        let svg = Figure::new("legend").with_panel(panel).to_svg();
        assert_valid_svg(&svg);
        assert!(svg.contains("more</text>"), "overflowing legend must be summarised");
        assert!(svg.contains(r#"stroke-dasharray="7 4""#));
        assert!(svg.contains(r#"stroke-dasharray="0 4""#));
        // Colours cycle through the palette.
        assert!(PALETTE.iter().all(|c| svg.contains(c)));
    }

    #[test]
    fn checker_rejects_malformed() {
        assert!(check_xml("<svg><g></svg>").is_err());
        assert!(check_xml("<svg>a & b</svg>").is_err());
        assert!(check_xml(r#"<svg a="x<y"/>"#).is_err());
        assert!(check_xml("<svg></svg><svg></svg>").is_err());
        assert!(check_xml(r#"<svg a="1"><g/>t&amp;</svg>"#).is_ok());
    }

    #[test]
    fn write_to_file() -> std::io::Result<()> {
        let path = std::env::temp_dir().join(format!("svg_plot_test_{}.svg", std::process::id()));
        let fig = Figure::new("w").with_panel(Panel::new("p", "x", "y"));
        fig.write(&path)?;
        let back = std::fs::read_to_string(&path)?;
        std::fs::remove_file(&path)?;
        assert_eq!(back, fig.to_svg());
        Ok(())
    }
}
