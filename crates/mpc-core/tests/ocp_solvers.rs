//! `RiccatiIpm` and `DualActiveSet` against `ClarabelSparse` (the reference), against
//! dense KKT solves, and on infeasible, soft, bad and changing inputs.
//!
//! The instances are the stage-wise LIPM tracking QPs of DESIGN §3 (formulations D, C, E
//! and a 5-state augmented D) along a walking-like COP staircase, started from states met
//! while walking, with and without pushes, plus random generic problems (cross terms,
//! nu > 1, nx > 6 for the run-time-size kernels and nx > 8 for the workspace temporaries,
//! soft rows, infinite sides).

mod ocp_support;

use nalgebra::DMatrix;
use ocp_support::*;
use poise_mpc_core::{ClarabelSettings, ClarabelSparse, IpmSettings, OcpQp, OcpSetupError, RiccatiIpm, SolvePath};
use poise_mpc_core::{DasSettings, DualActiveSet, QpBackend, QpStatus, WarmStart};

/// ‖a − b‖ ≤ 1e-6 ‖b‖ + 1e-9 (the acceptance criterion for inputs).
fn assert_close(a: &DMatrix<f64>, b: &DMatrix<f64>, what: &str) {
    let d = (a - b).norm();
    assert!(
        d <= 1e-6 * b.norm() + 1e-9,
        "{what}: |Δ| = {d:.3e}, |ref| = {:.3e} (relative {:.3e})",
        b.norm(),
        d / b.norm().max(1e-300)
    );
}

fn ipm(qp: &OcpQp) -> RiccatiIpm {
    RiccatiIpm::new(qp, IpmSettings::default()).expect("riccati setup")
}

fn clarabel(qp: &OcpQp) -> ClarabelSparse {
    ClarabelSparse::new(qp, ClarabelSettings::default()).expect("clarabel setup")
}

/// The reference solve: Clarabel at 1e-15 when it reaches that (status `Solved`), else at
/// its 1e-14 default. On degenerate LIPM instances (weakly active constraints at the ends
/// of active arcs) 1e-14 can leave ~1e-6 relative error in u, measured against the exact
/// active-set KKT solution; 1e-15 removes it where Clarabel gets there.
fn reference(qp: &OcpQp) -> (ClarabelSparse, poise_mpc_core::SolveInfo) {
    let mut b = ClarabelSparse::new(qp, ClarabelSettings::default().tolerance(1e-15)).expect("clarabel setup");
    let info = b.solve(qp);
    if format!("{:?}", b.clarabel_status()) == "Solved" {
        return (b, info);
    }
    let mut b = clarabel(qp);
    let info = b.solve(qp);
    (b, info)
}

/// Solves `qp` with `backend` and with the reference; when both are optimal, checks u,
/// the states, the objective and the reported residual. Returns both statuses and the
/// number of sides active at the reference solution.
fn compare<B: QpBackend>(a: &mut B, qp: &OcpQp, label: &str) -> (QpStatus, QpStatus, usize) {
    let ia = a.solve(qp);
    let (b, ib) = reference(qp);
    let mut active = 0;
    if ia.status.is_optimal() && ib.status.is_optimal() {
        assert_close(a.inputs(), b.inputs(), &format!("{label}: {} inputs", a.name()));
        assert_close(a.states(), b.states(), &format!("{label}: {} states", a.name()));
        let dj = (ia.objective - ib.objective).abs();
        assert!(
            dj <= 1e-8 * (1.0 + ib.objective.abs()),
            "{label}: objectives {ia:?} vs {ib:?}"
        );
        assert!(ia.primal_residual <= 1e-8, "{label}: residual {ia:?}");
        active = active_sides(qp, b.states(), b.inputs(), 1e-7);
    }
    (ia.status, ib.status, active)
}

/// What a backend must say where the reference finds the QP infeasible.
#[derive(Clone, Copy)]
enum OnInfeasible {
    /// Not optimal (the IPM may stop at its iteration limit or numerically).
    NotOptimal,
    /// `PrimalInfeasible` itself.
    Reported,
}

