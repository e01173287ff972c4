//! `RiccatiIpm` against `ClarabelSparse` (the reference) and dense KKT solves, and both
//! on infeasible, soft, bad and changing inputs.
//!
//! The instances are the stage-wise LIPM tracking QPs of DESIGN §3 (formulations D, C, E
//! and a 5-state augmented D) along a walking-like COP staircase, started from states met
//! while walking, with and without pushes, plus random generic problems (cross terms,
//! nu > 1, nx > 6 for the run-time-size kernels and nx > 8 for the workspace temporaries,
//! soft rows, infinite sides).

mod ocp_support;

use nalgebra::DMatrix;
use ocp_support::against_clarabel::*;
use ocp_support::*;
use poise_mpc_core::{ClarabelSettings, ClarabelSparse, IpmSettings, OcpQp, OcpSetupError, RiccatiIpm, SolvePath};
use poise_mpc_core::{QpBackend, QpStatus};

fn ipm(qp: &OcpQp) -> RiccatiIpm {
    RiccatiIpm::new(qp, IpmSettings::default()).expect("riccati setup")
}

#[test]
fn riccati_matches_clarabel_on_lipm_instances() {
    lipm_sweep_against_clarabel(ipm, OnInfeasible::NotOptimal);
}

/// An independent check of the Riccati solution: the equality-constrained QP with the
/// sides active at it imposed as equalities, solved by a dense KKT factorisation. This is
/// the exact optimum when the active set is right, and it is where the differences
/// between the backends come from on degenerate instances: Clarabel (at 1e-14) is then up
/// to ~1e-6 (relative, in u) away from it, the Riccati IPM ~1e-12–1e-10.
#[test]
fn riccati_matches_the_exact_active_set_solution() {
    // Sides within 1e-7 count as active: a weakly active side (tiny multiplier) ends
    // the iteration a few 1e-9 away from its bound, since t = μ / λ.
    exact_active_set_sweep(ipm, 1e-7, Some(1e-8));
}

/// The dual active-set start against two independent solutions of the same QPs: the
/// interior-point iteration alone (`dual_start` off) and the dense KKT solve of the
/// active set it found (at N = 50; O(N³)). Instances with a few active rows must be
/// solved by it, those with many must fall through to the IPM, and both must give the
/// same answer.
#[test]
fn dual_start_equals_the_interior_point_and_the_exact_solution() {
    let mut rng = Rng::new(33);
    let (mut by_dual, mut fell_through) = (0, 0);
    for variant in VARIANTS {
        for n in [50, 250] {
            for phase in (0..40).step_by(3) {
                for pushed in [false, true] {
                    let mut case = LipmCase::new(variant, n);
                    case.phase = phase;
                    let mut qp = lipm_qp(&case).qp;
                    qp.x0 = walking_state(variant, phase, &mut rng, pushed);
                    let label = format!("{variant:?} N={n} phase {phase} pushed {pushed}");
                    let mut dual = ipm(&qp);
                    let info = dual.solve(&qp);
                    let mut only_ipm = RiccatiIpm::new(&qp, IpmSettings::default().dual_start(false)).unwrap();
                    let reference = only_ipm.solve(&qp);
                    assert_eq!(info.status, reference.status, "{label}");
                    match dual.path() {
                        SolvePath::DualStart => by_dual += 1,
                        SolvePath::InteriorPoint => fell_through += 1,
                        SolvePath::Unconstrained => continue,
                        other => panic!("{label}: {other:?} for a first solve"),
                    }
                    if !info.status.is_optimal() {
                        continue;
                    }
                    assert_close(dual.inputs(), only_ipm.inputs(), &format!("{label}: inputs"));
                    assert_close(dual.states(), only_ipm.states(), &format!("{label}: states"));
                    if dual.path() == SolvePath::DualStart {
                        assert!(info.primal_residual <= 1e-9, "{label}: {info:?}");
                        if n > 50 {
                            continue; // the dense KKT solve is O(N³)
                        }
                        let (u, x) = dense_active_set(&qp, dual.states(), dual.inputs(), 1e-9);
                        let du = (dual.inputs() - &u).norm() / u.norm();
                        let dx = (dual.states() - &x).norm() / x.norm();
                        assert!(
                            du < 1e-9 && dx < 1e-9,
                            "{label}: {du:.2e} / {dx:.2e} from the exact solution"
                        );
                    }
                }
            }
        }
    }
    eprintln!("dual start: {by_dual} solved, {fell_through} to the IPM");
    assert!(by_dual >= 20, "only {by_dual} instances solved by the dual start");
    assert!(
        fell_through >= 5,
        "only {fell_through} instances fell through to the IPM"
    );
}

