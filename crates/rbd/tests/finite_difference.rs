//! Finite-difference checks (STYLE: every Jacobian gets one): frame Jacobians and
//! the COM Jacobian against central differences along `integrate`, the frame drift
//! against the difference of `J v`, and M against RNEA columns (Pinocchio's
//! `unittest/crba.cpp`). Step 1e-6, tolerance 1e-6 (central differences).

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use poise_rbd::*;

const H: f64 = 1e-6;

fn model(base: BaseKind) -> Model {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/solo12.urdf");
    Model::from_urdf(p, base).unwrap()
}

fn vee(s: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(s[(2, 1)] - s[(1, 2)], s[(0, 2)] - s[(2, 0)], s[(1, 0)] - s[(0, 1)]) * 0.5
}

#[test]
fn frame_and_com_jacobians_match_finite_differences() {
    for base in [BaseKind::Floating, BaseKind::Fixed] {
        let m = model(base);
        let mut d = Data::new(&m);
        let mut q = DVector::zeros(m.nq);
        random_configuration(&m, 11, &mut q).unwrap();
        let foot = m.frame_id("FL_FOOT").unwrap();
        compute_joint_jacobians(&m, &mut d, &q).unwrap();
        let mut j_lwa = DMatrix::zeros(6, m.nv);
        let mut j_loc = DMatrix::zeros(6, m.nv);
        frame_jacobian(&m, &d, foot, ReferenceFrame::LocalWorldAligned, &mut j_lwa).unwrap();
        frame_jacobian(&m, &d, foot, ReferenceFrame::Local, &mut j_loc).unwrap();
        let jcom = jacobian_center_of_mass(&m, &mut d, &q).unwrap().clone();
        let (mut qp, mut qm) = (q.clone(), q.clone());
        for k in 0..m.nv {
            let mut e = DVector::zeros(m.nv);
            e[k] = 1.0;
            integrate(&m, &q, &e, H, &mut qp).unwrap();
            integrate(&m, &q, &e, -H, &mut qm).unwrap();
            forward_kinematics(&m, &mut d, &qp).unwrap();
            let fp = frame_placement(&m, &d, foot).unwrap();
            let cp = *center_of_mass(&m, &mut d, &qp).unwrap();
            forward_kinematics(&m, &mut d, &qm).unwrap();
            let fm = frame_placement(&m, &d, foot).unwrap();
            let cm = *center_of_mass(&m, &mut d, &qm).unwrap();
            let dp = (fp.translation - fm.translation) / (2.0 * H);
            let w_local = vee(&(fm.rotation.transpose() * fp.rotation)) / (2.0 * H);
            let dc = (cp - cm) / (2.0 * H);
            for r in 0..3 {
                assert!((dp[r] - j_lwa[(r, k)]).abs() < 1e-6, "{base:?} lin col {k}");
                assert!((w_local[r] - j_loc[(3 + r, k)]).abs() < 1e-6, "{base:?} ang col {k}");
                assert!((dc[r] - jcom[(r, k)]).abs() < 1e-6, "{base:?} com col {k}");
            }
        }
    }
}

#[test]
fn drift_is_time_derivative_of_jacobian_times_v() {
    let m = model(BaseKind::Floating);
    let mut d = Data::new(&m);
    let mut q = DVector::zeros(m.nq);
    random_configuration(&m, 5, &mut q).unwrap();
    let v = DVector::from_fn(m.nv, |i, _| 0.3 * (i as f64 + 1.0).sin());
    let foot = m.frame_id("HR_FOOT").unwrap();
    let mut jv = |qq: &DVector<f64>, rf| {
        let mut j = DMatrix::zeros(6, m.nv);
        compute_joint_jacobians(&m, &mut d, qq).unwrap();
        frame_jacobian(&m, &d, foot, rf, &mut j).unwrap();
        j * &v
    };
    let (mut qp, mut qm) = (q.clone(), q.clone());
    integrate(&m, &q, &v, H, &mut qp).unwrap();
    integrate(&m, &q, &v, -H, &mut qm).unwrap();
    for rf in [
        ReferenceFrame::Local,
        ReferenceFrame::World,
        ReferenceFrame::LocalWorldAligned,
    ] {
        let fd = (jv(&qp, rf) - jv(&qm, rf)) / (2.0 * H);
        let mut d2 = Data::new(&m);
        compute_drift_kinematics(&m, &mut d2, &q, &v).unwrap();
        let drift = frame_acceleration(&m, &d2, foot, rf).unwrap();
        for r in 0..6 {
            assert!(
                (fd[r] - drift[r]).abs() < 1e-5,
                "{rf:?} row {r}: {} vs {}",
                fd[r],
                drift[r]
            );
        }
    }
}

#[test]
fn crba_matches_rnea_columns_and_aba_inverts_rnea() {
    let m = model(BaseKind::Floating);
    let mut d = Data::new(&m);
    let mut q = DVector::zeros(m.nq);
    random_configuration(&m, 9, &mut q).unwrap();
    let v = DVector::from_fn(m.nv, |i, _| (i as f64).cos());
    let mass = crba(&m, &mut d, &q).unwrap().clone();
    let g = generalized_gravity(&m, &mut d, &q).unwrap().clone();
    let zero = DVector::zeros(m.nv);
    for k in 0..m.nv {
        let mut e = DVector::zeros(m.nv);
        e[k] = 1.0;
        let col = rnea(&m, &mut d, &q, &zero, &e).unwrap() - &g;
        assert!((col - mass.column(k)).amax() < 1e-10);
    }
    let a = DVector::from_fn(m.nv, |i, _| (i as f64 * 0.7).sin());
    let tau = rnea(&m, &mut d, &q, &v, &a).unwrap().clone();
    let ddq = aba(&m, &mut d, &q, &v, &tau).unwrap();
    assert!((ddq - &a).amax() < 1e-9);
}
