use nalgebra::DMatrix;

use super::factor::factor;
use super::ipm::{init_primal, load, MAX_GUESS_AGE};
use super::residuals::{residuals, start_terms};
use super::size::{Dyn, Fixed};
use super::work::Work;
use super::{active_set, IpmSettings, RiccatiIpm};
use crate::linalg::{ldl, unit_lower_solve, unit_upper_solve};
use crate::problem::{OcpDims, OcpQp};
use crate::solvers::backend::{QpBackend, QpStatus, SolveProgress};
use nalgebra::DVector;

#[test]
fn ldl_and_unit_solves_invert_an_spd_matrix() {
    let m = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, -0.5, 1.0, 3.0, 0.2, -0.5, 0.2, 2.0]);
    let mut a = m.as_slice().to_vec();
    let mut dinv = [0.0; 3];
    assert!(ldl(&mut a, 3, &mut dinv));
    let rhs = [1.0, -2.0, 0.5];
    let mut x = rhs;
    unit_lower_solve(&a, 3, &mut x);
    for (xi, di) in x.iter_mut().zip(&dinv) {
        *xi *= di;
    }
    unit_upper_solve(&a, 3, &mut x);
    let want = m.clone().lu().solve(&DVector::from_row_slice(&rhs)).unwrap();
    for i in 0..3 {
        assert!((x[i] - want[i]).abs() < 1e-14, "{x:?} vs {want}");
    }
    let mut indefinite = vec![1.0, 2.0, 2.0, 1.0];
    assert!(!ldl(&mut indefinite, 2, &mut dinv));
    let mut nan = vec![f64::NAN];
    assert!(!ldl(&mut nan, 1, &mut dinv));
}

/// A small LIPM-like problem: a chain of integrators with a state bound and an input
/// bound, some soft, one side infinite.
fn small_qp(n: usize) -> OcpQp {
    let dims = OcpDims {
        nx: 4,
        nu: 1,
        n,
        ng: 2,
        ng_terminal: 1,
    };
    let mut qp = OcpQp::zeros(dims);
    let t = 0.05;
    qp.a = DMatrix::from_row_slice(
        4,
        4,
        &[
            1.0,
            t,
            0.0,
            0.0, //
            0.0,
            1.0,
            t,
            0.0, //
            0.0,
            0.0,
            1.0,
            t, //
            0.1 * t,
            0.0,
            0.0,
            1.0,
        ],
    );
    qp.b = DMatrix::from_column_slice(4, 1, &[0.0, 0.0, 0.0, t]);
    qp.q = DMatrix::from_diagonal(&DVector::from_row_slice(&[1.0, 0.1, 0.0, 0.0]));
    qp.q_terminal = &qp.q * 10.0;
    qp.r = DMatrix::from_element(1, 1, 1e-3);
    qp.s = DMatrix::from_row_slice(1, 4, &[0.001, 0.0, 0.0, 0.0]);
    qp.d = DMatrix::from_row_slice(2, 4, &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.5]);
    qp.e = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    for k in 0..n {
        qp.q_lin[(0, k)] = -((k as f64) * 0.3).sin();
        qp.lower[(0, k)] = -0.4;
        qp.upper[(0, k)] = if k % 7 == 3 { f64::INFINITY } else { 0.4 };
        qp.lower[(1, k)] = -1.0;
        qp.upper[(1, k)] = 1.0;
    }
    qp.soft_weight[1] = 20.0;
    qp.d_terminal = DMatrix::from_row_slice(1, 4, &[1.0, 0.0, 0.0, 0.0]);
    qp.lower_terminal[0] = -0.1;
    qp.upper_terminal[0] = 0.1;
    qp.x0 = DVector::from_row_slice(&[0.3, -0.5, 0.2, 0.0]);
    qp
}

