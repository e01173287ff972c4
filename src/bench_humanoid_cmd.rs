//! `poise bench-humanoid`: the largest pelvis push G1 survives standing and
//! walking, per scheme × objective (the Table III analog on the full
//! robot). Grid then bisection on the impulse, cells on all cores.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;
use poise::mpc::Output;
use poise::sim::benchmark::Footsteps;
use poise::sim::humanoid::{bench_humanoid, BenchColumn, HumanoidBenchConfig, HumanoidCell, StateSource};
use poise::sim::Scheme;

use crate::bench_cmd::TableRows;
use crate::plot::{Figure, Panel, Series};

#[derive(Args, Debug)]
pub struct BenchHumanoidArgs {
    #[command(flatten)]
    rows: TableRows,
    /// Columns (comma-separated).
    #[arg(
        long,
        value_parser = crate::choice::closed::<BenchColumn>(),
        value_delimiter = ',',
        default_value = "stand-x,stand-y,walk-x,walk-y",
    )]
    columns: Vec<BenchColumn>,
    /// Impulse grid step and resolution, N·s.
    #[arg(long, default_value_t = 2.0)]
    grid: f64,
    #[arg(long, default_value_t = 0.25)]
    resolution: f64,
    /// Write the table as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Write a bar-style figure (SVG) of the table here.
    #[arg(long, value_name = "FILE.svg")]
    plot: Option<PathBuf>,
    #[command(flatten)]
    state: crate::walk_cmd::StateArgs,
    /// Add adaptive-footstep rows (DESIGN §14) for every formulation with a
    /// footstep-adapting form (all but E clip), beside the fixed ones.
    #[arg(long)]
    stepping: bool,
    /// Search each walking cell with the push at K instants spread over one step
    /// cycle from 2.6 s (1: at 2.6 s only); the table then shows the smallest and
    /// the mean threshold over them.
    #[arg(long, default_value_t = 1, value_name = "K")]
    phase_sweep: usize,
    /// The adaptive rows' W of ½ W δ² per adapted footstep (1/m²).
    #[arg(long, default_value_t = poise::humanoid::StepAdaptation::default().step_weight)]
    step_weight: f64,
    /// Hide the progress bar.
    #[arg(long)]
    quiet: bool,
}

