//! `poise bench-disturbance`: the maximal rejectable push of each controller while
//! walking walk-10s (DESIGN §5, the paper's Table III), and its Figs 7–9.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::Context as _;
use clap::Args;
use poise::humanoid::LipmConfig;
use poise::mpc::{BackendKind, Formulation, Output};
use poise::sim::benchmark::{bench_disturbance, BenchConfig, BenchReport, Cell, Footsteps, PushShape};
use poise::sim::{ConstraintMode, Disturbance, NoObserver, QpForm, RunConfig, Scenario, Scheme};

use crate::figures;

/// The rows of a push-rejection table (this one and `bench-humanoid`): scheme ×
/// objective.
#[derive(Args, Debug)]
pub struct TableRows {
    /// Rows to run (comma-separated).
    #[arg(long, value_parser = crate::choice::closed::<Scheme>(), value_delimiter = ',', default_value = "C,D,E,Eclip")]
    pub formulations: Vec<Scheme>,
    /// Objectives (comma-separated).
    #[arg(long, value_parser = crate::choice::closed::<Output>(), value_delimiter = ',', default_value = "cop,cp")]
    pub objectives: Vec<Output>,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// QP form: condensed (the paper's) or sparse.
    #[arg(long, value_parser = crate::choice::closed::<QpForm>(), default_value = "condensed")]
    qp: QpForm,
    /// ZMP constraints: hard (the paper's protocol: infeasible = failure) or soft.
    #[arg(long, value_parser = crate::choice::closed::<ConstraintMode>(), default_value = "hard")]
    constraints: ConstraintMode,
    /// Backend instead of the QP form's default.
    #[arg(long, value_parser = crate::choice::closed::<BackendKind>())]
    backend: Option<BackendKind>,
    #[command(flatten)]
    rows: TableRows,
    /// Columns (comma-separated): const, imp2.40, imp2.60, imp2.80 (impN: 50 ms from N s).
    #[arg(
        long,
        value_parser = str::parse::<PushShape>,
        value_delimiter = ',',
        default_value = "const,imp2.40,imp2.60,imp2.80",
    )]
    pushes: Vec<PushShape>,
    /// Also run C, D and E with the next two footsteps as QP decision variables
    /// (DESIGN §14), in rows of their own next to the fixed-footstep ones ("step"),
    /// and the same controller with the footsteps pinned ("pinned": what the stepping
    /// controller does without adapting). Those rows are solved by the Riccati IPM
    /// (sparse), whatever `--qp` says.
    #[arg(long)]
    stepping: bool,
    /// The footstep cost W of the adaptive rows (½ W δ², 1/m²).
    #[arg(long, default_value_t = 1.0, value_parser = step_weight)]
    step_weight: f64,
    /// Write the table as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Write the paper's Figs 7–9 (SVG) into this directory.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// Hide the progress bar.
    #[arg(long)]
    quiet: bool,
}

pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    crate::limits::check_outputs(&[args.json.as_deref()], &[args.plot.as_deref()])?;
    let (qp, constraints) = (args.qp, args.constraints);
    let schemes = args.rows.formulations.clone();
    let objectives = args.rows.objectives.clone();
    let pushes = args.pushes.clone();
    let mut config = BenchConfig {
        qp,
        constraints,
        schemes,
        objectives,
        pushes,
        ..BenchConfig::default()
    };
    if args.stepping {
        config.footsteps = vec![Footsteps::Fixed, Footsteps::Pinned, Footsteps::Adaptive];
        config.stepping.step_weight = args.step_weight;
    }
    if let Some(backend) = args.backend {
        config.base.controller.backend = backend;
    }
    let rows: usize = config
        .footsteps
        .iter()
        .map(|f| config.schemes.iter().filter(|&&s| f.applies_to(s)).count())
        .sum();
    let total = rows * config.objectives.len() * config.pushes.len();
    let bar = progress_bar(total, args.quiet);
    let done = AtomicUsize::new(0);
    let report = bench_disturbance(&config, &|cell: &Cell| {
        done.fetch_add(1, Ordering::Relaxed);
        bar.inc(1);
        bar.set_message(format!(
            "{} {}: {}",
            row_label(cell),
            cell.disturbance,
            fmt_accel(cell.max_accel)
        ));
    })?;
    bar.finish_and_clear();
    print!("{}", render_table(&report));
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    if let Some(dir) = &args.plot {
        write_figures(dir, &config)?;
    }
    Ok(())
}

