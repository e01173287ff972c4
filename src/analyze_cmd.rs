//! `poise analyze`: the numerical study of DESIGN §4 as a table, JSON and SVG figures.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context as _;
use clap::Args;
use poise::mpc::{self, Formulation, Output, Params, StudyCell, INV_EPS, STUDY_ROWS};

use crate::plot::{Figure, HLine, LineStyle, Panel, Series};

#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    /// Prediction horizons in seconds, comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = mpc::DEFAULT_HORIZONS, value_parser = crate::limits::positive)]
    horizons: Vec<f64>,
    /// COM height zc, m.
    #[arg(long, default_value_t = Params::default().zc, value_parser = crate::limits::positive)]
    zc: f64,
    /// Sampling period T, s.
    #[arg(long, default_value_t = Params::default().dt, value_parser = crate::limits::time_step)]
    dt: f64,
    /// Input weight R (Q = 1).
    #[arg(long, default_value_t = Params::default().r, value_parser = crate::limits::positive)]
    r: f64,
    /// Write the results as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Write the SVG figures (Fig 4 and Fig 5 analogues) into this directory.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

/// Horizon of the paper's Fig 5 (last row of Bt for C and D).
const FIG5_HORIZON_S: f64 = 5.5;

pub fn run(args: &AnalyzeArgs) -> anyhow::Result<()> {
    crate::limits::check_outputs(&[args.json.as_deref()], &[args.plot.as_deref()])?;
    let params = Params::default().zc(args.zc).dt(args.dt).r(args.r);
    params.validate().context("invalid parameters")?;
    if args.horizons.is_empty() {
        anyhow::bail!("--horizons needs at least one value");
    }
    // Each cell condenses an N × N Hessian and decomposes it (a few copies).
    let longest = args.horizons.iter().fold(0.0f64, |m, &h| m.max(h)) / args.dt;
    crate::limits::check_memory("the condensed Hessian", "--horizons", longest * longest, 32.0)?;
    let started = Instant::now();
    let cells = mpc::analyze(&params, &args.horizons).context("analysis failed")?;
    let elapsed = started.elapsed();
    print!("{}", render_table(&cells, &args.horizons));
    println!(
        "{} cells in {:.2} s; CN = cond2(H), EV = spectral radius of Ad - Bd K; '!' marks CN past 1/eps = {:.2e}",
        cells.len(),
        elapsed.as_secs_f64(),
        INV_EPS
    );
    if let Some(path) = &args.json {
        write_json(path, &params, &args.horizons, &cells)?;
        println!("wrote {}", path.display());
    }
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        for path in write_plots(dir, &params, &cells, &args.horizons)? {
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}

fn row_label(f: Formulation, o: Output) -> String {
    format!("{}-{}", f.label(), o.label().to_uppercase())
}

/// One line per study row, one "CN / EV" cell per horizon.
fn render_table(cells: &[StudyCell], horizons: &[f64]) -> String {
    const CELL: usize = 21;
    let mut out = String::new();
    let _ = write!(out, "{:<8}", "row");
    for h in horizons {
        let _ = write!(out, " | {:^CELL$}", format!("{h} s: CN / EV"));
    }
    out.push('\n');
    out.push_str(&"-".repeat(8 + horizons.len() * (CELL + 3)));
    out.push('\n');
    for (row, chunk) in cells.chunks(horizons.len()).enumerate() {
        let (f, o) = STUDY_ROWS[row];
        let _ = write!(out, "{:<8}", row_label(f, o));
        for c in chunk {
            let flag = if c.past_inv_eps { '!' } else { ' ' };
            let _ = write!(out, " | {:>9.2e}{flag} / {:<8.5}", c.cn, c.ev);
        }
        out.push('\n');
    }
    out
}

fn write_json(path: &Path, params: &Params, horizons: &[f64], cells: &[StudyCell]) -> anyhow::Result<()> {
    let rows: Vec<serde_json::Value> = cells
        .iter()
        .map(|c| {
            serde_json::json!({
                "formulation": c.formulation.label(),
                "output": c.output.label(),
                "horizon_s": c.horizon_s,
                "n": c.n,
                "cn": c.cn,
                "ev": c.ev,
                "past_inv_eps": c.past_inv_eps,
            })
        })
        .collect();
    let doc = serde_json::json!({
        "params": {
            "zc": params.zc, "g": params.g, "dt": params.dt, "q": params.q, "r": params.r,
            "horizons_s": horizons, "inv_eps": INV_EPS,
        },
        "rows": rows,
    });
    let text = serde_json::to_string_pretty(&doc)?;
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

fn write_plots(dir: &Path, params: &Params, cells: &[StudyCell], horizons: &[f64]) -> anyhow::Result<Vec<PathBuf>> {
    // Fig 4: CN over the horizon, log axis, with the 1/eps line.
    let mut fig4 = Panel::new("Condition number of H over the horizon", "horizon [s]", "cond2(H)")
        .log_y(true)
        .with_hline(HLine::new(INV_EPS, "1/eps"));
    for (row, chunk) in cells.chunks(horizons.len()).enumerate() {
        let (f, o) = STUDY_ROWS[row];
        let points = chunk.iter().map(|c| (c.horizon_s, c.cn)).collect();
        let style = if o == Output::Cop {
            LineStyle::Solid
        } else {
            LineStyle::Dashed
        };
        fig4 = fig4.with_series(Series::new(row_label(f, o), points).styled(style));
    }
    let fig4_path = dir.join("fig4_condition_number.svg");
    Figure::new("poise analyze: numerical conditioning (paper Fig 4)")
        .with_panel(fig4)
        .write(&fig4_path)
        .with_context(|| format!("cannot write {}", fig4_path.display()))?;

    // Fig 5: the last row of Bt for C and D at 5.5 s, one panel per row.
    let n = params.steps_for(FIG5_HORIZON_S)?;
    let mut fig5 = Figure::new(format!("Last row of Bt at {FIG5_HORIZON_S} s (paper Fig 5)"));
    for (f, o) in [
        (Formulation::C, Output::Cp),
        (Formulation::C, Output::Cop),
        (Formulation::D, Output::Cp),
        (Formulation::D, Output::Cop),
    ] {
        let cell = mpc::study_cell(f, o, params, n)?;
        let points = cell
            .bt_last_row
            .iter()
            .enumerate()
            .map(|(j, &v)| (j as f64 * params.dt, v))
            .collect();
        let label = row_label(f, o);
        fig5 = fig5.with_panel(
            Panel::new(
                format!("{label}: effect of input j on the output at N"),
                "input time j*T [s]",
                "Bt[N, j]",
            )
            .with_series(Series::new(label, points)),
        );
    }
    let fig5_path = dir.join("fig5_bt_last_row.svg");
    fig5.write(&fig5_path)
        .with_context(|| format!("cannot write {}", fig5_path.display()))?;
    Ok(vec![fig4_path, fig5_path])
}