pub fn run(args: &BenchHumanoidArgs) -> anyhow::Result<()> {
    crate::limits::check_outputs(&[args.json.as_deref(), args.plot.as_deref()], &[])?;
    let schemes = args.rows.formulations.clone();
    let objectives = args.rows.objectives.clone();
    let columns = args.columns.clone();
    if !(args.grid > 0.0 && args.resolution > 0.0 && args.resolution <= args.grid) {
        anyhow::bail!("--grid and --resolution must be > 0, resolution <= grid");
    }
    let mut config = HumanoidBenchConfig {
        schemes,
        objectives,
        columns,
        state: args.state.state,
        sensors: args.state.sensors,
        sensor_seed: args.state.sensor_seed,
        ..HumanoidBenchConfig::default()
    };
    config.search.grid_step = args.grid;
    config.search.resolution = args.resolution;
    config.push_phases = args.phase_sweep;
    config.validate()?;
    if args.stepping {
        if !(args.step_weight.is_finite() && args.step_weight > 0.0) {
            anyhow::bail!("--step-weight must be finite and > 0 (got {})", args.step_weight);
        }
        config.footsteps = vec![Footsteps::Fixed, Footsteps::Adaptive];
        config.stepping.step_weight = args.step_weight;
    }
    let total: usize = config
        .footsteps
        .iter()
        .map(|f| config.schemes.iter().filter(|&&s| f.applies_to(s)).count())
        .sum::<usize>()
        * config.objectives.len()
        * config
            .columns
            .iter()
            .map(|&c| config.push_starts(c).len())
            .sum::<usize>();
    let bar = crate::bench_cmd::progress_bar(total, args.quiet);
    let started = std::time::Instant::now();
    let cells = bench_humanoid(&config, &|cell: &HumanoidCell| {
        bar.inc(1);
        bar.set_message(format!(
            "{} {} {} {}: {}",
            cell.scheme,
            cell.objective.label(),
            cell.footsteps.label(),
            cell.column.label(),
            fmt(cell.max_impulse)
        ));
    })?;
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    print!("{}", render_table(&config, &cells, elapsed));
    if let Some(path) = &args.json {
        let report = serde_json::json!({
            "config": config,
            "elapsed_s": elapsed,
            "cells": cells,
        });
        std::fs::write(path, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.plot {
        figure(&config, &cells)
            .write(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// The cells of one row and column: one per push instant.
fn instants(
    cells: &[HumanoidCell],
    scheme: Scheme,
    objective: Output,
    column: BenchColumn,
    footsteps: Footsteps,
) -> impl Iterator<Item = &HumanoidCell> {
    cells.iter().filter(move |c| {
        c.scheme == scheme && c.objective == objective && c.column == column && c.footsteps == footsteps
    })
}

/// A cell's threshold, or over a phase sweep "min / mean" of its instants' ("falls"
/// when an unpushed run falls: that instant's threshold counts as 0 in the mean).
fn cell_text(instants: &[&HumanoidCell]) -> String {
    match instants {
        [] => String::new(),
        [one] => one.max_impulse.map_or_else(|| "falls".into(), |x| format!("{x:.2}")),
        many => {
            let values: Vec<f64> = many.iter().map(|c| c.max_impulse.unwrap_or(0.0)).collect();
            let min = values.iter().copied().fold(f64::INFINITY, f64::min);
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            if many.iter().all(|c| c.max_impulse.is_none()) {
                "falls".into()
            } else {
                format!("{min:.2} / {mean:.2}")
            }
        }
    }
}

/// "D COP", or "D COP step" for an adaptive-footstep row.
fn row_label(scheme: Scheme, objective: Output, footsteps: Footsteps) -> String {
    let suffix = if footsteps == Footsteps::Adaptive { " step" } else { "" };
    format!("{scheme} {}{suffix}", objective.label().to_uppercase())
}

fn fmt(x: Option<f64>) -> String {
    x.map_or_else(|| "falls unpushed".into(), |x| format!("{x:.2} N·s"))
}

fn render_table(config: &HumanoidBenchConfig, cells: &[HumanoidCell], elapsed: f64) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Largest pelvis push survived, N·s (force × {:.2} s; standing pushed at 1 s, walking at {}) | G1, MPC + WBC, {} | {:.0} s",
        config.push_duration,
        if config.push_phases > 1 {
            format!("{} instants over one step cycle from 2.6 s: min / mean", config.push_phases)
        } else {
            "2.6 s".into()
        },
        match config.state {
            StateSource::Truth => "ground truth".to_string(),
            StateSource::Estimated => format!(
                "estimated from {} sensors (seed {})",
                format!("{:?}", config.sensors).to_lowercase(),
                config.sensor_seed
            ),
        },
        elapsed
    );
    let _ = write!(out, "{:<12}", "");
    for c in &config.columns {
        let _ = write!(out, "{:>16}", c.label());
    }
    out.push('\n');
    for &footsteps in &config.footsteps {
        for &scheme in config.schemes.iter().filter(|&&s| footsteps.applies_to(s)) {
            for &objective in &config.objectives {
                let _ = write!(out, "{:<12}", row_label(scheme, objective, footsteps));
                for col in &config.columns {
                    let of_cell: Vec<&HumanoidCell> = instants(cells, scheme, objective, *col, footsteps).collect();
                    let _ = write!(out, "{:>16}", cell_text(&of_cell));
                }
                out.push('\n');
            }
        }
    }
    let _ = writeln!(out, "first failures:");
    for c in cells {
        if let Some((impulse, reason)) = &c.first_failure {
            let _ = writeln!(
                out,
                "  {:<12} {:<8} pushed at {:.2} s, {impulse:>6.2} N·s: {reason}",
                row_label(c.scheme, c.objective, c.footsteps),
                c.column.label(),
                c.push_start
            );
        }
    }
    out
}

/// One panel per column: the largest impulse per controller (x: the rows in table
/// order, named in the axis label), one line per objective; 0 is "falls unpushed".
fn figure(config: &HumanoidBenchConfig, cells: &[HumanoidCell]) -> Figure {
    let names: Vec<String> = config
        .schemes
        .iter()
        .enumerate()
        .map(|(i, s)| format!("{i} = {s}"))
        .collect();
    let x_label = format!("controller ({})", names.join(", "));
    let mut fig = Figure::new("poise bench-humanoid: largest pelvis push G1 survives, N·s (0: falls unpushed)")
        .with_size(900, 220);
    for col in &config.columns {
        let mut panel = Panel::new(col.label(), x_label.clone(), "N·s");
        for (&objective, &footsteps) in config
            .objectives
            .iter()
            .flat_map(|o| config.footsteps.iter().map(move |f| (o, f)))
        {
            let points: Vec<(f64, f64)> = config
                .schemes
                .iter()
                .enumerate()
                .filter_map(|(i, &scheme)| {
                    // Over a phase sweep, the smallest threshold of the instants.
                    instants(cells, scheme, objective, *col, footsteps)
                        .map(|c| c.max_impulse.unwrap_or(0.0))
                        .reduce(f64::min)
                        .map(|x| (i as f64, x))
                })
                .collect();
            let suffix = if footsteps == Footsteps::Adaptive {
                ", adaptive footsteps"
            } else {
                ""
            };
            panel = panel.with_series(Series::new(
                format!("{} tracking{suffix}", objective.label().to_uppercase()),
                points,
            ));
        }
        fig = fig.with_panel(panel);
    }
    fig
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The figure path without the long bench: one panel per column, one line per
    /// objective, a cell that falls unpushed drawn at 0.
    #[test]
    fn figure_has_a_panel_per_column_and_a_line_per_objective() {
        let config = HumanoidBenchConfig::default();
        let mut cells = Vec::new();
        for (i, &scheme) in config.schemes.iter().enumerate() {
            for &objective in &config.objectives {
                for &column in &config.columns {
                    cells.push(HumanoidCell {
                        scheme,
                        objective,
                        column,
                        footsteps: Footsteps::Fixed,
                        push_start: column.push_start(),
                        max_impulse: (i > 0).then_some(2.0 * i as f64),
                        first_failure: None,
                        runs: 1,
                    });
                }
            }
        }
        let fig = figure(&config, &cells);
        assert_eq!(fig.panels.len(), config.columns.len());
        assert!(fig.panels.iter().all(|p| p.series.len() == config.objectives.len()));
        let svg = match fig.to_svg() {
            Ok(svg) => svg,
            Err(e) => panic!("figure not drawn: {e:?}"),
        };
        for col in &config.columns {
            assert!(
                svg.contains(&format!("{}\n</text>", col.label())),
                "no panel {}",
                col.label()
            );
        }
        assert!(svg.contains("COP tracking\n</text>") && svg.contains("CP tracking\n</text>"));
    }
}
