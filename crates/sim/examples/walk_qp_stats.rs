//! Per-QP statistics of the MPC inside a G1 walk: how many of each axis's QPs needed
//! the solver, their IPM iterations (histogram) and solve times (the sum of a QP's
//! slices when the stack spreads it over WBC ticks).
//!
//! ```text
//! cargo run --release -p poise-sim --example walk_qp_stats -- [SCENARIO] [N|whole]
//! ```
//! SCENARIO defaults to g1-walk; the second argument is the stack's MPC iterations per
//! WBC tick (default 3).

use poise_humanoid::WalkingController;
use poise_sim::humanoid::{run_walk, HumanoidScenario, WalkConfig, WalkObserver};
use poise_sim::multibody::MultibodyPlant;

/// Collects every finished QP of each axis as (iterations, solve time µs).
#[derive(Default)]
struct QpLog {
    last: [Option<(u32, f64)>; 2],
    qps: [Vec<(u32, f64)>; 2],
}

impl WalkObserver for QpLog {
    fn on_step(&mut self, _plant: &MultibodyPlant, controller: &WalkingController) {
        for (axis, c) in controller.stack().mpc_commands().iter().enumerate() {
            // A new command shows as a new (iterations, time) pair; the solve time of
            // two QPs is never bit-identical in practice.
            let key = (c.iterations, c.solve_time_us);
            if c.solve_time_us > 0.0 && self.last[axis] != Some(key) {
                self.last[axis] = Some(key);
                self.qps[axis].push(key);
            }
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "g1-walk".into());
    let scenario = HumanoidScenario::preset(&name).ok_or_else(|| format!("unknown scenario `{name}`"))?;
    let mut config = WalkConfig::new(scenario);
    if let Some(slice) = args.next() {
        config.mpc_iterations_per_tick = if slice == "whole" { None } else { Some(slice.parse()?) };
    }
    let mut log = QpLog::default();
    let result = run_walk(&config, &mut log)?;
    println!(
        "{name}: {} after {:.2} s; MPC iterations per WBC tick: {:?}",
        if result.survived() { "survived" } else { "FELL" },
        result.duration,
        config.mpc_iterations_per_tick
    );
    for (axis, qps) in log.qps.iter().enumerate() {
        let solved: Vec<_> = qps.iter().filter(|q| q.0 > 0).collect();
        let mut times: Vec<f64> = qps.iter().map(|q| q.1).collect();
        times.sort_by(f64::total_cmp);
        let pct = |p: f64| {
            times
                .get(((times.len() as f64 - 1.0) * p) as usize)
                .copied()
                .unwrap_or(f64::NAN)
        };
        let mut hist = std::collections::BTreeMap::new();
        for q in &solved {
            *hist.entry(q.0).or_insert(0) += 1;
        }
        let per_iteration = solved.iter().map(|q| q.1 / f64::from(q.0)).sum::<f64>() / solved.len().max(1) as f64;
        println!(
            "axis {}: {} QPs, {} needed the solver; solve µs median {:.0} / p99 {:.0} / max {:.0}; \
             {per_iteration:.0} µs per iteration on average",
            ["x", "y"][axis],
            qps.len(),
            solved.len(),
            pct(0.5),
            pct(0.99),
            pct(1.0)
        );
        println!("  iterations: count {hist:?}");
    }
    Ok(())
}
