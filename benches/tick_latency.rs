//! Per-tick latency over recorded closed-loop sequences.
//!
//! Records walk-10s closed loops (exact LIPM plant at 1 kHz, D/COP MPC at 100 Hz)
//! under pushes, then replays the recorded measurements through fresh controllers
//! of each backend and times every tick. "Both axes" steps two independent
//! controllers per tick (the y axis replays the same sequence: same QP sizes and
//! the same constraint activity), as a biped runs them.
//!
//!   cargo bench --bench tick_latency

mod common;

use std::time::Instant;

use poise::mpc::{BackendKind, CommandSource, Formulation, Mpc, MpcConfig, Output, TwoAxisMpc, TwoAxisSettings};

struct Stats {
    label: String,
    ticks: usize,
    solver_ticks: usize,
    all: Vec<f64>,
    constrained: Vec<f64>,
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i]
}

/// How the two axes are stepped.
#[derive(Clone, Copy, PartialEq)]
enum Axes {
    /// Two `Mpc`s, one after the other on this thread.
    Sequential,
    /// `TwoAxisMpc`: y on its worker thread while x runs here.
    TwoThreads,
}

fn replay(label: String, config: MpcConfig, axes: Axes, push: &dyn Fn(f64) -> f64, repeats: usize) -> Stats {
    let seconds = 10.0;
    let seq = common::record(
        MpcConfig {
            backend: BackendKind::Riccati,
            ..config
        },
        seconds,
        push,
    );
    let tl = common::timeline(&config, seconds);
    let n = config.params.n;
    let mut all = Vec::new();
    let mut constrained = Vec::new();
    let mut solver_ticks = 0;
    for _ in 0..repeats {
        let mut x_axis = Mpc::new(config).expect("valid config");
        let mut y_axis = Mpc::new(config).expect("valid config");
        let mut pair = (axes == Axes::TwoThreads)
            .then(|| TwoAxisMpc::symmetric(config, TwoAxisSettings::default()).expect("valid config"));
        for (k, m) in seq.iter().enumerate() {
            let pv = common::preview(&tl, config.objective, k, n);
            let started = Instant::now();
            let (sx, sy) = if let Some(pair) = &mut pair {
                let cmds = pair.step(m, &pv, m, &pv);
                (cmds.x.map(|c| c.source).ok(), cmds.y.map(|c| c.source).ok())
            } else {
                let sx = x_axis.step(m, &pv).map(|c| c.source).ok();
                (sx, y_axis.step(m, &pv).map(|c| c.source).ok())
            };
            let us = started.elapsed().as_secs_f64() * 1e6;
            all.push(us);
            if sx.is_some_and(|s| s != CommandSource::FastPath) || sy.is_some_and(|s| s != CommandSource::FastPath) {
                constrained.push(us);
                solver_ticks += 1;
            }
        }
    }
    all.sort_by(f64::total_cmp);
    constrained.sort_by(f64::total_cmp);
    Stats {
        label,
        ticks: seq.len() * repeats,
        solver_ticks,
        all,
        constrained,
    }
}

/// An external acceleration profile a_ext(t).
type Push = Box<dyn Fn(f64) -> f64>;

fn main() {
    // `cargo bench` passes --bench; accept and ignore harness flags.
    let scenarios: [(&str, Push); 3] = [
        ("no push", Box::new(|_| 0.0)),
        ("impulse 0.5 m/s2 @2.40", Box::new(|t| common::impulse(t, 2.40, 0.5))),
        (
            "impulses 1.0 m/s2 @2.40,2.60,2.80",
            Box::new(|t| common::impulse(t, 2.40, 1.0) + common::impulse(t, 2.60, 1.0) + common::impulse(t, 2.80, 1.0)),
        ),
    ];
    println!("| scenario | controller (both axes) | ticks | ticks with solver | median µs | p99 µs | max µs | constrained median µs | constrained p99 µs |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (name, push) in &scenarios {
        for (backend, axes, repeats) in [
            (BackendKind::Riccati, Axes::Sequential, 5),
            (BackendKind::Riccati, Axes::TwoThreads, 5),
            (BackendKind::ClarabelSparse, Axes::Sequential, 1),
            (BackendKind::ClarabelCondensed, Axes::Sequential, 1),
            (BackendKind::DualActiveSet, Axes::Sequential, 1),
        ] {
            if backend == BackendKind::ClarabelCondensed && *name != "impulse 0.5 m/s2 @2.40" {
                continue; // ~0.1-1 s per solve: one scenario is enough to show it
            }
            let config = MpcConfig::default()
                .formulation(Formulation::D)
                .objective(Output::Cop)
                .backend(backend);
            let threads = if axes == Axes::TwoThreads { ", two threads" } else { "" };
            let s = replay(
                format!("D/COP N=250 {}{threads}", backend.label()),
                config,
                axes,
                push.as_ref(),
                repeats,
            );
            println!(
                "| {name} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
                s.label,
                s.ticks,
                s.solver_ticks,
                percentile(&s.all, 0.5),
                percentile(&s.all, 0.99),
                s.all.last().copied().unwrap_or(f64::NAN),
                percentile(&s.constrained, 0.5),
                percentile(&s.constrained, 0.99),
            );
        }
    }
}
