//! Drawing a [`Figure`] with plotters: the figure title on top, the panels split evenly
//! below it, each a plotters chart on two [`Axis`] coordinates with the legend in its
//! own area to the right, so many series never hide the data.

use plotters::coord::Shift;
use plotters::element::{DashedPathElement, DottedPathElement};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::ticks::{linear_axis, log_axis, segments, transform, Axis};
use super::{Figure, LineStyle, Panel, PlotError, Series, MIN_PANEL_HEIGHT, MIN_WIDTH, PALETTE};

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<Axis, Axis>>;
type DrawResult = Result<(), DrawingAreaErrorKind<std::io::Error>>;

/// plotters' SVG backend writes `font-size` as the requested size / 1.24, so this gives
/// 12 px tick labels, axis labels and legend rows.
const FONT: f64 = 15.0;
/// Estimated advance of one character at [`FONT`] in a sans-serif font; text cannot be
/// measured without fonts, so layout reserves space from this and errs wide.
const CHAR_W: u32 = 7;
/// Height of one legend row in px.
const LEGEND_ROW: i32 = 16;
/// Legend box width besides the label text: swatch, gaps and padding.
const LEGEND_PAD: u32 = 46;
/// Space right of the legend box, to the figure's edge.
const LEGEND_MARGIN: u32 = 14;
/// Labels longer than this are cut in the legend, so one long name cannot squeeze the
/// plot; narrow figures cut further, to [`LEGEND_MAX_FRACTION`] of the width.
pub(super) const LEGEND_MAX_CHARS: usize = 30;
const LEGEND_MAX_FRACTION: f64 = 0.3;
const TEXT: RGBColor = RGBColor(0x33, 0x33, 0x33);
const GRID: RGBColor = RGBColor(0xd0, 0xd0, 0xd0);
const GRID_MINOR: RGBColor = RGBColor(0xec, 0xec, 0xec);
const REFERENCE: RGBColor = RGBColor(0x44, 0x44, 0x44);

/// Render `fig` into `svg`.
pub(super) fn figure(fig: &Figure, svg: &mut String) -> Result<(), PlotError> {
    let width = fig.width.max(MIN_WIDTH);
    let panel_h = fig.panel_height.max(MIN_PANEL_HEIGHT);
    let title_h = if fig.title.is_empty() { 8 } else { 36 };
    let panels = u32::try_from(fig.panels.len()).unwrap_or(u32::MAX);
    let height = panel_h.saturating_mul(panels).saturating_add(title_h + 8);
    let root = SVGBackend::with_string(svg, (width, height)).into_drawing_area();
    root.fill(&WHITE)?;
    if !fig.title.is_empty() {
        let style = TextStyle::from(("sans-serif", 21).into_font().style(FontStyle::Bold))
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Center));
        root.draw(&Text::new(clean(&fig.title), (width as i32 / 2, 18), style))?;
    }
    if !fig.panels.is_empty() {
        let (_, body) = root.split_vertically(title_h);
        let (body, _) = body.split_vertically(panel_h.saturating_mul(panels));
        for (panel, area) in fig.panels.iter().zip(body.split_evenly((fig.panels.len(), 1))) {
            draw_panel(&area, panel)?;
        }
    }
    root.present()?;
    Ok(())
}

/// The legend rows of a panel: labels cut to fit, "(no data)" for series with nothing
/// drawable.
fn legend_labels(panel: &Panel, drawn: &[Vec<Vec<(f64, f64)>>], width: u32) -> Vec<String> {
    let max_chars = ((f64::from(width) * LEGEND_MAX_FRACTION - f64::from(LEGEND_PAD)) / f64::from(CHAR_W)) as usize;
    let max_chars = max_chars.clamp(8, LEGEND_MAX_CHARS);
    panel
        .series
        .iter()
        .zip(drawn)
        .map(|(s, segs)| {
            let label = truncate(&clean(&s.label), max_chars);
            if segs.is_empty() {
                format!("{label} (no data)")
            } else {
                label
            }
        })
        .collect()
}