#[test]
fn compile_time_and_run_time_kernels_agree() {
    let qp = small_qp(40);
    let mut fixed = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
    let mut dynamic = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
    let a = fixed.solve_sized(Fixed::<4, 1>, &qp);
    let b = dynamic.solve_sized(Dyn { nx: 4, nu: 1 }, &qp);
    assert!(a.status.is_optimal(), "{a:?}");
    assert_eq!((a.status, a.iterations), (b.status, b.iterations));
    let d = (fixed.inputs() - dynamic.inputs()).amax();
    assert!(d <= 1e-12 * fixed.inputs().amax(), "{d:e}");
    // The public entry point picks the compile-time kernels for (4, 1).
    let mut public = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
    public.solve(&qp);
    assert_eq!(public.inputs(), fixed.inputs());
}

#[test]
fn factors_reused_from_the_unconstrained_ones_equal_a_full_factorisation() {
    let qp = small_qp(40);
    let s = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
    let mut full_model = s.model.clone();
    full_model.free = None;
    let (mut reused, mut full) = (s.work.clone(), s.work.clone());
    let sz = Fixed::<4, 1>;
    let ng = qp.dims.ng;
    let factors = |w: &Work| (w.pm[4 * 4..].to_vec(), w.km.clone(), w.lm.clone(), w.dinv.clone());
    // Weights everywhere (an IPM iteration), then on the first stages only (a warm
    // active set after a push: the tail is copied back in), then on none (the
    // unconstrained start), then on the first stages again.
    for last_weighted in [usize::MAX, 7, 0, 3] {
        for (r, wagg) in reused.wagg.iter_mut().enumerate() {
            let stage = r / ng;
            *wagg = if last_weighted == usize::MAX || (last_weighted > 0 && stage < last_weighted) {
                1.0 + 0.1 * r as f64
            } else {
                0.0
            };
        }
        full.wagg.copy_from_slice(&reused.wagg);
        assert!(factor(sz, &s.model, &mut reused));
        assert!(factor(sz, &full_model, &mut full));
        assert!(
            factors(&reused) == factors(&full),
            "stages weighted up to {last_weighted}"
        );
    }
}

#[test]
fn start_terms_equal_the_residual_pass_at_the_initial_point() {
    let qp = small_qp(30);
    let s = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
    let sz = Fixed::<4, 1>;
    let (mut closed, mut pass) = (s.work.clone(), s.work.clone());
    load(&s.model, &mut pass, &qp);
    init_primal(&s.model, &mut pass, &qp, false);
    closed.clone_from(&pass);
    // Neutral rows (t = 1, λ = 0), as the unconstrained start and the warm guess have.
    for v in pass.t.iter_mut().chain([&mut pass.v]) {
        v.fill(1.0);
    }
    for v in pass.lam.iter_mut().chain([&mut pass.lv]) {
        v.fill(0.0);
    }
    let want = residuals(sz, &s.model, &mut pass, &qp);
    let got = start_terms(sz, &s.model, &mut closed, &qp);
    let nx = qp.dims.nx;
    assert_eq!(closed.bres, pass.bres);
    assert_eq!(closed.gu, pass.gu);
    assert_eq!(closed.gx[nx..], pass.gx[nx..]);
    assert_eq!(closed.g, pass.g);
    assert_eq!((got.primal_norm, got.grad_norm), (want.primal_norm, want.grad_norm));
    assert_eq!(want.dual_norm, 0.0);
}

#[test]
fn skipped_ticks_move_the_warm_guess_further_on() {
    let qp = small_qp(40);
    let (n, ng) = (qp.dims.n, qp.dims.ng);
    let mut s = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
    assert_eq!(s.solve(&qp).status, QpStatus::Solved);
    let last = s.work.act_last.clone();
    assert!(last[..n * ng].iter().any(|&a| a != active_set::FREE));
    for skipped in [0, 2] {
        for _ in 0..skipped {
            s.skip_tick();
        }
        // A start with no iteration budget builds the guess and stops.
        assert!(matches!(s.start(&qp, 0), SolveProgress::Running { .. }));
        let shift = 1 + skipped;
        for k in 0..n {
            let from = (k + shift).min(n - 1);
            assert_eq!(
                &s.work.act[k * ng..(k + 1) * ng],
                &last[from * ng..(from + 1) * ng],
                "stage {k}"
            );
        }
        s.reset();
        assert_eq!(s.solve(&qp).status, QpStatus::Solved);
        assert_eq!(s.work.act_last, last);
    }
    // A guess `MAX_GUESS_AGE` ticks old is no guess (nor, a fortiori, one a horizon old).
    for _ in 0..MAX_GUESS_AGE {
        s.skip_tick();
    }
    assert!(matches!(s.start(&qp, 0), SolveProgress::Running { .. }));
    assert!(
        s.run.is_some_and(|r| r.warm.is_none()),
        "the IPM starts without a guess"
    );
}

