//! Every algorithm is allocation-free after `Data::new` (DESIGN §9): a counting
//! global allocator around each call.

use nalgebra::{DMatrix, DVector};
use poise_rbd::*;

#[global_allocator]
static ALLOCATOR: poise_test_support::CountingAllocator = poise_test_support::CountingAllocator;
use poise_test_support::{allocations_in, assert_the_counter_counts};

fn count<R>(name: &str, f: impl FnOnce() -> R) {
    let (_, n) = allocations_in(|| std::hint::black_box(f()));
    assert_eq!(n, 0, "{name} allocated {n} times");
}

#[test]
fn algorithms_do_not_allocate() {
    // The counter sees allocations (so the test can fail).
    assert_the_counter_counts();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/g1_29dof_rev_1_0.urdf");
    for base in [BaseKind::Floating, BaseKind::Fixed] {
        let model = Model::from_urdf(&path, base).unwrap();
        let mut data = Data::new(&model);
        let mut q = DVector::zeros(model.nq);
        random_configuration(&model, 7, &mut q).unwrap();
        let v = DVector::from_fn(model.nv, |i, _| (i as f64 * 0.37).sin());
        let a = DVector::from_fn(model.nv, |i, _| (i as f64 * 0.11).cos());
        let mut jac = DMatrix::zeros(6, model.nv);
        let mut q2 = DVector::zeros(model.nq);
        let foot = model.frame_id("left_ankle_roll_link").unwrap();
        count("rnea", || {
            std::hint::black_box(rnea(&model, &mut data, &q, &v, &a).unwrap())
        });
        count("nonlinear_effects", || {
            std::hint::black_box(nonlinear_effects(&model, &mut data, &q, &v).unwrap())
        });
        count("generalized_gravity", || {
            std::hint::black_box(generalized_gravity(&model, &mut data, &q).unwrap())
        });
        count("crba", || std::hint::black_box(crba(&model, &mut data, &q).unwrap()));
        count("aba", || {
            std::hint::black_box(aba(&model, &mut data, &q, &v, &a).unwrap())
        });
        let fext = vec![Force::new(1.0, 2.0, 3.0, 0.1, 0.2, 0.3); model.njoints()];
        count("aba_with_forces", || {
            std::hint::black_box(aba_with_forces(&model, &mut data, &q, &v, &a, &fext).unwrap())
        });
        count("forward_kinematics", || {
            forward_kinematics(&model, &mut data, &q).unwrap()
        });
        count("forward_kinematics_acc", || {
            forward_kinematics_acc(&model, &mut data, &q, &v, &a).unwrap()
        });
        count("frame_placements", || frame_placements(&model, &mut data));
        count("compute_joint_jacobians", || {
            std::hint::black_box(compute_joint_jacobians(&model, &mut data, &q).unwrap())
        });
        for rf in [
            ReferenceFrame::Local,
            ReferenceFrame::World,
            ReferenceFrame::LocalWorldAligned,
        ] {
            count("frame_jacobian", || {
                frame_jacobian(&model, &data, foot, rf, &mut jac).unwrap()
            });
        }
        count("compute_drift_kinematics", || {
            compute_drift_kinematics(&model, &mut data, &q, &v).unwrap()
        });
        for rf in [
            ReferenceFrame::Local,
            ReferenceFrame::World,
            ReferenceFrame::LocalWorldAligned,
        ] {
            count("frame_acceleration", || {
                std::hint::black_box(frame_acceleration(&model, &data, foot, rf).unwrap())
            });
            count("frame_velocity", || {
                std::hint::black_box(frame_velocity(&model, &data, foot, rf).unwrap())
            });
        }
        count("center_of_mass", || {
            std::hint::black_box(center_of_mass(&model, &mut data, &q).unwrap())
        });
        count("jacobian_center_of_mass", || {
            std::hint::black_box(jacobian_center_of_mass(&model, &mut data, &q).unwrap())
        });
        count("centroidal_map", || {
            std::hint::black_box(centroidal_map(&model, &mut data, &q).unwrap())
        });
        count("integrate", || integrate(&model, &q, &v, 1e-3, &mut q2).unwrap());
        count("random_configuration", || {
            random_configuration(&model, 3, &mut q2).unwrap()
        });
        // Errors are allocation-free too (the controller stays real-time on bad input).
        let short = DVector::zeros(0);
        count("rnea error", || {
            assert!(rnea(&model, &mut data, &short, &v, &a).is_err())
        });
    }
}