fn draw_panel(area: &Area, panel: &Panel) -> DrawResult {
    let (width, height) = area.dim_in_pixel();
    let segs: Vec<_> = panel.series.iter().map(|s| segments(&s.points, panel.log_y)).collect();
    let hlines: Vec<(f64, String)> = panel
        .hlines
        .iter()
        .filter_map(|h| transform(h.y, panel.log_y).map(|y| (y, clean(&h.label))))
        .collect();
    let ys = segs
        .iter()
        .flatten()
        .flatten()
        .map(|p| p.1)
        .chain(hlines.iter().map(|h| h.0));
    let (ymin, ymax) = bounds(ys);
    let (xmin, xmax) = bounds(segs.iter().flatten().flatten().map(|p| p.0));

    const CAPTION_H: u32 = 30;
    const X_LABELS_H: u32 = 44;
    const MARGIN_LEFT: u32 = 6;
    const MARGIN_RIGHT: u32 = 16;
    let plot_h = height.saturating_sub(CAPTION_H + X_LABELS_H + 4);
    let y_target = (plot_h as usize / 45).clamp(2, 10);
    let y_axis = if panel.log_y {
        log_axis(ymin, ymax, y_target)
    } else {
        linear_axis(ymin, ymax, y_target)
    };
    let legend = legend_labels(panel, &segs, width);
    let legend_w = match legend.iter().map(|l| l.chars().count()).max() {
        Some(chars) => CHAR_W * chars as u32 + LEGEND_PAD + LEGEND_MARGIN,
        None => 8,
    };
    let y_tick_w = y_axis.major.iter().map(|(_, l)| l.chars().count()).max().unwrap_or(1) as u32 * CHAR_W;
    let y_area_w = (y_tick_w + if panel.y_label.is_empty() { 20 } else { 38 }).max(48);
    let margins = y_area_w + MARGIN_LEFT + MARGIN_RIGHT;
    // Keep at least 60 px of plot, whatever the legend wants.
    let chart_w = width.saturating_sub(legend_w).max(margins + 60).min(width);
    // About one labelled x tick per 80 px of plot width.
    let x_target = (chart_w.saturating_sub(margins) as usize / 80).clamp(2, 12);
    let x_axis = linear_axis(xmin, xmax, x_target);

    let (chart_area, legend_area) = area.split_horizontally(chart_w);
    let mut chart = ChartBuilder::on(&chart_area)
        .caption(
            clean(&panel.title),
            ("sans-serif", 17).into_font().style(FontStyle::Bold),
        )
        .margin_top(4)
        .margin_left(MARGIN_LEFT)
        .margin_right(MARGIN_RIGHT)
        .x_label_area_size(X_LABELS_H)
        .y_label_area_size(y_area_w)
        .build_cartesian_2d(x_axis.clone(), y_axis.clone())?;
    let (x_desc, y_desc) = (clean(&panel.x_label), clean(&panel.y_label));
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", FONT).into_font().color(&TEXT))
        .axis_desc_style(("sans-serif", FONT).into_font().color(&BLACK))
        .bold_line_style(GRID)
        .light_line_style(GRID_MINOR)
        .axis_style(TEXT)
        .draw()?;

    let (left, right) = (x_axis.lo, x_axis.hi);
    for &(y, _) in &hlines {
        chart.draw_series(std::iter::once(DashedPathElement::new(
            vec![(left, y), (right, y)],
            6,
            4,
            REFERENCE.stroke_width(1),
        )))?;
    }
    draw_lines(&mut chart, &panel.series, &segs)?;
    let plot_px = chart.plotting_area().dim_in_pixel().1 as i32;
    for &(y, ref label) in hlines.iter().filter(|h| !h.1.is_empty()) {
        // Just above the line, or below it when the line is near the top of the frame.
        let above = (1.0 - y_axis.frac(y)) * f64::from(plot_px) >= 15.0;
        let (dy, v) = if above { (-3, VPos::Bottom) } else { (3, VPos::Top) };
        let style = ("sans-serif", 14)
            .into_font()
            .color(&TEXT)
            .pos(Pos::new(HPos::Right, v));
        let w = CHAR_W as i32 * label.chars().count() as i32;
        let (top, bottom) = if above { (dy - 14, dy) } else { (dy, dy + 14) };
        let halo = Rectangle::new([(-w - 8, top), (-2, bottom)], WHITE.mix(0.85).filled());
        chart.draw_series(std::iter::once(
            EmptyElement::at((right, y)) + halo + Text::new(label.clone(), (-4, dy), style),
        ))?;
    }
    chart.plotting_area().draw(&Rectangle::new(
        [(left, y_axis.lo), (right, y_axis.hi)],
        TEXT.stroke_width(1),
    ))?;
    draw_legend(&legend_area, &panel.series, &legend, CAPTION_H as i32 + 4, plot_px)
}