/// The benchmarks' progress bar over `total` cells (hidden with `quiet`).
pub fn progress_bar(total: usize, quiet: bool) -> indicatif::ProgressBar {
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(total as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} cells  {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar
}

/// A footstep weight in [1e-6, 1e6].
fn step_weight(s: &str) -> Result<f64, String> {
    crate::limits::in_range(s, 1e-6, 1e6)
}

/// "D COP", or "D COP step" for an adaptive-footstep row.
fn label_of(footsteps: Footsteps, scheme: Scheme, objective: Output) -> String {
    let step = match footsteps {
        Footsteps::Fixed => "",
        Footsteps::Adaptive => " step",
        Footsteps::Pinned => " pinned",
    };
    format!("{scheme} {}{step}", objective.label().to_uppercase())
}

fn row_label(c: &Cell) -> String {
    label_of(c.footsteps, c.formulation, c.objective)
}

fn fmt_accel(a: Option<f64>) -> String {
    a.map_or_else(|| "fails unpushed".into(), |a| format!("{a:.2} m/s²"))
}

/// The Table III analog as text: max push (ratio to the column's best) per cell,
/// then the first failure of each cell.
pub fn render_table(report: &BenchReport) -> String {
    use std::fmt::Write as _;
    let p = &report.params;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Maximal rejectable push, m/s² (ratio to the column's best) | {} | {} QP ({}) | {} constraints | N = {}, Q = {}, R = {:e}, pd_max = {} m/s | {:.0} s",
        p.scenario, p.qp.label(), p.backend, p.constraints.label(), p.n, p.q, p.r, p.pd_max, report.elapsed_s
    );
    let mut columns: Vec<&str> = Vec::new();
    let mut rows: Vec<(Footsteps, Scheme, Output)> = Vec::new();
    for c in &report.cells {
        if !columns.contains(&c.disturbance.as_str()) {
            columns.push(&c.disturbance);
        }
        if !rows.contains(&(c.footsteps, c.formulation, c.objective)) {
            rows.push((c.footsteps, c.formulation, c.objective));
        }
    }
    let _ = write!(out, "{:<16}", "");
    for col in &columns {
        let _ = write!(out, "{col:>16}");
    }
    out.push('\n');
    for &(footsteps, scheme, objective) in &rows {
        let _ = write!(out, "{:<16}", label_of(footsteps, scheme, objective));
        for col in &columns {
            let cell = report.cells.iter().find(|c| {
                c.footsteps == footsteps && c.formulation == scheme && c.objective == objective && c.disturbance == *col
            });
            let text = match cell {
                Some(Cell {
                    max_accel: Some(a),
                    ratio: Some(r),
                    ..
                }) => format!("{a:.2} ({r:.2})"),
                Some(_) => "fails".into(),
                None => "-".into(),
            };
            let _ = write!(out, "{text:>16}");
        }
        out.push('\n');
    }
    let _ = writeln!(out, "first failures:");
    for c in &report.cells {
        if let (Some(a), Some(t), Some(reason)) = (c.fail_accel, c.fail_time, &c.fail_reason) {
            let _ = writeln!(
                out,
                "  {:<16} {:<8} {a:>5.2} m/s² at t = {t:.2} s: {reason}",
                row_label(c),
                c.disturbance
            );
        }
    }
    out
}

/// File name, title, push, and the controllers compared.
type FigureSpec = (&'static str, &'static str, Disturbance, Vec<(Scheme, Output)>);

/// The paper's Figs 7–9 as closed loops of the same runner.
fn write_figures(dir: &Path, bench: &BenchConfig) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let scenario = Scenario::walk_10s();
    let cfg = |scheme: Scheme, objective: Output| RunConfig {
        controller: LipmConfig {
            scheme,
            objective,
            constraints: bench.constraints,
            backend: bench.qp.backend(),
            ..bench.base.controller
        },
        ..bench.base
    };
    let f = Scheme::Formulation;
    let figs: [FigureSpec; 3] = [
        (
            "fig7_constant_push.svg",
            "Fig 7: constant 0.15 m/s² push, COP tracking",
            Disturbance::constant(0.15),
            vec![
                (f(Formulation::C), Output::Cop),
                (f(Formulation::E), Output::Cop),
                (f(Formulation::D), Output::Cop),
            ],
        ),
        (
            "fig8_impulse.svg",
            "Fig 8: 0.5 m/s² impulse at 2.4 s, COP tracking",
            Disturbance::impulse(2.4, 0.5),
            vec![(f(Formulation::E), Output::Cop), (f(Formulation::D), Output::Cop)],
        ),
        (
            "fig9_cop_vs_cp.svg",
            "Fig 9: D tracking the COP vs the CP after a 1 m/s² impulse at 2.4 s",
            Disturbance::impulse(2.4, 1.0),
            vec![(f(Formulation::D), Output::Cop), (f(Formulation::D), Output::Cp)],
        ),
    ];
    for (file, title, push, rows) in figs {
        let results = rows
            .iter()
            .map(|&(s, o)| {
                poise::sim::run(
                    &scenario,
                    std::slice::from_ref(&push),
                    &cfg(s, o),
                    &mut NoObserver,
                    None,
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        let runs: Vec<(String, &poise::sim::RunResult, bool)> = rows
            .iter()
            .zip(&results)
            .map(|(&(s, o), r)| {
                let verdict = match r.failure() {
                    None => "survives".to_string(),
                    Some(f) => format!("fails at {:.2} s: {}", f.time, f.reason.describe()),
                };
                (
                    format!("{s} {} — {verdict}", o.label().to_uppercase()),
                    r,
                    o == Output::Cp,
                )
            })
            .collect();
        figures::write_runs(&dir.join(file), title, &runs)?;
    }
    Ok(())
}
