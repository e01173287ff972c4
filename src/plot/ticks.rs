//! Axis ranges and tick labels, chosen here rather than by plotters: its default f64
//! labels are `{:?}` (`30000000.0`, float noise), its log axes label every 3rd decade of
//! 1e0..1e30 as `1000.0`, `1000000.0`, ..., and its ranges hold `hi - lo`, which
//! overflows for data near `f64::MAX`. An [`Axis`] is a plotters coordinate in
//! *transformed* units (log10 of the data on log axes): plotters asks it for pixel
//! positions, key points and their labels.

use std::ops::Range;

use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};

/// An axis in *transformed* coordinates (log10 of the data on log axes), so
/// that mapping to pixels is the same affine map for both kinds.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Axis {
    pub lo: f64,
    pub hi: f64,
    /// Labelled ticks with gridlines: (position, label).
    pub major: Vec<(f64, String)>,
    /// Unlabelled, lighter gridlines (intermediate decades or 2..9 × 10^k).
    pub minor: Vec<f64>,
}

impl Axis {
    /// Fraction 0..=1 of the way from `lo` to `hi`. Halving first keeps
    /// `hi - lo` finite even for ranges spanning most of `f64`.
    pub fn frac(&self, t: f64) -> f64 {
        let span = self.hi * 0.5 - self.lo * 0.5;
        if span > 0.0 {
            (t * 0.5 - self.lo * 0.5) / span
        } else {
            0.5
        }
    }
}

impl Ranged for Axis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, (from, to): (i32, i32)) -> i32 {
        let px = f64::from(from) + self.frac(*v) * (f64::from(to) - f64::from(from));
        px.round().clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    }

    /// The labelled ticks for bold gridlines, the unlabelled ones for light gridlines.
    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.major.iter().map(|m| m.0).collect()
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for Axis {
    /// The label of the tick at `v` (plotters formats the key points it was given).
    fn format_ext(&self, v: &f64) -> String {
        let label = self.major.iter().find(|m| m.0 == *v).map(|m| m.1.clone());
        label.unwrap_or_default()
    }
}

/// Map a data value into axis coordinates, or `None` if it cannot be drawn
/// (non-finite, or not positive on a log axis).
pub(super) fn transform(v: f64, log: bool) -> Option<f64> {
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
pub(super) fn segments(points: &[(f64, f64)], log_y: bool) -> Vec<Vec<(f64, f64)>> {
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
pub(super) fn nice_step(raw: f64) -> (f64, i32) {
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
pub(super) fn widen_degenerate(min: f64, max: f64) -> (f64, f64) {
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
pub(super) fn linear_axis(min: f64, max: f64, target: usize) -> Axis {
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
pub(super) fn log_axis(min_exp: f64, max_exp: f64, target: usize) -> Axis {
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
pub(super) fn format_fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        format!("{:.decimals$}", 0.0)
    } else {
        s
    }
}

/// Scientific label with at most `digits` significant digits and trailing
/// zeros removed (`2.5e6`, not `2.500e6`).
pub(super) fn format_sci(v: f64, digits: usize) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