#[test]
fn riccati_matches_clarabel_on_random_generic_instances() {
    // Compile-time kernels (4, 1), (2, 1); run-time sizes (3, 2), (7, 1), (5, 3);
    // workspace temporaries (9, 2).
    random_sweep_against_clarabel(
        ipm,
        &[
            (4, 1, 2, 1),
            (2, 1, 1, 1),
            (3, 2, 2, 1),
            (7, 1, 3, 2),
            (5, 3, 2, 0),
            (9, 2, 2, 1),
        ],
    );
}

#[test]
fn unconstrained_instances_equal_the_dense_kkt_solution() {
    let mut rng = Rng::new(2);
    let mut lipm = lipm_qp(&LipmCase::new(Variant::D, 30)).qp;
    lipm.x0 = walking_state(Variant::D, 5, &mut rng, true);
    let generic = random_qp(&mut rng, 3, 2, 25, 2, 1);
    for qp in [unbounded(lipm), unbounded(generic)] {
        let (u_ref, x_ref) = dense_unconstrained(&qp);
        // Default: the unconstrained start is the answer (FastPath, 0 iterations).
        let mut a = ipm(&qp);
        let info = a.solve(&qp);
        assert_eq!((info.status, info.iterations), (QpStatus::FastPath, 0));
        let tight = |a: &DMatrix<f64>, b: &DMatrix<f64>| (a - b).norm() <= 1e-9 * b.norm() + 1e-12;
        assert!(tight(a.inputs(), &u_ref) && tight(a.states(), &x_ref));
        // Without it: one Newton step solves the equality-constrained QP.
        let mut a = RiccatiIpm::new(&qp, IpmSettings::default().unconstrained_start(false)).unwrap();
        let info = a.solve(&qp);
        assert_eq!(info.status, QpStatus::Solved);
        assert!(info.iterations <= 2, "{info:?}");
        assert!(tight(a.inputs(), &u_ref) && tight(a.states(), &x_ref));
        let mut b = clarabel(&qp);
        assert_eq!(b.solve(&qp).status, QpStatus::Solved);
        assert_close(b.inputs(), &u_ref, "clarabel vs dense KKT");
    }
}

#[test]
fn riccati_and_clarabel_report_infeasible_hard_instances() {
    for variant in [Variant::D, Variant::C] {
        for (name, qp) in [
            ("cop beyond rate limit", cop_beyond_rate_limit(variant)),
            ("crossed bounds", crossed_bounds(variant)),
        ] {
            let ia = ipm(&qp).solve(&qp);
            let ib = clarabel(&qp).solve(&qp);
            assert_eq!(
                ia.status,
                QpStatus::PrimalInfeasible,
                "{variant:?} {name}: riccati {ia:?}"
            );
            assert_eq!(
                ib.status,
                QpStatus::PrimalInfeasible,
                "{variant:?} {name}: clarabel {ib:?}"
            );
            if name == "crossed bounds" {
                assert_eq!(ia.iterations, 0, "found before iterating");
            }
        }
    }
}

