//! Criterion benchmark of one multibody-plant step (DESIGN §10): the Unitree
//! G1 (29 DoF, floating base) standing on flat ground on its 8 sole-corner contact
//! points, dt = 0.5 ms, under the PD standing posture (the PD torque, ~30 multiply-
//! adds, is computed inside the timed loop so the robot keeps standing however many
//! iterations criterion runs). The MuJoCo peer is `benches/plant_peers.py`
//! (`scripts/bench_plant.sh` runs both).
//!
//!   cargo bench --bench plant_step
//!
//! After criterion, the same loop is timed step by step (`Instant` around each
//! step, 20 000 steps) for the median and p99 of the per-step distribution.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use poise_humanoid::PdPosture;
use poise_sim::multibody::{ContactGeometry, MultibodyPlant, PlantConfig, Robot, Terrain};

/// G1 dropped from 2 cm and settled for 1 s, with its posture controller.
fn standing_g1() -> (MultibodyPlant, PdPosture, Vec<f64>) {
    let model = Robot::G1.model().expect("vendored G1 URDF");
    let q = Robot::G1.standing(&model);
    let pd = PdPosture::new(&model, q.clone());
    let mut plant = MultibodyPlant::new(
        model,
        &ContactGeometry::of(Robot::G1),
        Terrain::flat(),
        &PlantConfig::default(),
    )
    .expect("valid plant");
    plant.reset_above_terrain(&q, 0.02).expect("valid state");
    let mut tau = vec![0.0; plant.actuated()];
    for _ in 0..2000 {
        pd.torque(plant.q(), plant.v(), &mut tau);
        plant.step(&tau).expect("settles");
    }
    assert_eq!(
        plant.contacts().iter().filter(|c| c.in_contact).count(),
        8,
        "standing on 8 points"
    );
    (plant, pd, tau)
}

fn bench_plant(c: &mut Criterion) {
    let (mut plant, pd, mut tau) = standing_g1();
    let mut group = c.benchmark_group("plant/g1-standing-8pt");
    group.sample_size(100);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    group.bench_function("step", |b| {
        b.iter(|| {
            pd.torque(plant.q(), plant.v(), &mut tau);
            plant.step(black_box(&tau)).expect("valid step");
        })
    });
    // Its largest part: the forward dynamics with the contact forces, alone.
    let model = plant.model().clone();
    let mut data = poise_rbd::Data::new(&model);
    let tau_full = nalgebra::DVector::from_fn(model.nv, |i, _| if i < 6 { 0.0 } else { tau[i - 6] });
    let mut fext = vec![poise_rbd::Force::zeros(); model.njoints()];
    for c in plant.contacts() {
        // Any representative per-joint forces: the foot joints carry the contacts.
        fext[model.njoints() - 1] += poise_rbd::spatial::join(&c.force, &nalgebra::Vector3::zeros());
    }
    let (q, v) = (plant.q().clone(), plant.v().clone());
    group.bench_function("aba_with_forces", |b| {
        b.iter(|| {
            poise_rbd::aba_with_forces(&model, &mut data, black_box(&q), black_box(&v), &tau_full, &fext)
                .expect("valid");
        })
    });
    group.finish();

    // Per-step distribution on a fresh standing robot.
    let (mut plant, pd, mut tau) = standing_g1();
    let n = 20_000;
    let mut times = Vec::with_capacity(n);
    for _ in 0..n {
        pd.torque(plant.q(), plant.v(), &mut tau);
        let t0 = Instant::now();
        plant.step(black_box(&tau)).expect("valid step");
        times.push(t0.elapsed().as_nanos() as f64 / 1000.0);
    }
    assert!(!plant.non_foot_contact(), "still standing after the timed steps");
    times.sort_by(f64::total_cmp);
    let pct = |p: f64| times[((n - 1) as f64 * p).round() as usize];
    println!(
        "plant/g1-standing-8pt/step per-step: median {:.2} µs, p99 {:.2} µs, max {:.2} µs over {n} steps",
        pct(0.5),
        pct(0.99),
        times[n - 1]
    );
}

criterion_group!(benches, bench_plant);
criterion_main!(benches);
