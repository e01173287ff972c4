//! Criterion benchmarks of one MPC tick: every formulation at N = 100,
//! 250 and 500 for each backend, on an unconstrained-feasible tick (the fast path)
//! and on a tick with active constraints (the state just after a 0.5 m/s² push in
//! walk-10s, where the fast path is rejected); and the 100 s plan.
//!
//!   cargo bench --bench mpc_tick            # everything
//!   cargo bench --bench mpc_tick -- D/250   # a filter

mod common;

use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use poise::mpc::{
    self, BackendKind, CommandSource, FootstepPlan, Formulation, Measurement, Mpc, MpcConfig, Output, PlannerConfig,
};

const HORIZONS: [usize; 3] = [100, 250, 500];

fn objective(f: Formulation) -> Output {
    if matches!(f, Formulation::A | Formulation::B) {
        Output::Cp
    } else {
        Output::Cop
    }
}

/// The first tick at or after the push whose QP has active constraints, found with
/// the configured controller itself; `None` in the tick's place if no tick of the
/// recorded push has any (C and D' tracking the COP never look at the COM).
fn hard_tick(config: MpcConfig) -> (Option<usize>, Measurement) {
    let push_at = 2.40;
    let seq = common::record(config, 4.0, |t| common::impulse(t, push_at, 0.5));
    let tl = common::timeline(&config, 4.0);
    let mut probe = Mpc::new(config.fast_path(true)).expect("valid config");
    let start = (push_at / config.params.dt).round() as usize + 5;
    for (k, m) in seq.iter().enumerate().skip(start) {
        let cmd = probe
            .step(m, &common::preview(&tl, config.objective, k, config.params.n))
            .expect("valid");
        if cmd.source != CommandSource::FastPath {
            return (Some(k), *m);
        }
    }
    (None, seq[start])
}

fn bench_ticks(c: &mut Criterion) {
    for kind in BackendKind::ALL {
        let mut group = c.benchmark_group(format!("tick/{}", kind.label()));
        let slow = kind != BackendKind::Riccati;
        group.sample_size(if slow { 10 } else { 50 });
        group.measurement_time(Duration::from_secs(if slow { 6 } else { 3 }));
        group.warm_up_time(Duration::from_millis(500));
        for f in Formulation::ALL {
            for n in HORIZONS {
                if kind.is_condensed() && n > 250 {
                    continue; // dense Clarabel at N = 500 takes seconds per solve
                }
                let config = MpcConfig::default()
                    .formulation(f)
                    .objective(objective(f))
                    .horizon(n)
                    .backend(kind);
                if kind == BackendKind::DualActiveSet && Mpc::new(config).is_err() {
                    continue; // H not numerically positive definite (A, B)
                }
                let tl = common::timeline(&config, 4.0);
                // Unconstrained-feasible: at rest in the initial double support.
                let mut mpc = Mpc::new(config).expect("valid config");
                let rest = Measurement::default();
                let pv = common::preview(&tl, config.objective, 0, n);
                if kind == BackendKind::Riccati {
                    // Named by what the tick did: at rest every formulation's unconstrained
                    // optimum should be feasible (the fast path), but the label is measured.
                    let source = mpc.step(&rest, &pv).map(|c| c.source);
                    let case = if source == Ok(CommandSource::FastPath) {
                        "fast-path"
                    } else {
                        "at-rest-solver"
                    };
                    group.bench_function(BenchmarkId::new(format!("{}/{case}", f.label()), n), |b| {
                        b.iter(|| mpc.step(&rest, &pv).map(|c| c.u0))
                    });
                }
                // Active constraints, the solver forced (fast path off, so the time is the solve).
                let (found, state) = hard_tick(config);
                let start = (2.40 / config.params.dt).round() as usize + 5;
                let k = found.unwrap_or(start);
                let case = if found.is_some() {
                    "constrained"
                } else {
                    "after-push-unconstrained"
                };
                // Reset before each solve: the same QP again would otherwise start from its
                // own active set (the Riccati IPM's warm active set); consecutive ticks of
                // a closed loop are in `tick_latency`.
                let mut mpc = Mpc::new(config.fast_path(false)).expect("valid config");
                let pv = common::preview(&tl, config.objective, k, n);
                group.bench_function(BenchmarkId::new(format!("{}/{case}", f.label()), n), |b| {
                    b.iter(|| {
                        mpc.reset();
                        mpc.step(&state, &pv).map(|c| c.u0)
                    })
                });
            }
        }
        group.finish();
    }
}

fn bench_plan(c: &mut Criterion) {
    let mut group = c.benchmark_group("plan");
    group.sample_size(10);
    for duration in [10.0, 100.0] {
        let steps = FootstepPlan::walking_for(duration);
        let config = PlannerConfig {
            duration,
            objective: Output::Cp,
            ..PlannerConfig::default()
        };
        group.bench_function(BenchmarkId::new("D-cp/riccati", format!("{duration}s")), |b| {
            b.iter(|| mpc::plan(&steps, &config).map(|p| p.iterations))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_ticks, bench_plan);
criterion_main!(benches);
