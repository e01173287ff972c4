//! A configuration whose free-flyer quaternion is not of unit norm is refused by every
//! algorithm that reads q (it would scale every rotation and the dynamics silently),
//! with the joint named, and the model and data stay usable.

use nalgebra::DVector;
use poise_rbd::*;

fn model() -> Model {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/solo12.urdf");
    Model::from_urdf(p, BaseKind::Floating).unwrap()
}

#[test]
fn a_non_unit_quaternion_is_a_typed_error_everywhere() {
    let model = model();
    let mut data = Data::new(&model);
    let good = neutral(&model);
    let (v, a) = (DVector::zeros(model.nv), DVector::zeros(model.nv));
    for (scale, norm) in [(0.0, 0.0), (1.01, 1.01), (1.0 + 2e-6, 1.0 + 2e-6)] {
        let mut q = good.clone();
        for i in 3..7 {
            q[i] *= scale;
        }
        let refused = |r: Result<(), DynamicsError>, what: &str| match r {
            Err(DynamicsError::NotUnit { joint: 1, norm: got }) => {
                assert!((got - norm).abs() < 1e-12, "{what}: norm {got} for {norm}")
            }
            other => panic!("{what} with a quaternion of norm {norm}: {other:?}"),
        };
        refused(rnea(&model, &mut data, &q, &v, &a).map(|_| ()), "rnea");
        refused(aba(&model, &mut data, &q, &v, &a).map(|_| ()), "aba");
        refused(crba(&model, &mut data, &q).map(|_| ()), "crba");
        refused(center_of_mass(&model, &mut data, &q).map(|_| ()), "center_of_mass");
        refused(forward_kinematics(&model, &mut data, &q), "forward_kinematics");
        refused(
            compute_joint_jacobians(&model, &mut data, &q).map(|_| ()),
            "compute_joint_jacobians",
        );
        let mut out = good.clone();
        refused(integrate(&model, &q, &v, 0.01, &mut out), "integrate");
    }
    // Within the tolerance it is accepted; and the data still works.
    let mut q = good.clone();
    q[6] = 1.0 + 5e-7;
    assert!(rnea(&model, &mut data, &q, &v, &a).is_ok());
    let tau = rnea(&model, &mut data, &good, &v, &a).unwrap().clone();
    let fresh = rnea(&model, &mut Data::new(&model), &good, &v, &a).unwrap().clone();
    assert_eq!(tau, fresh);
}