#[test]
fn soft_rows_make_infeasible_instances_solvable_and_agree() {
    for variant in [Variant::D, Variant::C, Variant::D5] {
        for (name, qp) in [
            ("cop beyond rate limit", cop_beyond_rate_limit(variant)),
            ("crossed bounds", crossed_bounds(variant)),
        ] {
            let qp = soften(qp, 1e3);
            let label = format!("soft {variant:?} {name}");
            let (a, b, _) = compare(&mut ipm(&qp), &qp, &label);
            assert_eq!((a, b), (QpStatus::Solved, QpStatus::Solved), "{label}");
            // The penalty is really paid: the objective exceeds the hard-free optimum.
            let mut s = ipm(&qp);
            let info = s.solve(&qp);
            let free = unbounded(qp.clone());
            let free_obj = ipm(&free).solve(&free).objective;
            assert!(info.objective > free_obj, "{label}: {} <= {free_obj}", info.objective);
        }
    }
    // On a feasible instance a large soft weight is exact: the hard solution.
    let mut rng = Rng::new(4);
    let mut hard = lipm_qp(&LipmCase::new(Variant::D, 100)).qp;
    hard.x0 = walking_state(Variant::D, 0, &mut rng, false);
    let soft = soften(hard.clone(), 1e3);
    let mut a = ipm(&hard);
    let mut b = ipm(&soft);
    assert!(a.solve(&hard).status.is_optimal() && b.solve(&soft).status.is_optimal());
    assert_close(b.inputs(), a.inputs(), "exact penalty");
}

#[test]
fn riccati_and_clarabel_recover_after_bad_and_infeasible_input() {
    let BadInputs {
        good,
        nan_x0,
        nan_bound,
        nan_cost,
        wrong_size,
        malformed,
        infeasible,
    } = bad_inputs();
    let mut fresh_a = ipm(&good);
    let mut fresh_b = clarabel(&good);
    assert!(fresh_a.solve(&good).status.is_optimal());
    assert!(fresh_b.solve(&good).status.is_optimal());

    let mut a = ipm(&good);
    let mut b = clarabel(&good);
    for bad in [&nan_x0, &nan_bound, &nan_cost, &wrong_size, &malformed] {
        let ia = a.solve(bad);
        let ib = b.solve(bad);
        assert_eq!((ia.status, ia.iterations), (QpStatus::NumericalError, 0));
        assert_eq!(ib.status, QpStatus::NumericalError);
        assert!(a.inputs().iter().all(|v| v.is_nan()), "outputs flagged unusable");
    }
    assert_eq!(a.solve(&infeasible).status, QpStatus::PrimalInfeasible);
    assert_eq!(b.solve(&infeasible).status, QpStatus::PrimalInfeasible);
    // Next good solve: exactly the fresh answer (every solve starts afresh).
    let ia = a.solve(&good);
    assert_eq!(ia, fresh_a.info());
    assert_eq!(a.inputs(), fresh_a.inputs());
    assert!(b.solve(&good).status.is_optimal());
    assert_close(b.inputs(), fresh_b.inputs(), "clarabel after bad input");
}

