//! The whole-body QP tick is allocation-free (DESIGN §9): a counting global
//! allocator around `prepare` (dynamics, elimination of q̈, task rows, the
//! backend's `update`), `solve_qp` and `finish` (extraction, safe output), for
//! every contact set, on the solved and on the safe-output path. With our IPM
//! backend the whole tick allocates nothing; with Clarabel, `solve_qp` (Clarabel
//! 0.11's `solve`, which allocates in its timers) is measured and reported, not
//! asserted. A live config update (`update_config`) allocates nothing either.

use nalgebra::{DVector, Vector3};
use poise_rbd::*;
use poise_wbc::*;

#[global_allocator]
static ALLOCATOR: poise_test_support::CountingAllocator = poise_test_support::CountingAllocator;
use poise_test_support::{allocations_in, assert_the_counter_counts};

fn count<R>(f: impl FnOnce() -> R) -> usize {
    allocations_in(|| std::hint::black_box(f())).1
}

#[test]
fn tick_is_allocation_free() {
    assert_the_counter_counts();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../rbd/robots/g1_29dof_rev_1_0.urdf");
    let model = Model::from_urdf(path, BaseKind::Floating).unwrap();
    let mut q = neutral(&model);
    q[2] = 0.75;
    let v = DVector::from_fn(model.nv, |i, _| 0.05 * (i as f64 * 0.7).sin());
    let mut data = Data::new(&model);
    for (solver, max_iter) in [
        (WbcSolver::Ipm, 100),
        (WbcSolver::Ipm, 1),
        (WbcSolver::Clarabel, 100),
        (WbcSolver::Clarabel, 1),
    ] {
        // max_iter = 1 drives `finish` through the safe-output path.
        let cfg = WbcConfig::default().max_iter(max_iter).solver(solver);
        let mut ctl = WholeBodyController::new(model.clone(), cfg).unwrap();
        let mut r = WbcReference::hold(&ctl, &mut data, &q, &v).unwrap();
        r.com_acc = Vector3::new(0.1, 0.05, 0.0);
        r.cop = [Some(nalgebra::Vector2::new(0.0, 0.1)), None];
        for set in [ContactSet::Both, ContactSet::Left, ContactSet::Right, ContactSet::Both] {
            r.contacts = set;
            let n = count(|| ctl.prepare(&mut data, &q, &v, &r).unwrap());
            assert_eq!(n, 0, "prepare allocated {n} times ({set:?})");
            let s = count(|| ctl.solve_qp());
            let n = count(|| ctl.finish(&mut data, &q, &v).unwrap().status);
            assert_eq!(
                n, 0,
                "finish allocated {n} times ({set:?}, {solver:?}, max_iter {max_iter})"
            );
            assert_eq!(ctl.output().fallback, max_iter == 1, "{solver:?} {set:?}");
            // The same values (the ticks above stay what they were), through the
            // whole update path: check, dof weights, replacement.
            let same = ctl.config().clone();
            let n = count(|| ctl.update_config(same).unwrap());
            assert_eq!(n, 0, "update_config allocated {n} times ({set:?})");
            match solver {
                WbcSolver::Ipm => assert_eq!(s, 0, "IPM solve allocated {s} times ({set:?}, max_iter {max_iter})"),
                WbcSolver::Clarabel => {
                    println!("{set:?} max_iter {max_iter}: Clarabel solve allocated {s} times")
                }
            }
        }
    }
}
