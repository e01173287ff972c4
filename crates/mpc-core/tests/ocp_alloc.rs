//! `RiccatiIpm::solve` and `DualActiveSet::solve` perform no heap allocation (DESIGN §9),
//! on every path: converged, fast path, soft rows (saturated multipliers included),
//! warm starts, infeasible (found early or by the certificate), bad input, bounds
//! switching between finite and infinite, compile-time and run-time kernel sizes.
//!
//! The counting allocator (`tests/support/counting_allocator.rs`) only counts on the
//! thread that runs the measured closure, so the test harness's own threads do not
//! disturb it.

mod ocp_support;

use ocp_support::*;
use poise_mpc_core::{DasSettings, DualActiveSet, QpBackend, QpStatus, WarmStart};
use poise_mpc_core::{IpmSettings, OcpQp, RiccatiIpm};

#[global_allocator]
static ALLOCATOR: poise_test_support::CountingAllocator = poise_test_support::CountingAllocator;
use poise_test_support::allocations_in as count;

#[test]
fn riccati_solve_never_allocates() {
    // The counter works.
    let (_, n) = count(|| vec![1.0f64; 3]);
    assert!(n >= 1);

    let mut rng = Rng::new(17);
    // LIPM D, N = 250 (compile-time kernels), with hard and soft rows.
    let mut case = LipmCase::new(Variant::D, 250);
    case.phase = 13;
    let base = lipm_qp(&case).qp;
    let mut soft_case = case;
    soft_case.soft_cop = 1e3;
    soft_case.soft_rate = 1e3;
    let soft_base = lipm_qp(&soft_case).qp;

    // Every per-tick variant, prepared before counting.
    let mut hard_ticks: Vec<(OcpQp, &str)> = Vec::new();
    for (phase, pushed) in [(13, false), (13, true), (20, true), (37, false)] {
        let mut qp = base.clone();
        qp.x0 = walking_state(Variant::D, phase, &mut rng, pushed);
        hard_ticks.push((qp, "walking"));
    }
    let mut qp = base.clone();
    qp.x0 = lipm_state(Variant::D, 0.3, 0.0, 0.0, 0.0);
    hard_ticks.push((qp, "infeasible: cop beyond rate limit"));
    let mut qp = hard_ticks[0].0.clone();
    qp.lower[(0, 40)] = 1.0;
    qp.upper[(0, 40)] = -1.0;
    hard_ticks.push((qp, "infeasible: crossed bounds"));
    let mut qp = hard_ticks[0].0.clone();
    qp.x0[0] = f64::NAN;
    hard_ticks.push((qp, "NaN x0"));
    let mut qp = hard_ticks[1].0.clone();
    for k in 50..120 {
        qp.lower[(0, k)] = f64::NEG_INFINITY;
        qp.upper[(1, k)] = f64::INFINITY;
    }
    hard_ticks.push((qp, "bounds switched to infinite"));
    hard_ticks.push((unbounded(hard_ticks[0].0.clone()), "unconstrained (fast path)"));
    let wrong = lipm_qp(&LipmCase::new(Variant::D, 100)).qp;
    hard_ticks.push((wrong, "wrong size"));

    let mut soft_ticks: Vec<(OcpQp, &str)> = Vec::new();
    for (phase, pushed) in [(13, true), (5, false)] {
        let mut qp = soft_base.clone();
        qp.x0 = walking_state(Variant::D, phase, &mut rng, pushed);
        soft_ticks.push((qp, "soft walking"));
    }
    let mut qp = soft_base.clone();
    qp.x0 = lipm_state(Variant::D, 0.3, 0.0, 0.0, 0.0);
    soft_ticks.push((qp, "soft, infeasible as hard"));

    // Run-time-size kernels (nu = 2) and workspace temporaries (nx = 9).
    let generic_a = random_qp(&mut rng, 3, 2, 40, 2, 1);
    let generic_b = random_qp(&mut rng, 9, 2, 30, 2, 1);

    let mut hard = RiccatiIpm::new(&base, IpmSettings::default()).unwrap();
    let mut warm = RiccatiIpm::new(&base, IpmSettings::default().warm_start(true)).unwrap();
    let mut soft = RiccatiIpm::new(&soft_base, IpmSettings::default()).unwrap();
    let mut ga = RiccatiIpm::new(&generic_a, IpmSettings::default()).unwrap();
    let mut gb = RiccatiIpm::new(&generic_b, IpmSettings::default()).unwrap();

    // Statuses go to a preallocated buffer: pushing within capacity does not allocate.
    let mut seen = Vec::with_capacity(1000);
    let (_, allocations) = count(|| {
        for _ in 0..5 {
            for (qp, _) in &hard_ticks {
                seen.push(hard.solve(qp).status);
                seen.push(warm.solve(qp).status);
            }
            for (qp, _) in &soft_ticks {
                seen.push(soft.solve(qp).status);
            }
            seen.push(ga.solve(&generic_a).status);
            seen.push(gb.solve(&generic_b).status);
        }
    });
    assert_eq!(allocations, 0, "solve allocated {allocations} times");
    assert!(seen.len() <= 1000);
    // The paths really were exercised.
    for want in [
        QpStatus::Solved,
        QpStatus::FastPath,
        QpStatus::PrimalInfeasible,
        QpStatus::NumericalError,
    ] {
        assert!(seen.contains(&want), "no {want:?} among {seen:?}");
    }
    // Each kind of tick ends as expected (the last round's statuses).
    for (qp, label) in hard_ticks.iter().chain(&soft_ticks) {
        let status = if label.starts_with("soft") {
            soft.solve(qp).status
        } else {
            hard.solve(qp).status
        };
        let ok = match *label {
            l if l.starts_with("infeasible") => status == QpStatus::PrimalInfeasible,
            "NaN x0" | "wrong size" => status == QpStatus::NumericalError,
            "unconstrained (fast path)" => status == QpStatus::FastPath,
            // A push the plan cannot absorb is infeasible; either way not an error.
            "walking" => status.is_optimal() || status == QpStatus::PrimalInfeasible,
            _ => status.is_optimal(),
        };
        assert!(ok, "{label}: {status:?}");
    }
}