#[test]
fn bounds_may_switch_between_finite_and_infinite_between_solves() {
    let mut rng = Rng::new(9);
    let mut base = lipm_qp(&LipmCase::new(Variant::D, 100)).qp;
    base.x0 = walking_state(Variant::D, 20, &mut rng, true);
    let mut patterns = vec![base.clone()];
    // COP bounds dropped on a stretch, a one-sided rate limit, a finite stage-0 COP bound
    // (u_0 only: D x0 is a constant), no terminal bound, and back.
    let mut p = base.clone();
    for k in 30..60 {
        p.lower[(0, k)] = f64::NEG_INFINITY;
        p.upper[(0, k)] = f64::INFINITY;
    }
    patterns.push(p);
    let mut p = base.clone();
    for k in 0..100 {
        p.lower[(1, k)] = f64::NEG_INFINITY;
    }
    p.lower[(0, 0)] = base.x0[3] - 0.2;
    p.upper[(0, 0)] = base.x0[3] + 0.2;
    patterns.push(p);
    let mut p = base.clone();
    p.lower_terminal[0] = f64::NEG_INFINITY;
    p.upper_terminal[0] = f64::INFINITY;
    patterns.push(p);
    patterns.push(base.clone());

    let mut a = ipm(&base);
    // Without the warm active set every solve starts afresh: the same bits as a new solver.
    let mut cold = RiccatiIpm::new(&base, IpmSettings::default().warm_active_set(false)).unwrap();
    let mut b = clarabel(&base);
    for (i, qp) in patterns.iter().enumerate() {
        let ia = a.solve(qp);
        let ib = b.solve(qp);
        assert!(
            ia.status.is_optimal() && ib.status.is_optimal(),
            "pattern {i}: {ia:?} / {ib:?}"
        );
        let mut fa = ipm(qp);
        let mut fb = clarabel(qp);
        fa.solve(qp);
        fb.solve(qp);
        cold.solve(qp);
        assert_eq!(cold.inputs(), fa.inputs(), "pattern {i}: riccati depends on history");
        // With it (the default) a solve may start from the last active set, which the
        // bounds' changes make wrong here: the answer is still the fresh one.
        assert_close(
            a.inputs(),
            fa.inputs(),
            &format!("pattern {i}: warm active set vs fresh"),
        );
        assert_close(b.inputs(), fb.inputs(), &format!("pattern {i}: clarabel vs fresh"));
        assert_close(a.inputs(), b.inputs(), &format!("pattern {i}: riccati vs clarabel"));
    }
}

#[test]
fn reported_objective_and_residual_follow_ocpqp() {
    let mut rng = Rng::new(12);
    let mut hard = lipm_qp(&LipmCase::new(Variant::E, 120)).qp;
    hard.x0 = walking_state(Variant::E, 3, &mut rng, true);
    let soft = soften(crossed_bounds(Variant::D), 50.0);
    let generic = random_qp(&mut rng, 4, 2, 30, 2, 1);
    for qp in [hard, soft, generic] {
        let mut a = ipm(&qp);
        let info = a.solve(&qp);
        assert!(info.status.is_optimal(), "{info:?}");
        let j = qp.objective(a.states(), a.inputs());
        assert!(
            (info.objective - j).abs() <= 1e-12 * (1.0 + j.abs()),
            "{} vs {j}",
            info.objective
        );
        // The same measure by two codes (nalgebra's products and the solver's kernels).
        let violation = qp.max_violation(a.states(), a.inputs());
        assert!(
            (info.primal_residual - violation).abs() <= 1e-14,
            "{info:?} vs {violation}"
        );
        assert!(info.primal_residual < 1e-9);
        let mut b = clarabel(&qp);
        let ib = b.solve(&qp);
        let j = qp.objective(b.states(), b.inputs());
        assert!((ib.objective - j).abs() <= 1e-12 * (1.0 + j.abs()));
        assert_eq!(ib.primal_residual, qp.max_violation(b.states(), b.inputs()));
    }
}