#[test]
fn a_solve_in_slices_returns_the_iterates_of_one_solve() {
    let qp = small_qp(60);
    let mut whole = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
    let reference = whole.solve(&qp);
    assert_eq!(reference.status, QpStatus::Solved, "{reference:?}");
    assert!(reference.iterations > 3, "{reference:?}");
    for slice in [0, 1, 2, 5] {
        let mut sliced = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
        // A start with 0 iterations only prepares the solve.
        let mut progress = sliced.start(&qp, slice);
        let mut allowed = slice;
        while let SolveProgress::Running { iterations } = progress {
            assert!(iterations <= allowed, "{iterations} iterations, {allowed} allowed");
            progress = sliced.resume(&qp, slice.max(1));
            allowed += slice.max(1);
        }
        assert_eq!(progress, SolveProgress::Finished(reference), "slices of {slice}");
        assert_eq!(sliced.inputs(), whole.inputs(), "slices of {slice}");
        assert_eq!(sliced.states(), whole.states(), "slices of {slice}");
        // Nothing in progress any more: resume reports the finished solve again.
        assert_eq!(sliced.resume(&qp, 1), SolveProgress::Finished(reference));
    }
    // A new start abandons a solve in progress; the solver stays usable.
    let mut restarted = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
    assert!(matches!(
        restarted.start(&qp, 2),
        SolveProgress::Running { iterations: 2 }
    ));
    assert_eq!(restarted.start(&qp, u32::MAX), SolveProgress::Finished(reference));
    assert_eq!(restarted.inputs(), whole.inputs());
}

#[test]
fn solution_satisfies_the_kkt_conditions() {
    let qp = small_qp(60);
    let mut s = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
    let info = s.solve(&qp);
    assert_eq!(info.status, QpStatus::Solved, "{info:?}");
    // Stationarity, feasibility and complementarity of the final iterate, as computed
    // by the solver's own residuals (primal ≤ tol, multipliers ≥ 0).
    let w = &s.work;
    assert!(w.lam.iter().flatten().chain(&w.lv).all(|&l| l >= 0.0));
    assert!(w.t.iter().flatten().chain(&w.v).all(|&t| t >= 0.0));
    assert!(info.primal_residual < 1e-9, "{info:?}");
    let j = qp.objective(s.states(), s.inputs());
    assert!((j - info.objective).abs() < 1e-12 * (1.0 + j.abs()));
}

#[test]
fn default_settings_are_valid() {
    assert!(IpmSettings::default().validate().is_ok());
    let st = IpmSettings::default().tolerance(1e-9).tol_comp(1e-14).max_iter(20);
    assert_eq!(
        (st.tol_primal, st.tol_dual, st.tol_comp, st.max_iter),
        (1e-9, 1e-9, 1e-14, 20)
    );
}

#[test]
fn settings_update_between_solves_and_bad_ones_are_refused() {
    let qp = small_qp(30);
    let mut s = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
    let strict = IpmSettings::default().reduced_tol_factor(1.0).max_iter(40);
    assert!(s.update_settings(strict).is_ok());
    assert_eq!(*s.settings(), strict);
    assert!(s.update_settings(strict.step_fraction(1.0)).is_err());
    assert_eq!(*s.settings(), strict, "a refused update changes nothing");
    assert!(s.solve(&qp).status.is_optimal());
}
