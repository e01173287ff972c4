//! The `poise` command-line tool.
//!
//! Each subcommand is a thin layer over the library: it parses flags into the
//! library's config structs, runs, and prints or writes results. Errors surface as
//! one clear message and exit code 1, never as a panic.

mod analyze_cmd;
mod plan_cmd;
mod svg_plot;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "poise",
    version,
    about = "Model-predictive balance and walking control (LIPM formulation D)"
)]
#[command(arg_required_else_help = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Numerical study of every formulation over the horizon (paper Table II, Figs 4-5).
    Analyze(analyze_cmd::AnalyzeArgs),
    /// Plan the COM over a whole footstep plan with one long-horizon QP (DESIGN §6).
    Plan(plan_cmd::PlanArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Analyze(args) => analyze_cmd::run(&args),
        Command::Plan(args) => plan_cmd::run(&args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
