//! Shared scenario code of the benchmarks: walk-10s closed loops recorded with the
//! exact LIPM plant (1 kHz) and the MPC (100 Hz), DESIGN §5.
#![allow(dead_code)]

use poise::mpc::{FootstepPlan, Measurement, Mpc, MpcConfig, Output, Preview, Timeline};
use poise::sim::LipmPlant;

/// Plant substeps per MPC tick (Tsim = 1 ms at T = 10 ms).
pub const SUBSTEPS: usize = 10;

pub fn timeline(config: &MpcConfig, seconds: f64) -> Timeline {
    let p = &config.params;
    let samples = (seconds / p.dt).round() as usize + p.n + 2;
    FootstepPlan::walk_10s().sample(p.dt, samples, p.omega())
}

pub fn preview<'a>(tl: &'a Timeline, objective: Output, k: usize, n: usize) -> Preview<'a> {
    let reference = if objective == Output::Cp {
        &tl.cp_ref[k + 1..k + 1 + n]
    } else {
        &tl.pref[k + 1..k + 1 + n]
    };
    Preview {
        reference,
        pmin: &tl.pmin[k + 1..k + 1 + n],
        pmax: &tl.pmax[k + 1..k + 1 + n],
    }
}

/// An impulse of `accel` m/s² over [start, start + 0.05).
pub fn impulse(t: f64, start: f64, accel: f64) -> f64 {
    if t >= start - 1e-9 && t < start + 0.05 - 1e-9 {
        accel
    } else {
        0.0
    }
}

/// Runs walk-10s in closed loop with `push(t)` and returns the measurement of every tick.
pub fn record(config: MpcConfig, seconds: f64, push: impl Fn(f64) -> f64) -> Vec<Measurement> {
    let tl = timeline(&config, seconds);
    let mut mpc = Mpc::new(config).expect("valid config");
    let mut plant = LipmPlant::new(&config.params, config.pd_max);
    let dt = config.params.dt;
    let h = dt / SUBSTEPS as f64;
    let ticks = (seconds / dt).round() as usize;
    let mut out = Vec::with_capacity(ticks);
    for k in 0..ticks {
        let t = k as f64 * dt;
        let m = plant.measure(push(t));
        out.push(m);
        let cmd = mpc
            .step(&m, &preview(&tl, config.objective, k, config.params.n))
            .expect("valid inputs");
        let pd = plant.saturate(cmd.cop_rate);
        for s in 0..SUBSTEPS {
            plant.advance(pd, push(t + s as f64 * h), h);
        }
    }
    out
}
