//! Per-tick latency of the footstep-adapting controller (DESIGN §14), both axes.
//!
//! Runs walk-10s-2d in closed loop (exact LIPM plant at 1 kHz, 100 Hz MPC, N = 250)
//! with `SteppingLipmController`: formulation D with the next two footsteps of each
//! axis as QP decision variables (stage state 6, input 3), solved by the Riccati IPM.
//! The time of a tick is the controller's whole work for both axes: landing commits,
//! the plan's horizon and owners, the reach boxes, the QP fill and the solve (the
//! runner's `tick_times_us`). The same runs with fixed footsteps (`LipmController`,
//! Riccati, stage state 4, input 1) are timed alongside.
//!
//!   cargo bench --bench stepping_tick

use poise::humanoid::{LipmConfig, SteppingLipmConfig};
use poise::mpc::{BackendKind, Formulation, Output};
use poise::sim::{run, run_stepping, ConstraintMode, Disturbance, NoObserver, RunConfig, RunResult, Scenario, Scheme};

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let scenario = Scenario::walk_10s_2d();
    // 10 ms lateral kicks at 1.9 s, in the left foot's single support, toward the right
    // foot: 10 m/s² both controllers survive, 20 m/s² only the stepping one
    // (crates/sim/tests/stepping.rs); and a sagittal impulse both survive.
    let kick = |accel: f64| Disturbance::Impulse {
        start: 1.9,
        duration: 0.01,
        accel,
    };
    let pushes: [(&str, [Disturbance; 2]); 4] = [
        ("no push", [Disturbance::None, Disturbance::None]),
        ("lateral kick 0.1 m/s @1.90", [Disturbance::None, kick(-10.0)]),
        ("lateral kick 0.2 m/s @1.90", [Disturbance::None, kick(-20.0)]),
        (
            "impulse 1.5 m/s² @2.60 on x, lateral kick 0.1 m/s",
            [Disturbance::impulse(2.60, 1.5), kick(-10.0)],
        ),
    ];
    let repeats = 5;
    println!("| scenario | constraints | controller (both axes) | ticks | survived | solver ticks | median µs | p99 µs | max µs |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (name, push) in &pushes {
        for constraints in [ConstraintMode::Soft, ConstraintMode::Hard] {
            let lipm = LipmConfig {
                scheme: Scheme::Formulation(Formulation::D),
                objective: Output::Cop,
                constraints,
                backend: BackendKind::Riccati,
                ..LipmConfig::default()
            };
            let config = RunConfig::with_controller(lipm);
            for adaptive in [true, false] {
                let mut times = Vec::new();
                let mut survived = 0;
                let mut solver = 0;
                for _ in 0..repeats {
                    let r: RunResult = if adaptive {
                        run_stepping(
                            &scenario,
                            push,
                            &config,
                            &SteppingLipmConfig::default(),
                            &mut NoObserver,
                            None,
                        )
                    } else {
                        run(&scenario, push, &config, &mut NoObserver, None)
                    }
                    .expect("valid run");
                    survived += usize::from(r.survived());
                    solver += (0..r.t.len())
                        .filter(|&k| r.axes.iter().any(|a| a.iterations[k] > 0))
                        .count();
                    times.extend_from_slice(&r.tick_times_us);
                }
                times.sort_by(f64::total_cmp);
                let label = if adaptive {
                    "D/COP N=250 stepping (nx 6, nu 3)"
                } else {
                    "D/COP N=250 fixed footsteps (nx 4, nu 1)"
                };
                println!(
                    "| {name} | {} | {label} | {} | {survived}/{repeats} | {solver} | {:.1} | {:.1} | {:.1} |",
                    constraints.label(),
                    times.len(),
                    percentile(&times, 0.5),
                    percentile(&times, 0.99),
                    times.last().copied().unwrap_or(f64::NAN),
                );
            }
        }
    }
}