#[test]
fn riccati_and_clarabel_setups_reject_bad_problems_and_settings() {
    let good = lipm_qp(&LipmCase::new(Variant::D, 10)).qp;
    let check = |qp: &OcpQp, want: &dyn Fn(&OcpSetupError) -> bool, what: &str| {
        let e = RiccatiIpm::new(qp, IpmSettings::default()).expect_err(what);
        assert!(want(&e), "riccati {what}: {e}");
        let e = ClarabelSparse::new(qp, ClarabelSettings::default()).expect_err(what);
        assert!(want(&e), "clarabel {what}: {e}");
    };
    let mut qp = good.clone();
    qp.a[(1, 2)] = f64::NAN;
    check(&qp, &|e| matches!(e, OcpSetupError::NonFinite("a")), "NaN in A");
    let mut qp = good.clone();
    qp.r[(0, 0)] = 0.0;
    check(
        &qp,
        &|e| matches!(e, OcpSetupError::InputHessianNotPositiveDefinite),
        "R = 0",
    );
    let mut qp = good.clone();
    qp.b = DMatrix::zeros(3, 1);
    check(&qp, &|e| matches!(e, OcpSetupError::Dims(_)), "B of the wrong size");
    let mut qp = good.clone();
    qp.soft_weight[1] = -1.0;
    check(
        &qp,
        &|e| matches!(e, OcpSetupError::NegativeSoftWeight { index: 1, .. }),
        "negative soft weight",
    );
    let mut qp = good.clone();
    qp.q[(0, 1)] = 1.0;
    check(&qp, &|e| matches!(e, OcpSetupError::NotSymmetric("q")), "asymmetric Q");
    let mut qp = good.clone();
    qp.q_terminal[(0, 0)] = -1.0;
    check(&qp, &|e| matches!(e, OcpSetupError::NotConvex(_)), "indefinite Q_N");
    for bad in [
        IpmSettings::default().step_fraction(1.0),
        IpmSettings::default().tol_comp(0.0),
        IpmSettings::default().init_mu(f64::NAN),
        IpmSettings::default().max_iter(0),
        IpmSettings::default().reduced_tol_factor(0.5),
    ] {
        assert!(
            matches!(RiccatiIpm::new(&good, bad), Err(OcpSetupError::BadSetting { .. })),
            "{bad:?}"
        );
    }
    for bad in [
        ClarabelSettings::default().tolerance(-1.0),
        ClarabelSettings::default().max_iter(0),
    ] {
        assert!(
            matches!(ClarabelSparse::new(&good, bad), Err(OcpSetupError::BadSetting { .. })),
            "{bad:?}"
        );
    }
}

#[test]
fn riccati_solves_a_ten_thousand_step_horizon() {
    // A 100 s plan: the unstable LIPM mode grows 1.03 per step, e^300 over the horizon.
    let mut rng = Rng::new(1);
    let mut case = LipmCase::new(Variant::D, 10_000);
    case.soft_cop = 1e3;
    case.soft_rate = 1e3;
    let mut qp = lipm_qp(&case).qp;
    qp.x0 = walking_state(Variant::D, 0, &mut rng, true);
    let mut a = ipm(&qp);
    let info = a.solve(&qp);
    assert_eq!(info.status, QpStatus::Solved, "{info:?}");
    assert!(info.primal_residual < 1e-8, "{info:?}");
    assert!(a.inputs().iter().all(|v| v.is_finite() && v.abs() < 1e4));
    // Converged, not merely stopped: much tighter tolerances change the objective by less
    // than 1e-12 relative. The inputs may move by up to ~3e-5 relative: with R/Q = 1e-6
    // over 100 s the objective is this flat along some input directions, and from the
    // centred start (this disturbed x0 puts the unconstrained optimum far outside the
    // first stage's rows, `ipm::centred_step`) the two tolerances stop at different points
    // of that near-optimal set (from the unconstrained start they agreed to 1e-8).
    let mut tight = RiccatiIpm::new(&qp, IpmSettings::default().tolerance(1e-12).tol_comp(1e-18)).unwrap();
    let tight_info = tight.solve(&qp);
    assert!(tight_info.status.is_optimal(), "{tight_info:?}");
    let dj = (info.objective - tight_info.objective).abs() / tight_info.objective.abs();
    assert!(dj < 1e-12, "objective, default vs tight: {dj:.2e}");
    let d = (a.inputs() - tight.inputs()).norm() / tight.inputs().norm();
    assert!(d < 1e-4, "default vs tight: {d:.2e}");
    // Clarabel on the same 100 s plan (50,000 variables) stops at AlmostSolved; its
    // inputs are ~3e-5 relative from the Riccati solution (the flat directions again).
    let mut b = clarabel(&qp);
    let ib = b.solve(&qp);
    assert!(ib.status.is_optimal(), "{ib:?}");
    let d = (a.inputs() - b.inputs()).norm() / b.inputs().norm();
    assert!(d < 1e-4, "riccati vs clarabel at N = 10,000: {d:.2e}");
    assert!((info.objective - ib.objective).abs() <= 1e-10 * ib.objective.abs());
}

