//! The reference solves every backend is compared with (Clarabel on the sparse form),
//! the generic sweeps against it, and the infeasible instances the backends must report.

use nalgebra::DMatrix;
use poise_mpc_core::{ClarabelSettings, ClarabelSparse, OcpQp, QpBackend, QpStatus, SolveInfo};

use super::*;

/// ‖a − b‖ ≤ 1e-6 ‖b‖ + 1e-9 (the acceptance criterion for inputs).
pub fn assert_close(a: &DMatrix<f64>, b: &DMatrix<f64>, what: &str) {
    let d = (a - b).norm();
    assert!(
        d <= 1e-6 * b.norm() + 1e-9,
        "{what}: |Δ| = {d:.3e}, |ref| = {:.3e} (relative {:.3e})",
        b.norm(),
        d / b.norm().max(1e-300)
    );
}

pub fn clarabel(qp: &OcpQp) -> ClarabelSparse {
    ClarabelSparse::new(qp, ClarabelSettings::default()).expect("clarabel setup")
}

/// The reference solve: Clarabel at 1e-15 when it reaches that (status `Solved`), else at
/// its 1e-14 default. On degenerate LIPM instances (weakly active constraints at the ends
/// of active arcs) 1e-14 can leave ~1e-6 relative error in u, measured against the exact
/// active-set KKT solution; 1e-15 removes it where Clarabel gets there.
pub fn reference(qp: &OcpQp) -> (ClarabelSparse, SolveInfo) {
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
pub fn compare<B: QpBackend>(a: &mut B, qp: &OcpQp, label: &str) -> (QpStatus, QpStatus, usize) {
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
pub enum OnInfeasible {
    /// Not optimal (the IPM may stop at its iteration limit or numerically).
    NotOptimal,
    /// `PrimalInfeasible` itself.
    Reported,
}

/// The LIPM sweep against Clarabel, for any backend: every variant at N = 20, 100 and
/// 250, from walking states with and without pushes. At least 40 instances are feasible
/// and compared, at least 5 of them with 10 or more active sides.
pub fn lipm_sweep_against_clarabel<B: QpBackend>(build: impl Fn(&OcpQp) -> B, on_infeasible: OnInfeasible) {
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
pub fn random_sweep_against_clarabel<B: QpBackend>(
    build: impl Fn(&OcpQp) -> B,
    sizes: &[(usize, usize, usize, usize)],
) {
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

/// The LIPM instance with the COP 0.3 m outside its first bounds: the rate limit (2 m/s,
/// 0.02 m per step) cannot bring it back in one step.
pub fn cop_beyond_rate_limit(variant: Variant) -> OcpQp {
    let mut inst = lipm_qp(&LipmCase::new(variant, 60));
    inst.qp.x0 = lipm_state(variant, 0.3, 0.0, 0.0, 0.0);
    inst.qp
}

/// The LIPM instance with upper < lower on the COP row at stage 20.
pub fn crossed_bounds(variant: Variant) -> OcpQp {
    let mut inst = lipm_qp(&LipmCase::new(variant, 60));
    inst.qp.x0 = lipm_state(variant, 0.0, 0.0, 0.2, 0.0);
    inst.qp.lower[(0, 20)] = 0.05;
    inst.qp.upper[(0, 20)] = -0.05;
    inst.qp
}

pub fn soften(mut qp: OcpQp, rho: f64) -> OcpQp {
    qp.soft_weight.fill(rho);
    qp.soft_weight_terminal.fill(rho);
    qp
}
