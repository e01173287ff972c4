//! Closed-loop figures (the paper's Figs 7–9): COP, COM, CP, SP bounds and the push
//! over time, one panel group per run.

use std::path::Path;

use anyhow::Context as _;
use poise::sim::runner::{AxisTrace, AXIS_NAMES};
use poise::sim::RunResult;

use crate::plot::{Figure, LineStyle, Panel, Series};

fn series(label: &str, t: &[f64], v: &[f64]) -> Series {
    Series::new(label, t.iter().copied().zip(v.iter().copied()).collect())
}

/// Panels for one axis of one run: positions (COP, COM, CP, reference, SP), then
/// the push and the COP rate.
fn axis_panels(name: &str, t: &[f64], a: &AxisTrace, tracks_cp: bool) -> [Panel; 2] {
    let reference = if tracks_cp {
        series("CP reference", t, &a.cp_ref)
    } else {
        series("COP reference", t, &a.pref)
    };
    let positions = Panel::new(
        format!("{name}: COP, COM, CP and support polygon"),
        "t [s]",
        "position [m]",
    )
    .with_series(series("COP p*", t, &a.p))
    .with_series(series("COM x", t, &a.x))
    .with_series(series("CP", t, &a.cp))
    .with_series(reference.styled(LineStyle::Dashed))
    .with_series(series("SP min", t, &a.pmin).styled(LineStyle::Dotted))
    .with_series(series("SP max", t, &a.pmax).styled(LineStyle::Dotted));
    let inputs = Panel::new(format!("{name}: push and COP rate"), "t [s]", "a [m/s²], pd [m/s]")
        .with_series(series("push a_ext", t, &a.a_ext))
        .with_series(series("COP rate commanded", t, &a.cop_rate_cmd).styled(LineStyle::Dashed))
        .with_series(series("COP rate applied", t, &a.cop_rate_applied));
    [positions, inputs]
}

/// One figure with every run's panels, written to `path`.
pub fn write_runs(path: &Path, title: &str, runs: &[(String, &RunResult, bool)]) -> anyhow::Result<()> {
    let mut fig = Figure::new(title);
    for (name, result, tracks_cp) in runs {
        for (axis, trace) in result.axes.iter().enumerate() {
            let label = if result.axes.len() > 1 {
                format!("{name} ({})", AXIS_NAMES[axis])
            } else {
                name.clone()
            };
            for panel in axis_panels(&label, &result.t, trace, *tracks_cp) {
                fig = fig.with_panel(panel);
            }
        }
    }
    fig.write(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    println!("wrote {}", path.display());
    Ok(())
}