/// The LIPM sweep against Clarabel, for any backend: every variant at N = 20, 100 and
/// 250, from walking states with and without pushes. At least 40 instances are feasible
/// and compared, at least 5 of them with 10 or more active sides.
fn lipm_sweep_against_clarabel<B: QpBackend>(build: impl Fn(&OcpQp) -> B, on_infeasible: OnInfeasible) {
    let mut rng = Rng::new(11);
    let mut compared = 0;
    let mut heavily_constrained = 0;
    for variant in VARIANTS {
        for n in [20, 100, 250] {
            for (phase, pushed) in [(0, false), (13, true), (26, false), (31, true)] {
                let mut case = LipmCase::new(variant, n);
                case.phase = phase;
                let mut qp = lipm_qp(&case).qp;
                qp.x0 = walking_state(variant, phase, &mut rng, pushed);
                let mut backend = build(&qp);
                let label = format!("{} {variant:?} N={n} phase {phase} pushed {pushed}", backend.name());
                let (a, b, active) = compare(&mut backend, &qp, &label);
                if b == QpStatus::PrimalInfeasible {
                    // A push the plan cannot absorb: both must say so.
                    match on_infeasible {
                        OnInfeasible::NotOptimal => assert!(!a.is_optimal(), "{label}: {a:?} but clarabel infeasible"),
                        OnInfeasible::Reported => assert_eq!(a, QpStatus::PrimalInfeasible, "{label}"),
                    }
                    continue;
                }
                assert!(a.is_optimal() && b.is_optimal(), "{label}: {a:?} / {b:?}");
                compared += 1;
                if active >= 10 {
                    heavily_constrained += 1;
                }
            }
        }
    }
    assert!(compared >= 40, "only {compared} feasible instances");
    assert!(
        heavily_constrained >= 5,
        "only {heavily_constrained} instances with >= 10 active sides"
    );
}

