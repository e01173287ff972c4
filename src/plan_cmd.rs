//! `poise plan`: one long-horizon QP over a footstep plan (DESIGN §6).

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use clap::{Args, ValueEnum};
use poise::mpc::{self, BackendKind, FootstepPlan, Formulation, Output, Params, Plan, PlannerConfig, QpStatus};

use crate::plot::{Figure, LineStyle, Panel, Series};

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum QpForm {
    /// Stage-wise form, solved by the Riccati IPM (or --backend clarabel-sparse).
    Sparse,
    /// Condensed form (variables U only), solved by Clarabel; N ≤ 2000.
    Condensed,
    /// Condensed form solved by our dual active-set method (needs H numerically
    /// positive definite, so not A/B at long horizons); N ≤ 2000.
    CondensedDas,
}

#[derive(Args, Debug)]
pub struct PlanArgs {
    /// Plan duration, s (the walk-10s pattern is continued to fill it).
    #[arg(long, default_value_t = 100.0, value_parser = crate::limits::positive)]
    duration: f64,
    /// Formulation.
    #[arg(long, value_parser = crate::choice::closed::<Formulation>(), default_value = "D")]
    formulation: Formulation,
    /// Tracked output: cp (the plan's capture-point reference, as the paper's planner)
    /// or cop (the ZMP reference).
    #[arg(long, value_parser = crate::choice::closed::<Output>(), default_value = "cp")]
    objective: Output,
    /// QP form.
    #[arg(long, value_enum, default_value_t = QpForm::Sparse)]
    qp: QpForm,
    /// COP-rate limit, m/s (below 1 m/s the double-support ramps make it bind).
    #[arg(long, default_value_t = 2.0, value_parser = crate::limits::positive)]
    pd_max: f64,
    /// Use Clarabel instead of the Riccati IPM for the sparse form.
    #[arg(long)]
    clarabel: bool,
    /// Formulation to plan side by side for comparison (default: D unless planning D).
    #[arg(long, value_parser = crate::choice::closed::<Formulation>())]
    compare: Option<Formulation>,
    /// Write the plan(s) as JSON (summary and trajectories).
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Write the COM trajectory as CSV (t, com, com_velocity, cop, cop_rate, pref, pmin, pmax).
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Write SVG figures into this directory.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

pub fn run(args: &PlanArgs) -> anyhow::Result<()> {
    crate::limits::check_outputs(&[args.json.as_deref(), args.csv.as_deref()], &[args.plot.as_deref()])?;
    let (formulation, objective) = (args.formulation, args.objective);
    let backend = match (args.qp, args.clarabel) {
        (QpForm::Condensed, _) => BackendKind::ClarabelCondensed,
        (QpForm::CondensedDas, _) => BackendKind::DualActiveSet,
        (QpForm::Sparse, true) => BackendKind::ClarabelSparse,
        (QpForm::Sparse, false) => BackendKind::Riccati,
    };
    let config = PlannerConfig {
        formulation,
        objective,
        params: Params::default(),
        pd_max: args.pd_max,
        backend,
        duration: args.duration,
    };
    // The sparse QP keeps a few 4 × 4 blocks per step; the condensed one an N × N
    // Hessian and its factor.
    let n = args.duration / Params::default().dt;
    match args.qp {
        QpForm::Sparse => crate::limits::check_memory("the plan's QP", "--duration", n, 4096.0)?,
        QpForm::Condensed | QpForm::CondensedDas => {
            crate::limits::check_memory("the plan's condensed QP", "--duration", n * n, 32.0)?
        }
    }
    let footsteps = FootstepPlan::walking_for(args.duration);
    let mut plans = vec![mpc::plan(&footsteps, &config).context("planning failed")?];
    let compare = match args.compare {
        Some(f) => Some(f),
        None if formulation != Formulation::D => Some(Formulation::D),
        None => None,
    };
    if let Some(other) = compare {
        let cfg = PlannerConfig {
            formulation: other,
            ..config
        };
        plans.push(mpc::plan(&footsteps, &cfg).context("planning the comparison failed")?);
    }
    println!(
        "{:<6} {:<4} {:<19} {:>7} {:>6} {:>10} {:>10} {:>12} {:>11} {:>12}",
        "form", "obj", "backend", "N", "iters", "setup [s]", "solve [s]", "max ZMP viol", "RMS COP err", "max |pd|"
    );
    for p in &plans {
        let max_rate = p.cop_rate.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        println!(
            "{:<6} {:<4} {:<19} {:>7} {:>6} {:>10.4} {:>10.4} {:>12.3e} {:>11.3e} {:>12.3e}  {:?}",
            p.config.formulation.label(),
            p.config.objective.label(),
            p.config.backend.label(),
            p.n,
            p.iterations,
            p.setup_time,
            p.solve_time,
            p.max_zmp_violation,
            p.rms_cop_error,
            max_rate,
            p.status
        );
    }
    let unsolved: Vec<String> = plans
        .iter()
        .filter(|p| !matches!(p.status, QpStatus::Solved | QpStatus::FastPath))
        .map(|p| format!("{} {:?}", p.config.formulation.label(), p.status))
        .collect();
    if let Some(kib) = peak_rss_kib() {
        println!("peak RSS {:.1} MiB", kib as f64 / 1024.0);
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string(&plans)?;
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.csv {
        write_csv(path, &plans[0])?;
        println!("wrote {}", path.display());
    }
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let path = dir.join("plan.svg");
        plot(&plans)
            .write(&path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    if !unsolved.is_empty() {
        anyhow::bail!("the plan was not solved: {}", unsolved.join(", "));
    }
    Ok(())
}

fn write_csv(path: &Path, p: &Plan) -> anyhow::Result<()> {
    use std::fmt::Write as _;
    let mut s = String::from("t,com,com_velocity,cop,cop_rate,pref,pmin,pmax\n");
    for i in 0..p.t.len() {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{}",
            p.t[i], p.com[i], p.com_velocity[i], p.cop[i], p.cop_rate[i], p.pref[i], p.pmin[i], p.pmax[i]
        );
    }
    std::fs::write(path, s).with_context(|| format!("cannot write {}", path.display()))
}

fn series(label: String, t: &[f64], v: &[f64]) -> Series {
    Series::new(label, t.iter().copied().zip(v.iter().copied()).collect())
}

fn plot(plans: &[Plan]) -> Figure {
    let mut fig = Figure::new("poise plan: one QP over the footstep plan");
    for p in plans {
        let name = format!(
            "{}-{} ({})",
            p.config.formulation.label(),
            p.config.objective.label(),
            p.config.backend.label()
        );
        fig = fig
            .with_panel(
                Panel::new(format!("{name}: COP, COM and support polygon"), "t [s]", "position [m]")
                    .with_series(series("COP".into(), &p.t, &p.cop))
                    .with_series(series("COM".into(), &p.t, &p.com))
                    .with_series(series("ZMP reference".into(), &p.t, &p.pref).styled(LineStyle::Dashed))
                    .with_series(series("SP min".into(), &p.t, &p.pmin).styled(LineStyle::Dotted))
                    .with_series(series("SP max".into(), &p.t, &p.pmax).styled(LineStyle::Dotted)),
            )
            .with_panel(
                Panel::new(format!("{name}: COP rate"), "t [s]", "pd [m/s]").with_series(series(
                    "COP rate".into(),
                    &p.t,
                    &p.cop_rate,
                )),
            );
    }
    fig
}

/// Peak resident set size of this process (Linux `VmHWM`), KiB.
fn peak_rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}
