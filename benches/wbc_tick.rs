//! One whole-body QP tick on the Unitree G1 standing on both feet (target:
//! p99 ≤ 0.5 ms), for every backend (our dense IPM, Clarabel), split into its
//! three stages so the report says what the time is made of: `prepare`
//! (dynamics, Jacobians, the elimination of q̈, filling the QP in place), the
//! backend's `solve`, and `finish` (reading the solution, task errors).
//!
//!   cargo bench --bench wbc_tick
//!   cargo bench --bench wbc_tick -- --ticks 5000 --solver ipm

use std::time::Instant;

use nalgebra::{DVector, Vector3};
use poise_rbd::{neutral, BaseKind, Data, Model};
use poise_wbc::{WbcConfig, WbcReference, WbcSolver, WholeBodyController};

fn g1() -> Model {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/rbd/robots/g1_29dof_rev_1_0.urdf");
    Model::from_urdf(path, BaseKind::Floating).expect("vendored G1 URDF")
}

/// Bent knees with flat feet, base at 0.75 m, a small generic velocity (as the tests).
fn state(model: &Model) -> (DVector<f64>, DVector<f64>) {
    let mut q = neutral(model);
    q[2] = 0.75;
    for side in ["left", "right"] {
        for (j, a) in [("hip_pitch", -0.3), ("knee", 0.6), ("ankle_pitch", -0.3)] {
            let id = model.joint_id(&format!("{side}_{j}_joint")).expect("G1 joint");
            q[model.joints[id].idx_q] = a;
        }
    }
    let v = DVector::from_fn(model.nv, |i, _| 0.05 * (i as f64 * 0.7).sin());
    (q, v)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    // `cargo bench` passes `--bench`; only `--ticks N` is ours.
    let args: Vec<String> = std::env::args().collect();
    let ticks = args
        .iter()
        .position(|a| a == "--ticks")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000usize);
    let only: Option<WbcSolver> = args
        .iter()
        .position(|a| a == "--solver")
        .and_then(|i| args.get(i + 1))
        .map(|v| v.parse().expect("--solver ipm|clarabel"));
    let model = g1();
    let (q, v) = state(&model);
    for solver in WbcSolver::ALL.into_iter().filter(|s| only.is_none_or(|o| o == *s)) {
        let mut data = Data::new(&model);
        let cfg = WbcConfig::default().solver(solver);
        let mut ctl = WholeBodyController::new(model.clone(), cfg).expect("G1 WBC");
        let mut reference = WbcReference::hold(&ctl, &mut data, &q, &v).expect("reference");
        let (mut total, mut prep, mut solve, mut fin, mut iters) = (vec![], vec![], vec![], vec![], vec![]);
        // Ticks whose QP failed (the safe output was used): reported, not hidden.
        let mut failures = vec![];
        for k in 0..ticks + 100 {
            // A COM command that keeps changing, as the MPC's would.
            let s = k as f64 * 0.01;
            reference.com_acc = Vector3::new(0.3 * (2.0 * s).sin(), 0.2 * (1.3 * s).cos(), 0.0);
            let t0 = Instant::now();
            ctl.prepare(&mut data, &q, &v, &reference).expect("prepare");
            let t1 = Instant::now();
            ctl.solve_qp();
            let t2 = Instant::now();
            let out = ctl.finish(&mut data, &q, &v).expect("finish");
            let t3 = Instant::now();
            if !out.status.usable() {
                failures.push((k, out.status));
            }
            if k >= 100 {
                let us = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e6;
                total.push(us(t0, t3));
                prep.push(us(t0, t1));
                solve.push(us(t1, t2));
                fin.push(us(t2, t3));
                iters.push(out.iterations as f64);
            }
        }
        println!(
            "\nbackend {}: G1, both feet, {ticks} ticks after 100 warm-up, µs (iterations: count)",
            solver.label()
        );
        println!(
            "failed solves (safe output used): {} of {}{}",
            failures.len(),
            ticks + 100,
            failures
                .iter()
                .take(3)
                .map(|(k, s)| format!(", tick {k} {s:?}"))
                .collect::<String>()
        );
        println!("| stage | median | p99 | max |");
        println!("|---|---|---|---|");
        for (name, v) in [
            ("whole tick", &mut total),
            ("prepare (dynamics, elimination, fill)", &mut prep),
            ("solve", &mut solve),
            ("finish", &mut fin),
            ("iterations", &mut iters),
        ] {
            v.sort_by(f64::total_cmp);
            println!(
                "| {name} | {:.1} | {:.1} | {:.1} |",
                percentile(v, 0.5),
                percentile(v, 0.99),
                v[v.len() - 1]
            );
        }
    }
}
