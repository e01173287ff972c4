//! Criterion benchmarks of the rigid-body algorithms of poise-rbd, one
//! call each on the Unitree G1 (29 DoF) with a floating base (nq = 36, nv = 35) at
//! a fixed random configuration, velocity, acceleration and torque. The Pinocchio
//! peer numbers come from `benches/rbd_peers.py` (`scripts/bench_rbd.sh`).
//!
//!   cargo bench --bench rbd            # everything
//!   cargo bench --bench rbd -- rnea    # a filter

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DVector;
use poise_rbd::{
    aba, centroidal_map, compute_joint_jacobians, crba, frame_jacobian, jacobian_center_of_mass, nonlinear_effects,
    random_configuration, rnea, BaseKind, Data, Model, ReferenceFrame,
};

const G1: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/crates/rbd/robots/g1_29dof_rev_1_0.urdf");

/// Deterministic N(0, 1)-ish entries (sum of uniforms), so every run times the same input.
fn noise(n: usize, seed: u64) -> DVector<f64> {
    let mut s = seed;
    let mut u = move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    DVector::from_fn(n, |_, _| (0..12).map(|_| u()).sum::<f64>() - 6.0)
}

fn bench_rbd(c: &mut Criterion) {
    let model = Model::from_urdf(G1, BaseKind::Floating).expect("vendored G1 URDF");
    let mut data = Data::new(&model);
    let mut q = DVector::zeros(model.nq);
    random_configuration(&model, 1, &mut q).expect("sized");
    let (v, a, tau) = (noise(model.nv, 2), noise(model.nv, 3), noise(model.nv, 4));
    let foot = model.frame_id("left_ankle_roll_link").expect("G1 foot frame");
    let mut jac = nalgebra::DMatrix::zeros(6, model.nv);

    let mut group = c.benchmark_group("rbd/g1-floating");
    group.sample_size(100);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(2));
    group.bench_function("rnea", |b| {
        b.iter(|| {
            rnea(&model, &mut data, black_box(&q), black_box(&v), black_box(&a)).expect("valid");
        })
    });
    group.bench_function("crba", |b| {
        b.iter(|| {
            crba(&model, &mut data, black_box(&q)).expect("valid");
        })
    });
    group.bench_function("aba", |b| {
        b.iter(|| {
            aba(&model, &mut data, black_box(&q), black_box(&v), black_box(&tau)).expect("valid");
        })
    });
    group.bench_function("nonlinear_effects", |b| {
        b.iter(|| {
            nonlinear_effects(&model, &mut data, black_box(&q), black_box(&v)).expect("valid");
        })
    });
    group.bench_function("com_jacobian", |b| {
        b.iter(|| {
            jacobian_center_of_mass(&model, &mut data, black_box(&q)).expect("valid");
        })
    });
    group.bench_function("centroidal_map", |b| {
        b.iter(|| {
            centroidal_map(&model, &mut data, black_box(&q)).expect("valid");
        })
    });
    group.bench_function("frame_jacobian", |b| {
        b.iter(|| {
            compute_joint_jacobians(&model, &mut data, black_box(&q)).expect("valid");
            frame_jacobian(&model, &data, foot, ReferenceFrame::LocalWorldAligned, &mut jac).expect("valid");
        })
    });
    group.finish();
}

criterion_group!(benches, bench_rbd);
criterion_main!(benches);