#[test]
fn dual_active_set_solve_never_allocates() {
    let mut rng = Rng::new(23);
    let mut case = LipmCase::new(Variant::D, 250);
    case.phase = 13;
    let base = lipm_qp(&case).qp;
    let mut soft_case = case;
    soft_case.soft_cop = 0.05; // small: rows saturate
    let soft_base = lipm_qp(&soft_case).qp;
    let mut ticks: Vec<(OcpQp, &str)> = Vec::new();
    for (phase, pushed) in [(13, false), (13, true), (20, true), (37, false), (21, true)] {
        let mut qp = base.clone();
        qp.x0 = walking_state(Variant::D, phase, &mut rng, pushed);
        ticks.push((qp, "walking"));
    }
    let mut qp = base.clone();
    qp.x0 = lipm_state(Variant::D, 0.3, 0.0, 0.0, 0.0);
    ticks.push((qp, "infeasible: cop beyond rate limit"));
    let mut qp = ticks[0].0.clone();
    qp.lower[(0, 40)] = 1.0;
    qp.upper[(0, 40)] = -1.0;
    ticks.push((qp, "infeasible: crossed bounds"));
    let mut qp = ticks[0].0.clone();
    qp.x0[0] = f64::NAN;
    ticks.push((qp, "NaN x0"));
    ticks.push((unbounded(ticks[1].0.clone()), "unconstrained"));
    ticks.push((lipm_qp(&LipmCase::new(Variant::D, 100)).qp, "wrong size"));
    let mut soft_ticks = Vec::new();
    for (phase, pushed) in [(13, true), (5, false)] {
        let mut qp = soft_base.clone();
        qp.x0 = walking_state(Variant::D, phase, &mut rng, pushed);
        soft_ticks.push(qp);
    }
    let mut qp = soft_base.clone();
    qp.x0 = lipm_state(Variant::D, 0.3, 0.0, 0.0, 0.0);
    soft_ticks.push(qp);
    let mut qp = soft_ticks[0].clone();
    qp.lower[(0, 40)] = 1.0;
    qp.upper[(0, 40)] = -1.0;
    soft_ticks.push(qp);
    let generic = random_qp(&mut rng, 3, 2, 40, 2, 1);

    let mut solvers: Vec<DualActiveSet> = [WarmStart::Off, WarmStart::Shifted, WarmStart::Unshifted]
        .into_iter()
        .map(|w| DualActiveSet::new(&base, DasSettings::default().warm_start(w)).unwrap())
        .collect();
    let mut soft = DualActiveSet::new(&soft_base, DasSettings::default()).unwrap();
    let mut gen = DualActiveSet::new(&generic, DasSettings::default()).unwrap();
    let mut capped = DualActiveSet::new(&base, DasSettings::default().max_iter(3)).unwrap();

    let mut seen = Vec::with_capacity(1000);
    let (_, allocations) = count(|| {
        for _ in 0..3 {
            for (qp, _) in &ticks {
                for s in solvers.iter_mut() {
                    seen.push(s.solve(qp).status);
                }
                seen.push(capped.solve(qp).status);
            }
            for qp in &soft_ticks {
                seen.push(soft.solve(qp).status);
            }
            seen.push(gen.solve(&generic).status);
        }
    });
    assert_eq!(allocations, 0, "solve allocated {allocations} times");
    for want in [
        QpStatus::Solved,
        QpStatus::FastPath,
        QpStatus::PrimalInfeasible,
        QpStatus::NumericalError,
        QpStatus::MaxIterations,
    ] {
        assert!(seen.contains(&want), "no {want:?} among {seen:?}");
    }
    for qp in &soft_ticks {
        assert!(soft.solve(qp).status.is_optimal());
    }
}
