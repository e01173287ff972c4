//! `aba_with_forces` against an independent reference: with the same external
//! forces, `M(q) ddq + h(q, v)` (CRBA + RNEA) must equal `tau + Σ J_iᵀ fext_i`,
//! the generalised force of each LOCAL joint force mapped through the world joint
//! Jacobian columns of the joints that support it (DESIGN §10).

use nalgebra::DVector;
use poise_rbd::*;

fn check(robot: &str, base: BaseKind, seed: u64) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("robots/{robot}.urdf"));
    let model = Model::from_urdf(&path, base).unwrap();
    let mut data = Data::new(&model);
    let mut q = DVector::zeros(model.nq);
    random_configuration(&model, seed, &mut q).unwrap();
    let v = DVector::from_fn(model.nv, |i, _| (i as f64 * 0.37 + seed as f64).sin());
    let tau = DVector::from_fn(model.nv, |i, _| 3.0 * (i as f64 * 0.11).cos());
    let fext: Vec<Force> = (0..model.njoints())
        .map(|i| Force::from_fn(|r, _| 20.0 * ((i * 6 + r) as f64 * 0.73 + seed as f64).sin()))
        .collect();
    let ddq = aba_with_forces(&model, &mut data, &q, &v, &tau, &fext).unwrap().clone();
    // Without forces the result must differ (the forces are not ignored).
    let ddq0 = aba(&model, &mut data, &q, &v, &tau).unwrap().clone();
    assert!((&ddq - &ddq0).norm() > 1e-3, "{robot}: external forces had no effect");

    // J^T f from the world joint Jacobian columns.
    compute_joint_jacobians(&model, &mut data, &q).unwrap();
    let mut gen = DVector::zeros(model.nv);
    for (i, f) in fext.iter().enumerate().skip(1) {
        let fw = data.o_m_i[i].act_force(f);
        let mut j = i;
        while j != 0 {
            let jm = &model.joints[j];
            for k in 0..jm.nv() {
                let c = jm.idx_v + k;
                gen[c] += data.jacobian.column(c).dot(&fw);
            }
            j = jm.parent;
        }
    }
    let m = crba(&model, &mut data, &q).unwrap().clone();
    let h = nonlinear_effects(&model, &mut data, &q, &v).unwrap().clone();
    let lhs = &m * &ddq + &h;
    let rhs = &tau + &gen;
    let err = (&lhs - &rhs).amax() / rhs.amax().max(1.0);
    assert!(err < 1e-9, "{robot} {base:?}: relative residual {err:e}");
}

#[test]
fn aba_with_forces_matches_crba_and_rnea() {
    for (robot, seed) in [("g1_29dof_rev_1_0", 3), ("solo12", 5), ("simple_humanoid", 9)] {
        check(robot, BaseKind::Floating, seed);
        check(robot, BaseKind::Fixed, seed + 1);
    }
}

#[test]
fn aba_with_forces_rejects_bad_forces() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/solo12.urdf");
    let model = Model::from_urdf(&path, BaseKind::Floating).unwrap();
    let mut data = Data::new(&model);
    let q = neutral(&model);
    let v = DVector::zeros(model.nv);
    let mut fext = vec![Force::zeros(); model.njoints()];
    assert!(matches!(
        aba_with_forces(&model, &mut data, &q, &v, &v, &fext[1..]),
        Err(DynamicsError::Dimension { what: "fext", .. })
    ));
    fext[2][1] = f64::NAN;
    assert_eq!(
        aba_with_forces(&model, &mut data, &q, &v, &v, &fext),
        Err(DynamicsError::NonFinite("fext"))
    );
    fext[2][1] = 0.0;
    // Zero forces reproduce plain ABA.
    let a = aba_with_forces(&model, &mut data, &q, &v, &v, &fext).unwrap().clone();
    let b = aba(&model, &mut data, &q, &v, &v).unwrap().clone();
    assert!((a - b).amax() < 1e-14);
}