#[test]
fn riccati_warm_start_reaches_the_cold_solution() {
    let mut rng = Rng::new(14);
    let mut qp = lipm_qp(&LipmCase::new(Variant::D, 150)).qp;
    qp.x0 = walking_state(Variant::D, 30, &mut rng, true);
    let mut warm = RiccatiIpm::new(&qp, IpmSettings::default().warm_start(true)).unwrap();
    assert!(warm.solve(&qp).status.is_optimal());
    qp.x0[1] += 0.01;
    let mut cold = ipm(&qp);
    let ic = cold.solve(&qp);
    let iw = warm.solve(&qp);
    assert!(ic.status.is_optimal() && iw.status.is_optimal(), "{ic:?} / {iw:?}");
    assert_close(warm.inputs(), cold.inputs(), "warm vs cold");
}

/// Manual timing run (release):
/// `cargo test --release -p poise-mpc-core --test riccati_ipm riccati_timing_report -- --ignored --nocapture`.
#[test]
#[ignore]
fn riccati_timing_report() {
    use std::time::Instant;
    let mut rng = Rng::new(3);
    let time = |s: &mut RiccatiIpm, qp: &OcpQp, reps: usize| {
        // Warm up (the first solves of a process run slower on this machine).
        let mut info = s.solve(qp);
        for _ in 0..reps.min(100) {
            info = s.solve(qp);
        }
        let mut times = Vec::new();
        for _ in 0..reps {
            let t = Instant::now();
            info = s.solve(qp);
            times.push(t.elapsed().as_secs_f64());
        }
        times.sort_by(|a, b| a.partial_cmp(b).unwrap());
        (info, times[times.len() / 2] * 1e3, times[0] * 1e3)
    };
    for variant in [Variant::D, Variant::D5] {
        let mut all = Vec::new();
        for phase in [0, 7, 13, 21, 29, 35] {
            for pushed in [false, true] {
                let mut case = LipmCase::new(variant, 250);
                case.phase = phase;
                let mut qp = lipm_qp(&case).qp;
                qp.x0 = walking_state(variant, phase, &mut rng, pushed);
                let mut s = ipm(&qp);
                let (info, med, min) = time(&mut s, &qp, 200);
                let act = active_sides(&qp, s.states(), s.inputs(), 1e-7);
                println!(
                    "riccati-ipm {variant:?} N=250 phase {phase:2} pushed {pushed:5}: {:16} it={:2} active={act:3} \
                     median {med:.3} ms (min {min:.3})",
                    format!("{:?}", info.status),
                    info.iterations
                );
                if info.status.is_optimal() {
                    all.push(med);
                }
            }
        }
        all.sort_by(|a, b| a.partial_cmp(b).unwrap());
        println!(
            "  {variant:?}: median of medians {:.3} ms, max {:.3} ms",
            all[all.len() / 2],
            all[all.len() - 1]
        );
    }
    let mut case = LipmCase::new(Variant::D, 250);
    case.phase = 13;
    let mut qp = lipm_qp(&case).qp;
    qp.x0 = walking_state(Variant::D, 13, &mut rng, false);
    let mut cl = clarabel(&qp);
    cl.solve(&qp);
    let t = Instant::now();
    let b = cl.solve(&qp);
    println!(
        "clarabel-sparse D N=250: {:?} it={} {:.3} ms",
        b.status,
        b.iterations,
        t.elapsed().as_secs_f64() * 1e3
    );
    for pushed in [false, true] {
        for soft in [0.0, 1e3] {
            let mut case = LipmCase::new(Variant::D, 10_000);
            case.soft_cop = soft;
            case.soft_rate = soft;
            let mut qp = lipm_qp(&case).qp;
            qp.x0 = walking_state(Variant::D, 0, &mut rng, pushed);
            let mut s = ipm(&qp);
            let (info, med, _) = time(&mut s, &qp, 5);
            let act = active_sides(&qp, s.states(), s.inputs(), 1e-7);
            println!(
                "riccati-ipm D N=10000 soft {soft} pushed {pushed}: {:?} it={} active={act} median {med:.1} ms",
                info.status, info.iterations
            );
        }
    }
}
