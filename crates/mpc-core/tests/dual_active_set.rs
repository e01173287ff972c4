//! `DualActiveSet` (condensed, Goldfarb–Idnani) against `ClarabelSparse` (the
//! reference) and dense KKT solves, on infeasible, soft and bad inputs, and warm-started.
//!
//! The instances are those of `riccati_ipm.rs` (`ocp_support`).

mod ocp_support;

use nalgebra::DMatrix;
use ocp_support::against_clarabel::*;
use ocp_support::*;
use poise_mpc_core::{
    DasSettings, DualActiveSet, IpmSettings, OcpQp, OcpSetupError, QpBackend, QpStatus, RiccatiIpm, WarmStart,
};

fn ipm(qp: &OcpQp) -> RiccatiIpm {
    RiccatiIpm::new(qp, IpmSettings::default()).expect("riccati setup")
}

fn das(qp: &OcpQp) -> DualActiveSet {
    DualActiveSet::new(qp, DasSettings::default().warm_start(WarmStart::Off)).expect("dual active-set setup")
}

#[test]
fn dual_active_set_matches_clarabel_on_lipm_instances() {
    lipm_sweep_against_clarabel(das, OnInfeasible::Reported);
}

/// The dual active-set answer is the exact optimum on its active set (the dense KKT solve
/// with those sides as equalities), to ~1e-10: tighter than the Clarabel comparison.
#[test]
fn dual_active_set_matches_the_exact_active_set_solution() {
    exact_active_set_sweep(das, 1e-9, None);
}

#[test]
fn dual_active_set_matches_clarabel_on_random_generic_instances() {
    random_sweep_against_clarabel(
        das,
        &[(4, 1, 2, 1), (2, 1, 1, 1), (3, 2, 2, 1), (7, 1, 3, 2), (5, 3, 2, 0)],
    );
}

#[test]
fn dual_active_set_reports_infeasibility_early() {
    for variant in [Variant::D, Variant::C, Variant::E] {
        for (name, qp) in [
            ("cop beyond rate limit", cop_beyond_rate_limit(variant)),
            ("crossed bounds", crossed_bounds(variant)),
        ] {
            let info = das(&qp).solve(&qp);
            assert_eq!(info.status, QpStatus::PrimalInfeasible, "{variant:?} {name}: {info:?}");
            assert!(info.iterations < 200, "{variant:?} {name}: {info:?}");
        }
    }
}

/// Soft rows (exact L1 penalty as capped multipliers): infeasible-as-hard instances are
/// solved and agree with the slack formulation Clarabel solves; the slack is really
/// active (the penalty is paid); and a large weight reproduces the hard solution.
#[test]
fn dual_active_set_soft_rows_are_exact() {
    for variant in [Variant::D, Variant::C, Variant::D5] {
        for (name, qp) in [
            ("cop beyond rate limit", cop_beyond_rate_limit(variant)),
            ("crossed bounds", crossed_bounds(variant)),
        ] {
            for rho in [1e3, 5.0] {
                let qp = soften(qp.clone(), rho);
                let label = format!("das soft {rho} {variant:?} {name}");
                let (a, b, _) = compare(&mut das(&qp), &qp, &label);
                assert_eq!((a, b), (QpStatus::Solved, QpStatus::Solved), "{label}");
                let mut s = das(&qp);
                s.solve(&qp);
                let hard_violation = soft_violation(&qp, s.states(), s.inputs());
                assert!(hard_violation > 1e-4, "{label}: no slack active ({hard_violation:e})");
            }
        }
    }
    let mut rng = Rng::new(4);
    let mut hard = lipm_qp(&LipmCase::new(Variant::D, 100)).qp;
    hard.x0 = walking_state(Variant::D, 0, &mut rng, false);
    let soft = soften(hard.clone(), 1e3);
    let mut a = das(&hard);
    let mut b = das(&soft);
    assert!(a.solve(&hard).status.is_optimal() && b.solve(&soft).status.is_optimal());
    assert_close(b.inputs(), a.inputs(), "exact penalty");
    // Soft walking instances with pushes (some rows saturate at small weights).
    for (phase, pushed, rho) in [(13, true, 0.05), (31, true, 1e3), (26, false, 0.01)] {
        let mut case = LipmCase::new(Variant::D, 150);
        case.phase = phase;
        case.soft_cop = rho;
        let mut qp = lipm_qp(&case).qp;
        qp.x0 = walking_state(Variant::D, phase, &mut rng, pushed);
        let label = format!("das soft walking phase {phase} rho {rho}");
        let (a, b, _) = compare(&mut das(&qp), &qp, &label);
        assert!(a.is_optimal() && b.is_optimal(), "{label}: {a:?} / {b:?}");
    }
}

/// Largest violation of any row, soft ones included (the largest active slack).
fn soft_violation(qp: &OcpQp, states: &DMatrix<f64>, inputs: &DMatrix<f64>) -> f64 {
    let mut hard = qp.clone();
    hard.soft_weight.fill(0.0);
    hard.soft_weight_terminal.fill(0.0);
    hard.max_violation(states, inputs)
}

