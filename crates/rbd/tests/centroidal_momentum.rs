//! `centroidal_angular_momentum` (per body, from the body velocities) against the
//! angular rows of `centroidal_map · v` (composite inertias, checked against
//! Pinocchio in `pinocchio.rs`): two independent computations of the same vector.

use nalgebra::DVector;
use poise_rbd::*;

#[test]
fn angular_momentum_matches_the_centroidal_map() {
    for robot in ["g1_29dof_rev_1_0", "solo12", "simple_humanoid"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("robots/{robot}.urdf"));
        let model = Model::from_urdf(&path, BaseKind::Floating).unwrap();
        let mut data = Data::new(&model);
        for seed in 0..5u64 {
            let mut q = DVector::zeros(model.nq);
            random_configuration(&model, seed, &mut q).unwrap();
            let v = DVector::from_fn(model.nv, |i, _| 1.5 * (i as f64 * 0.53 + seed as f64).sin());
            let ag = centroidal_map(&model, &mut data, &q).unwrap().clone();
            let h = &ag * &v;
            compute_drift_kinematics(&model, &mut data, &q, &v).unwrap();
            jacobian_center_of_mass(&model, &mut data, &q).unwrap();
            let k = centroidal_angular_momentum(&model, &data);
            let scale = h.rows(3, 3).norm().max(1.0);
            for r in 0..3 {
                assert!(
                    (k[r] - h[3 + r]).abs() < 1e-10 * scale,
                    "{robot} seed {seed} row {r}: {} vs {}",
                    k[r],
                    h[3 + r]
                );
            }
            assert!(k.norm() > 1e-3, "{robot}: a moving robot has angular momentum");
        }
    }
}
