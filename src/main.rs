//! The `poise` command-line tool.
//!
//! Each subcommand is a thin layer over the library: it parses flags into the
//! library's config structs, runs, and prints or writes results. Errors surface as
//! one clear message and exit code 1, never as a panic.

mod analyze_cmd;
mod bench_cmd;
mod bench_humanoid_cmd;
mod choice;
mod controller_cmd;
mod figures;
mod limits;
mod plan_cmd;
mod plant_cmd;
mod plant_log;
mod plot;
mod run_cmd;
mod sim_cmd;
mod sweep_cmd;
mod sweep_plot_cmd;
mod walk_cmd;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "poise",
    version,
    about = "Model-predictive balance and walking control (LIPM formulation D)",
    after_help = "Exit status: 0 when the command did what it was asked (a run or walk survived, a plan \
                  was solved); 1 when it failed (the robot fell, a plan was not solved, the controller was \
                  lost, an output could not be written, a run would exceed the memory budget, 2 GiB or \
                  POISE_MEMORY_BUDGET_GB); 2 for a bad command line (a flag not finite or out of range)."
)]
struct Cli {
    /// With no subcommand: the main job, a walk-10s closed loop of D tracking the
    /// COP under a 0.5 m/s² impulse (`poise run` with its defaults, plotted).
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Numerical study of every formulation over the horizon (paper Table II, Figs 4-5).
    Analyze(analyze_cmd::AnalyzeArgs),
    /// Plan the COM over a whole footstep plan with one long-horizon QP (DESIGN §6).
    Plan(plan_cmd::PlanArgs),
    /// One closed-loop walk with a push: survived or failed, why, SP margin, tick times.
    Run(run_cmd::RunArgs),
    /// Maximal rejectable push per formulation and objective (paper Table III, Figs 7-9).
    BenchDisturbance(bench_cmd::BenchArgs),
    /// Drop a robot holding a PD posture onto a terrain with the multibody plant (DESIGN §10).
    Sim(sim_cmd::SimArgs),
    /// G1 balancing and walking on the multibody plant under MPC + WBC (DESIGN §11).
    Walk(walk_cmd::WalkArgs),
    /// Largest pelvis push G1 survives standing and walking, per formulation and objective.
    BenchHumanoid(bench_humanoid_cmd::BenchHumanoidArgs),
    /// The LIPM plant as its own process, served by `poise controller` over shared memory (DESIGN §8).
    Plant(plant_cmd::PlantArgs),
    /// The MPC as its own process, answering `poise plant` over shared memory (DESIGN §8).
    Controller(controller_cmd::ControllerCmdArgs),
    /// A parameter study (DESIGN §15): every point of a sweep file on all cores, or on
    /// Ray; resumable, Ctrl-C safe (exit 130), results as a Parquet table.
    Sweep(sweep_cmd::SweepArgs),
    /// Draw a sweep's table: a metric against an axis per value of another, or a heat map.
    SweepPlot(sweep_plot_cmd::SweepPlotArgs),
}

fn main() -> std::process::ExitCode {
    restore_default_sigpipe();
    let cli = Cli::parse();
    let result = match cli.command {
        None => run_cmd::run(&run_cmd::RunArgs::main_job()),
        Some(Command::Analyze(args)) => analyze_cmd::run(&args),
        Some(Command::Plan(args)) => plan_cmd::run(&args),
        Some(Command::Run(args)) => run_cmd::run(&args),
        Some(Command::BenchDisturbance(args)) => bench_cmd::run(&args),
        Some(Command::Sim(args)) => sim_cmd::run(&args),
        Some(Command::Walk(args)) => walk_cmd::run(&args),
        Some(Command::BenchHumanoid(args)) => bench_humanoid_cmd::run(&args),
        Some(Command::Plant(args)) => plant_cmd::run(&args),
        Some(Command::Controller(args)) => controller_cmd::run(&args),
        Some(Command::Sweep(args)) => sweep_cmd::run(&args),
        Some(Command::SweepPlot(args)) => sweep_plot_cmd::run(&args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Rust ignores SIGPIPE, so printing into a closed pipe (`poise analyze | head -3`)
/// would panic in `println!`. A command-line tool should end quietly instead, as
/// other Unix tools do: give SIGPIPE its default action back.
fn restore_default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to SIG_DFL at start-up, before any thread
    // exists, has no preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(test)]
mod readme {
    //! Every `poise` command line README.md shows parses with this CLI: a renamed
    //! flag or subcommand fails here before a reader meets it.

    use clap::Parser;

    use super::Cli;

    /// The `poise …` command lines of the README's `sh` blocks (`cargo run --release --`
    /// and `./target/release/poise` spelled as `poise`), comments and `&` dropped.
    fn command_lines() -> Vec<(usize, Vec<String>)> {
        let readme = include_str!("../README.md");
        let mut out = Vec::new();
        let mut in_sh = false;
        for (i, line) in readme.lines().enumerate() {
            if line.starts_with("```") {
                in_sh = !in_sh && line == "```sh";
                continue;
            }
            if !in_sh {
                continue;
            }
            let code = line
                .split(" #")
                .next()
                .unwrap_or("")
                .trim()
                .trim_end_matches('&')
                .trim();
            let rest = if let Some(rest) = code.strip_prefix("cargo run --release --") {
                rest
            } else if code == "cargo run --release" {
                ""
            } else if let Some(rest) = code.strip_prefix("poise ") {
                rest
            } else {
                continue;
            };
            let args = std::iter::once("poise".to_owned())
                .chain(rest.split_whitespace().map(str::to_owned))
                .collect();
            out.push((i + 1, args));
        }
        out
    }

    #[test]
    fn every_readme_command_line_parses() {
        let lines = command_lines();
        assert!(lines.len() >= 20, "found only {} command lines", lines.len());
        for (line, args) in lines {
            if let Err(e) = Cli::try_parse_from(&args) {
                panic!("README.md line {line}: `{}` does not parse:\n{e}", args.join(" "));
            }
        }
    }
}