#[test]
fn dual_active_set_recovers_after_bad_input_and_rejects_bad_setups() {
    let BadInputs {
        good,
        nan_x0,
        nan_bound,
        wrong_size,
        infeasible,
        ..
    } = bad_inputs();
    let mut fresh = das(&good);
    let want = fresh.solve(&good);
    assert!(want.status.is_optimal());
    let mut a = DualActiveSet::new(&good, DasSettings::default()).unwrap();
    for bad in [&nan_x0, &nan_bound, &wrong_size] {
        assert_eq!(a.solve(bad).status, QpStatus::NumericalError);
        assert!(a.inputs().iter().all(|v| v.is_nan()));
    }
    assert_eq!(a.solve(&infeasible).status, QpStatus::PrimalInfeasible);
    assert!(a.solve(&good).status.is_optimal());
    assert_close(a.inputs(), fresh.inputs(), "after bad input");
    // The cap is honoured.
    let mut capped = DualActiveSet::new(&good, DasSettings::default().max_iter(2)).unwrap();
    assert_eq!(capped.solve(&good).status, QpStatus::MaxIterations);
    // Settings and H are validated.
    for bad in [
        DasSettings::default().max_iter(0),
        DasSettings::default().primal_tol(0.0),
        DasSettings::default().dependency_tol(f64::NAN),
    ] {
        assert!(matches!(
            DualActiveSet::new(&good, bad),
            Err(poise_mpc_core::BackendSetupError::Ocp(OcpSetupError::BadSetting { .. }))
        ));
    }
    assert!(matches!(
        DualActiveSet::new(&good, DasSettings::default().pd_tol(0.5)),
        Err(poise_mpc_core::BackendSetupError::NotPositiveDefinite { .. })
    ));
}

/// Warm start changes the work, never the answer: over a sequence of perturbed and
/// pushed states, each warm solve (shifted and unshifted) equals a cold one.
#[test]
fn dual_active_set_warm_start_reaches_the_cold_solution() {
    let mut rng = Rng::new(14);
    for mode in [WarmStart::Shifted, WarmStart::Unshifted] {
        let mut base = lipm_qp(&LipmCase::new(Variant::D, 150)).qp;
        base.x0 = walking_state(Variant::D, 30, &mut rng, true);
        let mut warm = DualActiveSet::new(&base, DasSettings::default().warm_start(mode)).unwrap();
        let mut cold = das(&base);
        let (mut it_warm, mut it_cold) = (0, 0);
        for step in 0..12 {
            let mut case = LipmCase::new(Variant::D, 150);
            case.phase = 30 + step;
            let mut qp = lipm_qp(&case).qp;
            qp.x0 = walking_state(Variant::D, 30 + step, &mut rng, step % 3 == 1);
            let iw = warm.solve(&qp);
            let ic = cold.solve(&qp);
            assert_eq!(iw.status.is_optimal(), ic.status.is_optimal(), "{mode:?} step {step}");
            if ic.status.is_optimal() {
                assert_close(
                    warm.inputs(),
                    cold.inputs(),
                    &format!("{mode:?} step {step}: warm vs cold"),
                );
                it_warm += iw.iterations;
                it_cold += ic.iterations;
            }
        }
        println!("{mode:?}: warm {it_warm} iterations, cold {it_cold}");
    }
}

/// Manual timing of the dual active-set backend against the Riccati IPM on hard ticks
/// (cold and warm from the same tick's active set):
/// `cargo test -p poise-mpc-core --test dual_active_set dual_active_set_timing_report -- --ignored --nocapture`.
#[test]
#[ignore]
fn dual_active_set_timing_report() {
    use std::time::Instant;
    let mut rng = Rng::new(3);
    for (phase, pushed) in [(13, true), (21, true), (29, false), (35, true)] {
        let mut case = LipmCase::new(Variant::D, 250);
        case.phase = phase;
        let mut qp = lipm_qp(&case).qp;
        qp.x0 = walking_state(Variant::D, phase, &mut rng, pushed);
        let mut r = ipm(&qp);
        let mut c = das(&qp);
        let mut w = DualActiveSet::new(&qp, DasSettings::default()).unwrap();
        w.solve(&qp);
        let time = |s: &mut dyn QpBackend| {
            let t = Instant::now();
            let mut info = s.solve(&qp);
            for _ in 0..9 {
                info = s.solve(&qp);
            }
            (info, t.elapsed().as_secs_f64() * 1e2)
        };
        let (ir, tr) = time(&mut r);
        let (ic, tc) = time(&mut c);
        let (iw, tw) = time(&mut w);
        println!(
            "D N=250 phase {phase} pushed {pushed}: riccati {:?} it={} {tr:.2} ms | das cold {:?} it={} active={} {tc:.2} ms | das warm it={} {tw:.2} ms",
            ir.status, ir.iterations, ic.status, ic.iterations, c.active_count(), iw.iterations
        );
    }
}