/// Each series' drawable runs in its colour and style.
fn draw_lines(chart: &mut Chart, series: &[Series], segs: &[Vec<Vec<(f64, f64)>>]) -> DrawResult {
    for (i, (series, segs)) in series.iter().zip(segs).enumerate() {
        let color = color(i);
        for seg in segs {
            // A lone point, or a run of one point repeated, has no extent as a line and
            // would be invisible: it gets one circle, as the marker style does.
            let degenerate = seg.iter().all(|p| *p == seg[0]);
            if series.style == LineStyle::Markers || degenerate {
                let dots = if degenerate { &seg[..1] } else { &seg[..] };
                chart.draw_series(dots.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
                continue;
            }
            let (pts, line) = (seg.iter().copied(), color.stroke_width(2));
            match series.style {
                LineStyle::Solid | LineStyle::Markers => {
                    chart.draw_series(LineSeries::new(pts, line))?;
                }
                LineStyle::Dashed => {
                    chart.draw_series(std::iter::once(DashedPathElement::new(pts, 8, 5, line)))?;
                }
                LineStyle::Dotted => {
                    let dot = move |c: (i32, i32)| Circle::new(c, 1, color.filled());
                    chart.draw_series(std::iter::once(DottedPathElement::new(pts, 0, 5, dot)))?;
                }
            }
        }
    }
    Ok(())
}

/// The legend right of the plot, one row per series; rows that do not fit the plot
/// height are summarised as "+N more" rather than spilling into the next panel.
fn draw_legend(area: &Area, series: &[Series], labels: &[String], top: i32, plot_px: i32) -> DrawResult {
    if labels.is_empty() {
        return Ok(());
    }
    let fit = (((plot_px - 8) / LEGEND_ROW).max(1)) as usize;
    let (shown, more) = if labels.len() <= fit {
        (labels.len(), 0)
    } else {
        (fit - 1, labels.len() - (fit - 1))
    };
    let rows = (shown + usize::from(more > 0)) as i32;
    let width = area.dim_in_pixel().0.saturating_sub(LEGEND_MARGIN) as i32;
    area.draw(&Rectangle::new(
        [(0, top), (width, top + rows * LEGEND_ROW + 8)],
        ShapeStyle::from(RGBColor(0xbb, 0xbb, 0xbb)).stroke_width(1),
    ))?;
    let text = ("sans-serif", FONT)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    let row_y = |i: usize| top + 4 + LEGEND_ROW * i as i32 + LEGEND_ROW / 2;
    for (i, (s, label)) in series.iter().zip(labels).take(shown).enumerate() {
        let (color, y) = (color(i), row_y(i));
        let swatch = vec![(8, y), (32, y)];
        match s.style {
            LineStyle::Solid => area.draw(&PathElement::new(swatch, color.stroke_width(2)))?,
            LineStyle::Dashed => area.draw(&DashedPathElement::new(swatch, 8, 5, color.stroke_width(2)))?,
            LineStyle::Dotted => area.draw(&DottedPathElement::new(swatch, 0, 5, move |c| {
                Circle::new(c, 1, color.filled())
            }))?,
            LineStyle::Markers => area.draw(&Circle::new((20, y), 3, color.filled()))?,
        }
        area.draw(&Text::new(label.clone(), (38, y), text.clone()))?;
    }
    if more > 0 {
        let style = text.color(&RGBColor(0x55, 0x55, 0x55));
        area.draw(&Text::new(format!("+{more} more"), (38, row_y(shown)), style))?;
    }
    Ok(())
}

/// Series colour `i`, cycling through [`PALETTE`].
fn color(i: usize) -> RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}

/// Smallest and largest of `values`, or 0..1 when there are none.
fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        (0.0, 1.0)
    } else {
        (lo, hi)
    }
}

/// Drop the characters XML 1.0 forbids (most C0 controls): no escape makes them
/// well-formed, and plotters escapes only `<>&"'`.
pub(super) fn clean(s: &str) -> String {
    s.chars()
        .filter(|&c| !((c as u32) < 0x20 && !matches!(c, '\t' | '\n' | '\r') || c == '\u{FFFE}' || c == '\u{FFFF}'))
        .collect()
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