/// The random generic sweep against Clarabel, for any backend: each (nx, nu, ng,
/// ng_terminal) of `sizes` at N = 15 and 60; every instance is feasible.
fn random_sweep_against_clarabel<B: QpBackend>(build: impl Fn(&OcpQp) -> B, sizes: &[(usize, usize, usize, usize)]) {
    let mut rng = Rng::new(5);
    for &(nx, nu, ng, ngt) in sizes {
        for n in [15, 60] {
            let qp = random_qp(&mut rng, nx, nu, n, ng, ngt);
            let mut backend = build(&qp);
            let label = format!("{} random nx={nx} nu={nu} ng={ng} ngt={ngt} N={n}", backend.name());
            let (a, b, _) = compare(&mut backend, &qp, &label);
            assert!(a.is_optimal() && b.is_optimal(), "{label}: {a:?} / {b:?}");
        }
    }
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
    let mut rng = Rng::new(21);
    let mut checked = 0;
    for variant in VARIANTS {
        for (phase, pushed) in [(13, true), (29, false)] {
            let mut case = LipmCase::new(variant, 100);
            case.phase = phase;
            let mut qp = lipm_qp(&case).qp;
            qp.x0 = walking_state(variant, phase, &mut rng, pushed);
            let mut a = ipm(&qp);
            let info = a.solve(&qp);
            if info.status == QpStatus::PrimalInfeasible {
                continue;
            }
            assert!(info.status.is_optimal(), "{variant:?} phase {phase}: {info:?}");
            // Sides within 1e-7 count as active: a weakly active side (tiny multiplier) ends
            // the iteration a few 1e-9 away from its bound, since t = μ / λ.
            let (u, x) = dense_active_set(&qp, a.states(), a.inputs(), 1e-7);
            let d = (a.inputs() - &u).norm() / u.norm();
            assert!(
                d < 1e-8,
                "{variant:?} phase {phase}: inputs {d:.2e} from the active-set solution"
            );
            assert!((a.states() - &x).norm() <= 1e-8 * x.norm());
            checked += 1;
        }
    }
    assert!(checked >= 6);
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

/// The LIPM instance with the COP 0.3 m outside its first bounds: the rate limit (2 m/s,
/// 0.02 m per step) cannot bring it back in one step.
fn cop_beyond_rate_limit(variant: Variant) -> OcpQp {
    let mut inst = lipm_qp(&LipmCase::new(variant, 60));
    inst.qp.x0 = lipm_state(variant, 0.3, 0.0, 0.0, 0.0);
    inst.qp
}

/// The LIPM instance with upper < lower on the COP row at stage 20.
fn crossed_bounds(variant: Variant) -> OcpQp {
    let mut inst = lipm_qp(&LipmCase::new(variant, 60));
    inst.qp.x0 = lipm_state(variant, 0.0, 0.0, 0.2, 0.0);
    inst.qp.lower[(0, 20)] = 0.05;
    inst.qp.upper[(0, 20)] = -0.05;
    inst.qp
}

fn soften(mut qp: OcpQp, rho: f64) -> OcpQp {
    qp.soft_weight.fill(rho);
    qp.soft_weight_terminal.fill(rho);
    qp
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
    let mut rng = Rng::new(8);
    let mut good = lipm_qp(&LipmCase::new(Variant::D, 80)).qp;
    good.x0 = walking_state(Variant::D, 10, &mut rng, true);
    let mut nan_x0 = good.clone();
    nan_x0.x0[2] = f64::NAN;
    let mut nan_bound = good.clone();
    nan_bound.upper[(1, 7)] = f64::NAN;
    let mut nan_cost = good.clone();
    nan_cost.q_lin[(3, 9)] = f64::NAN;
    let wrong_size = lipm_qp(&LipmCase::new(Variant::D, 81)).qp;
    let mut malformed = good.clone();
    malformed.a = DMatrix::zeros(3, 3);
    let mut infeasible = good.clone();
    infeasible.x0 = lipm_state(Variant::D, 0.3, 0.0, 0.0, 0.0);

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
        assert_eq!(info.primal_residual, qp.max_violation(a.states(), a.inputs()));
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
    // Converged, not merely stopped: much tighter tolerances move u by < 1e-8.
    let mut tight = RiccatiIpm::new(&qp, IpmSettings::default().tolerance(1e-12).tol_comp(1e-18)).unwrap();
    assert!(tight.solve(&qp).status.is_optimal());
    let d = (a.inputs() - tight.inputs()).norm() / tight.inputs().norm();
    assert!(d < 1e-8, "default vs tight: {d:.2e}");
    // Clarabel on the same 100 s plan (50,000 variables) stops at AlmostSolved, ~2e-6
    // relative from the Riccati solution (the differences sit in the first and last 5 s):
    // compare at 1e-5 here.
    let mut b = clarabel(&qp);
    let ib = b.solve(&qp);
    assert!(ib.status.is_optimal(), "{ib:?}");
    let d = (a.inputs() - b.inputs()).norm() / b.inputs().norm();
    assert!(d < 1e-5, "riccati vs clarabel at N = 10,000: {d:.2e}");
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
/// `cargo test --release -p poise-mpc-core --test ocp_solvers riccati_timing_report -- --ignored --nocapture`.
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

// The dual active-set backend (condensed, Goldfarb–Idnani) against the same references.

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
    let mut rng = Rng::new(21);
    let mut checked = 0;
    for variant in VARIANTS {
        for (phase, pushed) in [(13, true), (29, false)] {
            let mut case = LipmCase::new(variant, 100);
            case.phase = phase;
            let mut qp = lipm_qp(&case).qp;
            qp.x0 = walking_state(variant, phase, &mut rng, pushed);
            let mut a = das(&qp);
            let info = a.solve(&qp);
            if info.status == QpStatus::PrimalInfeasible {
                continue;
            }
            assert!(info.status.is_optimal(), "{variant:?} phase {phase}: {info:?}");
            let (u, _) = dense_active_set(&qp, a.states(), a.inputs(), 1e-9);
            let d = (a.inputs() - &u).norm() / u.norm();
            assert!(
                d < 1e-8,
                "{variant:?} phase {phase}: {d:.2e} from the active-set solution"
            );
            checked += 1;
        }
    }
    assert!(checked >= 6);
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
    let mut rng = Rng::new(8);
    let mut good = lipm_qp(&LipmCase::new(Variant::D, 80)).qp;
    good.x0 = walking_state(Variant::D, 10, &mut rng, true);
    let mut nan_x0 = good.clone();
    nan_x0.x0[2] = f64::NAN;
    let mut nan_bound = good.clone();
    nan_bound.upper[(1, 7)] = f64::NAN;
    let wrong_size = lipm_qp(&LipmCase::new(Variant::D, 81)).qp;
    let mut infeasible = good.clone();
    infeasible.x0 = lipm_state(Variant::D, 0.3, 0.0, 0.0, 0.0);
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
/// `cargo test -p poise-mpc-core --test ocp_solvers dual_active_set_timing_report -- --ignored --nocapture`.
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
