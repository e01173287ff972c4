//! Acceptance tests of the whole-body inverse-dynamics QP (DESIGN §7, paper eqs
//! 22–25) on the Unitree G1: the returned (q̈, τ, f) satisfy the floating-base
//! equations of motion (checked through ABA), the stance feet do not accelerate,
//! cones and torque limits hold, the COM task is met, and failures are bounded.
//! Every test runs for both backends (our dense IPM and Clarabel), and
//! `backends_agree` compares their solutions with each other.

#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector, Vector2, Vector3};
use poise_rbd::*;
use poise_wbc::*;

fn g1() -> Model {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../rbd/robots/g1_29dof_rev_1_0.urdf");
    Model::from_urdf(path, BaseKind::Floating).unwrap()
}

/// Slightly bent knees (feet stay flat: hip pitch + knee + ankle pitch = 0), base
/// at 0.75 m, and a small generic velocity so h and J̇v are exercised.
fn state(model: &Model) -> (DVector<f64>, DVector<f64>) {
    let mut q = neutral(model);
    q[2] = 0.75;
    for side in ["left", "right"] {
        for (j, a) in [("hip_pitch", -0.3), ("knee", 0.6), ("ankle_pitch", -0.3)] {
            let id = model.joint_id(&format!("{side}_{j}_joint")).unwrap();
            q[model.joints[id].idx_q] = a;
        }
    }
    let v = DVector::from_fn(model.nv, |i, _| 0.05 * (i as f64 * 0.7).sin());
    (q, v)
}

struct Check {
    eom: f64,
    aba: f64,
    contact: f64,
    cone: f64,
    torque: f64,
}

/// Independent checks of an output: generalized contact force from the returned
/// foot wrenches through the LWA foot Jacobians (not the QP's corner columns).
fn check(ctl: &WholeBodyController, q: &DVector<f64>, v: &DVector<f64>, out: &WbcOutput) -> Check {
    let model = ctl.model();
    let nv = model.nv;
    let mut d = Data::new(model);
    let mut gen = DVector::zeros(nv);
    for k in 0..out.tau.len() {
        gen[6 + k] = out.tau[k];
    }
    compute_joint_jacobians(model, &mut d, q).unwrap();
    let mut j = DMatrix::zeros(6, nv);
    let mut jf = [DMatrix::zeros(6, nv), DMatrix::zeros(6, nv)];
    for foot in 0..2 {
        frame_jacobian(
            model,
            &d,
            ctl.foot_frames()[foot],
            ReferenceFrame::LocalWorldAligned,
            &mut j,
        )
        .unwrap();
        gen += j.transpose() * out.wrench[foot];
        jf[foot].copy_from(&j);
    }
    let m = crba(model, &mut d, q).unwrap().clone();
    let h = nonlinear_effects(model, &mut d, q, v).unwrap().clone();
    let eom = (&m * &out.qdd + &h - &gen).amax();
    let a = aba(model, &mut d, q, v, &gen).unwrap().clone();
    let aba_err = (&a - &out.qdd).amax();
    compute_drift_kinematics(model, &mut d, q, v).unwrap();
    let mut contact: f64 = 0.0;
    for foot in 0..2 {
        if out.contacts.has(foot) {
            let drift =
                frame_acceleration(model, &d, ctl.foot_frames()[foot], ReferenceFrame::LocalWorldAligned).unwrap();
            // The stance rows ask J q̈ + J̇v = −k J v (k = 0: rigid contact, eq. 24).
            let damping = ctl.config().contact_damping * (&jf[foot] * v);
            contact = contact.max((&jf[foot] * &out.qdd + drift + damping).amax());
        }
    }
    // Cones in the sole frame (flat feet: world z within rounding; use the frame).
    let mu = ctl.config().friction;
    let mut cone: f64 = f64::NEG_INFINITY;
    for foot in 0..2 {
        let r = d.o_m_f[ctl.foot_frames()[foot]].rotation;
        for f in &out.forces[foot] {
            let fl = r.transpose() * f;
            let viol = (fl.x * fl.x + fl.y * fl.y).sqrt() - mu * fl.z;
            cone = cone.max(viol).max(-fl.z);
        }
    }
    let lim = ctl.torque_limits();
    let torque = (0..out.tau.len())
        .map(|k| out.tau[k].abs() - lim[k])
        .fold(f64::NEG_INFINITY, f64::max);
    Check {
        eom,
        aba: aba_err,
        contact,
        cone,
        torque,
    }
}

/// COM acceleration J_com q̈ + J̇_com v, the drift by a central second difference of
/// the COM along q(t) = integrate(q, v t) (constant v: q̈ = 0).
fn com_acc(model: &Model, q: &DVector<f64>, v: &DVector<f64>, qdd: &DVector<f64>) -> Vector3<f64> {
    let mut d = Data::new(model);
    let jc = jacobian_center_of_mass(model, &mut d, q).unwrap().clone();
    let h = 1e-4;
    let mut qp = q.clone();
    let mut qm = q.clone();
    integrate(model, q, v, h, &mut qp).unwrap();
    integrate(model, q, v, -h, &mut qm).unwrap();
    let c0 = *center_of_mass(model, &mut d, q).unwrap();
    let cp = *center_of_mass(model, &mut d, &qp).unwrap();
    let cm = *center_of_mass(model, &mut d, &qm).unwrap();
    let drift = (cp - 2.0 * c0 + cm) / (h * h);
    Vector3::from_iterator((jc * qdd).iter().copied()) + drift
}

fn setup(solver: WbcSolver) -> (WholeBodyController, Data, DVector<f64>, DVector<f64>, WbcReference) {
    setup_with(WbcConfig::default().solver(solver))
}

fn setup_with(cfg: WbcConfig) -> (WholeBodyController, Data, DVector<f64>, DVector<f64>, WbcReference) {
    let model = g1();
    let (q, v) = state(&model);
    let mut data = Data::new(&model);
    let ctl = WholeBodyController::new(model, cfg).unwrap();
    let r = WbcReference::hold(&ctl, &mut data, &q, &v).unwrap();
    (ctl, data, q, v, r)
}

#[test]
fn com_drift_matches_finite_difference() {
    let model = g1();
    let (q, v) = state(&model);
    let v = v * 20.0;
    let mut d = Data::new(&model);
    compute_drift_kinematics(&model, &mut d, &q, &v).unwrap();
    let drift = tasks::com_drift(&model, &d);
    let fd = com_acc(&model, &q, &v, &DVector::zeros(model.nv));
    assert!((drift - fd).amax() < 1e-5 * (1.0 + fd.amax()), "{drift} vs {fd}");
}

#[test]
fn standing_on_both_feet_meets_dynamics_contacts_limits_and_com_task() {
    for solver in WbcSolver::ALL {
        standing_on_both_feet_with(solver);
    }
}

fn standing_on_both_feet_with(solver: WbcSolver) {
    // Rigid stance rows (eq. 24): the feet of `state` move, and with the default
    // velocity damping their deceleration would take part of the COM command.
    let (mut ctl, mut data, q, v, mut r) = setup_with(WbcConfig::default().solver(solver).contact_damping(0.0));
    r.com_acc = Vector3::new(0.1, 0.05, 0.0);
    let out = ctl.step(&mut data, &q, &v, &r).unwrap().clone();
    // Clarabel reaches only its reduced tolerance on this problem (see
    // `backends_agree`); our IPM reaches 1e-10.
    match solver {
        WbcSolver::Ipm => assert_eq!(out.status, WbcStatus::Solved),
        WbcSolver::Clarabel => assert!(out.status.usable(), "{:?}", out.status),
    }
    assert!(!out.fallback);
    let c = check(&ctl, &q, &v, &out);
    println!(
        "{solver:?} two feet: eom {:.2e} aba {:.2e} contact {:.2e} cone {:.2e} torque {:.2e} com err {:.2e} iters {} time {:.2e}",
        c.eom,
        c.aba,
        c.contact,
        c.cone,
        c.torque,
        out.errors.com_acc.amax(),
        out.iterations,
        out.solve_time
    );
    assert!(c.eom < 1e-8, "EoM residual {}", c.eom);
    assert!(c.aba < 1e-8, "ABA mismatch {}", c.aba);
    assert!(c.contact < 1e-8, "contact acceleration {}", c.contact);
    assert!(c.cone < 1e-7, "cone violation {}", c.cone);
    assert!(c.torque < 1e-7, "torque limit violation {}", c.torque);
    // The COM acceleration (independent FD drift) matches the command (PD terms are
    // zero: the reference holds the current COM position and velocity).
    let a = com_acc(ctl.model(), &q, &v, &out.qdd);
    assert!((a - r.com_acc).amax() < 1e-3, "COM acc {a} vs {}", r.com_acc);
    assert!(out.errors.com_acc.amax() < 1e-3);
    // Weight is carried: total normal force ≈ m g (+ m a_z).
    let fz = out.wrench[0].z + out.wrench[1].z;
    let mg = ctl.model().total_mass() * 9.81;
    assert!((fz - mg).abs() < 0.05 * mg, "fz {fz} vs mg {mg}");
    // COPs inside the soles (by construction) and reported.
    assert!(out.cop[0].is_some() && out.cop[1].is_some());
}

#[test]
fn rigid_contact_rows_without_damping() {
    // contact_damping = 0 is the rigid constraint of eq. 24 exactly: J q̈ + J̇v = 0
    // although the feet move (v ≠ 0 at the soles in `state`).
    let (mut ctl, mut data, q, v, mut r) = setup_with(WbcConfig::default().contact_damping(0.0));
    r.com_acc = Vector3::new(0.1, 0.05, 0.0);
    let out = ctl.step(&mut data, &q, &v, &r).unwrap().clone();
    assert_eq!(out.status, WbcStatus::Solved);
    let c = check(&ctl, &q, &v, &out);
    assert!(c.contact < 1e-8, "contact acceleration {}", c.contact);
    assert!(c.eom < 1e-8 && c.aba < 1e-8);
}

#[test]
fn base_orientation_task_turns_the_pelvis_toward_the_reference() {
    // The posture reference pitches the base by 0.05 rad: with the task the base's
    // angular acceleration follows its PD (kp · 0.05 about y), without it the base
    // is left to the other tasks.
    let run = |weight: f64| {
        let mut cfg = WbcConfig::default();
        cfg.weights.base_orientation = weight;
        let (mut ctl, mut data, q, v, mut r) = setup_with(cfg);
        let rotation = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[6], q[3], q[4], q[5]));
        let target = rotation * nalgebra::UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.05);
        let c = target.coords; // (x, y, z, w)
        for (i, x) in [c.x, c.y, c.z, c.w].into_iter().enumerate() {
            r.posture[3 + i] = x;
        }
        let out = ctl.step(&mut data, &q, &v, &r).unwrap().clone();
        assert_eq!(out.status, WbcStatus::Solved);
        (out.errors.base_orientation, out.qdd[4])
    };
    let (err_on, pitch_on) = run(10.0);
    let (err_off, _) = run(0.0);
    let kp = WbcConfig::default().posture_kp;
    assert!(
        err_on < 0.5 * err_off,
        "orientation error {err_on} with the task, {err_off} without"
    );
    assert!(pitch_on > 0.5 * kp * 0.05, "pitch acceleration {pitch_on}");
}

#[test]
fn huge_com_command_is_bounded_and_reported() {
    for solver in WbcSolver::ALL {
        huge_com_command_with(solver);
    }
}

fn huge_com_command_with(solver: WbcSolver) {
    // 100 m/s² sideways needs ~100 m/s² / 9.81 ≫ μ of tangential force: the cones
    // cap it. The COM task is a cost, so the QP stays feasible: status Solved, every
    // constraint holds, and the shortfall is reported in errors.com_acc.
    let (mut ctl, mut data, q, v, mut r) = setup(solver);
    r.com_acc = Vector3::new(0.0, 100.0, 0.0);
    let out = ctl.step(&mut data, &q, &v, &r).unwrap().clone();
    assert!(out.status.usable(), "{:?}", out.status);
    assert!(out.qdd.iter().chain(out.tau.iter()).all(|x| x.is_finite()));
    let c = check(&ctl, &q, &v, &out);
    println!(
        "{solver:?} huge: com err {:.3} eom {:.2e} cone {:.2e}",
        out.errors.com_acc.norm(),
        c.eom,
        c.cone
    );
    assert!(out.errors.com_acc.norm() > 50.0, "{}", out.errors.com_acc);
    assert!(c.eom < 1e-7 && c.contact < 1e-7 && c.cone < 1e-7 && c.torque < 1e-7);
    // Achieved lateral COM acceleration ≤ μ (g + a_z) (friction bound on all feet).
    let a = com_acc(ctl.model(), &q, &v, &out.qdd);
    assert!(a.y.abs() <= ctl.config().friction * (9.81 + a.z) + 1e-3, "{a}");
}

#[test]
fn failed_solve_returns_the_safe_output() {
    for solver in WbcSolver::ALL {
        failed_solve_with(solver);
    }
}

fn failed_solve_with(solver: WbcSolver) {
    let model = g1();
    let (q, v) = state(&model);
    let mut data = Data::new(&model);
    let mut ctl = WholeBodyController::new(model, WbcConfig::default().max_iter(1).solver(solver)).unwrap();
    let r = WbcReference::hold(&ctl, &mut data, &q, &v).unwrap();
    let out = ctl.step(&mut data, &q, &v, &r).unwrap().clone();
    assert_eq!(out.status, WbcStatus::MaxIterations);
    assert!(out.fallback);
    assert!(out.qdd.iter().all(|&x| x == 0.0));
    let lim = ctl.torque_limits();
    assert!((0..out.tau.len()).all(|k| out.tau[k].is_finite() && out.tau[k].abs() <= lim[k]));
    // No feasible solve yet: the forces are zero and tau is clamped gravity torque.
    let g = generalized_gravity(ctl.model(), &mut data, &q).unwrap().clone();
    for k in 0..out.tau.len() {
        assert!((out.tau[k] - g[6 + k].clamp(-lim[k], lim[k])).abs() < 1e-12);
    }
}

#[test]
fn single_foot_stance_is_rigid_and_leaves_the_other_foot_unloaded() {
    for solver in WbcSolver::ALL {
        single_foot_stance_with(solver);
    }
}

fn single_foot_stance_with(solver: WbcSolver) {
    let (mut ctl, mut data, q, v, mut r) = setup(solver);
    for (set, stance) in [(ContactSet::Left, 0), (ContactSet::Right, 1)] {
        r.contacts = set;
        r.com_acc = Vector3::zeros();
        let out = ctl.step(&mut data, &q, &v, &r).unwrap().clone();
        assert!(out.status.usable(), "{:?}", out.status);
        let c = check(&ctl, &q, &v, &out);
        println!(
            "{solver:?} {set:?}: eom {:.2e} aba {:.2e} contact {:.2e} swing err {:.2e}",
            c.eom,
            c.aba,
            c.contact,
            out.errors.swing[1 - stance]
        );
        assert!(c.contact < 1e-8, "stance acceleration {}", c.contact);
        assert!(c.eom < 1e-8 && c.aba < 1e-8);
        assert!(c.cone < 1e-7 && c.torque < 1e-7);
        assert!(out.forces[1 - stance].iter().all(|f| f.norm() == 0.0));
        assert!(out.cop[1 - stance].is_none());
    }
    // And back to both feet.
    r.contacts = ContactSet::Both;
    let out = ctl.step(&mut data, &q, &v, &r).unwrap().clone();
    assert!(out.status.usable());
    assert!(check(&ctl, &q, &v, &out).contact < 1e-8);
}

#[test]
fn bad_reference_is_an_error_and_controller_stays_usable() {
    let (mut ctl, mut data, q, v, mut r) = setup(WbcSolver::Ipm);
    r.com_acc.x = f64::NAN;
    assert_eq!(
        ctl.step(&mut data, &q, &v, &r).unwrap_err(),
        WbcError::NonFiniteReference
    );
    r.com_acc.x = 0.0;
    assert!(ctl.step(&mut data, &q, &v, &r).unwrap().status.usable());
    assert!(WholeBodyController::new(g1(), WbcConfig::default().friction(-1.0)).is_err());
    assert!("qpoases".parse::<WbcSolver>().is_err());
    assert_eq!("clarabel".parse::<WbcSolver>().unwrap(), WbcSolver::Clarabel);
}

/// Weights and gains change on a built controller (`update_config`, DESIGN §7):
/// the next tick equals that of a controller built with the new config, while a
/// change to a field the QPs were built with, or an invalid value, is refused
/// with a typed error and leaves the config as it was.
#[test]
fn update_config_applies_live_weights_and_refuses_setup_fields() {
    let (mut ctl, mut data, q, v, mut r) = setup(WbcSolver::Ipm);
    r.com_acc = Vector3::new(0.1, 0.05, 0.0);
    let before = ctl.step(&mut data, &q, &v, &r).unwrap().clone();
    let weights = WbcWeights::default().posture(2.0).angular_momentum(1.0).com(3e2);
    let tuned = ctl
        .config()
        .clone()
        .weights(weights)
        .com_gains(30.0, 11.0)
        .friction(0.5);
    ctl.update_config(tuned.clone()).unwrap();
    assert_eq!(ctl.config(), &tuned);
    let after = ctl.step(&mut data, &q, &v, &r).unwrap().clone();
    assert!(after.status.usable());
    assert!((&after.tau - &before.tau).amax() > 1e-6, "the update changed nothing");
    let (mut fresh, mut fresh_data, ..) = setup_with(tuned.clone());
    let expected = fresh.step(&mut fresh_data, &q, &v, &r).unwrap();
    assert_eq!(
        (&after.qdd, &after.tau, &after.forces),
        (&expected.qdd, &expected.tau, &expected.forces)
    );

    for (changed, field) in [
        (tuned.clone().solver(WbcSolver::Clarabel), "solver"),
        (tuned.clone().min_normal_force(5.0), "min_normal_force"),
        (tuned.clone().torque_limit_scale(0.5), "torque_limit_scale"),
        (tuned.clone().max_iter(10), "max_iter"),
        (
            tuned.clone().feet([FootConfig::g1(false), FootConfig::g1(true)]),
            "feet",
        ),
    ] {
        assert_eq!(
            ctl.update_config(changed).unwrap_err(),
            WbcError::SetupFieldChanged(poise_settings::SetupFieldChanged { field })
        );
        assert_eq!(ctl.config(), &tuned);
    }
    assert!(matches!(
        ctl.update_config(tuned.clone().weights(weights.swing(-1.0))),
        Err(WbcError::BadSetting {
            name: "weights.swing",
            ..
        })
    ));
    assert_eq!(ctl.config(), &tuned);
    assert!(ctl.step(&mut data, &q, &v, &r).unwrap().status.usable());
}

/// Largest difference between two outputs relative to the size of the quantity:
/// (q̈, τ, forces).
fn difference(a: &WbcOutput, b: &WbcOutput) -> (f64, f64, f64) {
    let rel = |x: f64, scale: f64| x / (1.0 + scale);
    let qdd = rel((&a.qdd - &b.qdd).amax(), a.qdd.amax());
    let tau = rel((&a.tau - &b.tau).amax(), a.tau.amax());
    let mut f: f64 = 0.0;
    let mut fs: f64 = 0.0;
    for foot in 0..2 {
        for c in 0..4 {
            f = f.max((a.forces[foot][c] - b.forces[foot][c]).amax());
            fs = fs.max(a.forces[foot][c].amax());
        }
    }
    (qdd, tau, rel(f, fs))
}

/// The reduced problem's objective ½xᵀPx + qᵀx at an output's (τ, f).
fn objective(ctl: &WholeBodyController, out: &WbcOutput) -> f64 {
    let p = ctl.problem();
    let na = out.tau.len();
    let mut x = DVector::zeros(p.dims.n);
    x.rows_mut(0, na).copy_from(&out.tau);
    let mut o = na;
    for foot in 0..2 {
        if out.contacts.has(foot) {
            for c in 0..4 {
                for a in 0..3 {
                    x[o] = out.forces[foot][c][a];
                    o += 1;
                }
            }
        }
    }
    assert_eq!(o, p.dims.n);
    0.5 * (x.transpose() * &p.p * &x)[0] + p.q.dot(&x)
}

type Case = (&'static str, WbcConfig, fn(&mut WbcReference));

fn cases(base: WbcConfig) -> [Case; 6] {
    [
        ("stand", base.clone(), |r| r.com_acc = Vector3::new(0.1, 0.05, 0.0)),
        ("push", base.clone(), |r| r.com_acc = Vector3::new(-2.0, 3.0, 1.0)),
        ("huge", base.clone(), |r| r.com_acc = Vector3::new(0.0, 100.0, 0.0)),
        ("left", base.clone(), |r| {
            r.contacts = ContactSet::Left;
            r.com_acc = Vector3::new(0.0, 0.2, 0.0);
        }),
        ("cop", base.clone(), |r| {
            r.cop = [Some(Vector2::new(r.com_pos.x + 0.03, r.com_pos.y + 0.1)), None];
        }),
        ("fmin", base.min_normal_force(5.0), |r| {
            r.com_acc = Vector3::new(0.5, 0.0, 0.0)
        }),
    ]
}

/// Runs both backends on a case; checks each output's physics; returns them.
fn both(name: &str, cfg: &WbcConfig, edit: fn(&mut WbcReference)) -> Vec<(WbcOutput, f64)> {
    let mut outs = vec![];
    for solver in WbcSolver::ALL {
        let (mut ctl, mut data, q, v, mut r) = setup_with(cfg.clone().solver(solver));
        edit(&mut r);
        let out = ctl.step(&mut data, &q, &v, &r).unwrap().clone();
        assert!(out.status.usable(), "{name} {solver:?}: {:?}", out.status);
        let c = check(&ctl, &q, &v, &out);
        assert!(c.eom < 1e-8 && c.aba < 1e-8 && c.contact < 1e-8, "{name} {solver:?}");
        assert!(c.cone < 1e-7 && c.torque < 1e-7, "{name} {solver:?}");
        if cfg.min_normal_force > 0.0 {
            for foot in 0..2 {
                for f in &out.forces[foot] {
                    assert!(f.z >= cfg.min_normal_force - 1e-7, "{name}: f_min {}", f.z);
                }
            }
        }
        let obj = objective(&ctl, &out);
        outs.push((out, obj));
    }
    outs
}

/// Our IPM and Clarabel solve the same problem to the same optimum, on standing,
/// lateral-push, infeasible-command, single-stance, COP-tracking and
/// minimum-normal-force cases. With regularisation weights of 1e-3 the optimum
/// is well determined and the solutions agree to 5e-5 relative (measured: ≤ 1.2e-6
/// for q̈ and τ, 1.4e-5 for the corner forces of the infeasible command, whose
/// objective is 1e6: both stop at a relative gap of 1e-10).
#[test]
fn backends_agree() {
    let w = WbcWeights {
        tau_reg: 1e-3,
        force_reg: 1e-3,
        ..Default::default()
    };
    for (name, cfg, edit) in cases(WbcConfig::default().weights(w)) {
        let outs = both(name, &cfg, edit);
        let (dq, dt, df) = difference(&outs[0].0, &outs[1].0);
        println!(
            "{name}: ipm {} it, clarabel {} it ({:?}); rel diff qdd {dq:.1e} tau {dt:.1e} f {df:.1e}",
            outs[0].0.iterations, outs[1].0.iterations, outs[1].0.status
        );
        assert!(dq < 5e-5 && dt < 5e-5 && df < 5e-5, "{name}: {dq:e} {dt:e} {df:e}");
    }
}

/// With the default weights (force regularisation 1e-7) the Hessian's condition
/// number is ~1e13 and the internal force between the feet is nearly free: the two
/// backends can differ along that flat direction (Clarabel stops at its reduced
/// tolerance), so compare objectives: ours is never worse than Clarabel's by more
/// than 1e-9 relative, and they agree to 1e-7.
#[test]
fn backends_reach_the_same_objective() {
    for (name, cfg, edit) in cases(WbcConfig::default()) {
        let outs = both(name, &cfg, edit);
        let (ours, theirs) = (outs[0].1, outs[1].1);
        let scale = 1.0 + theirs.abs();
        println!(
            "{name}: objective ipm {ours:.10e} clarabel {theirs:.10e} ({:?}), rel {:.1e}",
            outs[1].0.status,
            (ours - theirs) / scale
        );
        assert!(ours <= theirs + 1e-9 * scale, "{name}");
        assert!((ours - theirs).abs() < 1e-7 * scale, "{name}");
    }
}

/// Our IPM on a varied sequence: 300 ticks cycling through the contact sets, with
/// COM commands up to 4 m/s², COP references, a swing target and velocities
/// scaled up to 10× the standing ones. Every tick solves (no safe output) and
/// every 25th is checked against the physics.
#[test]
fn ipm_solves_every_tick_of_a_varied_sequence() {
    let (mut ctl, mut data, q, v0, mut r) = setup(WbcSolver::Ipm);
    let sets = [ContactSet::Both, ContactSet::Left, ContactSet::Both, ContactSet::Right];
    let (mut max_it, mut total_it) = (0, 0);
    for k in 0..300 {
        let s = k as f64 * 0.05;
        let v = &v0 * (1.0 + 9.0 * (0.5 + 0.5 * (0.3 * s).sin()));
        r.contacts = sets[(k / 25) % 4];
        r.com_acc = Vector3::new(4.0 * (1.1 * s).sin(), 3.0 * (0.7 * s).cos(), 2.0 * (1.7 * s).sin());
        r.cop = if k % 3 == 0 {
            [Some(Vector2::new(r.com_pos.x, r.com_pos.y + 0.1)), None]
        } else {
            [None, None]
        };
        r.feet[1].placement.translation.z += if k % 50 == 10 { 0.02 } else { 0.0 };
        let out = ctl.step(&mut data, &q, &v, &r).unwrap().clone();
        assert!(out.status.usable() && !out.fallback, "tick {k}: {:?}", out.status);
        max_it = max_it.max(out.iterations);
        total_it += out.iterations;
        if k % 25 == 0 {
            let c = check(&ctl, &q, &v, &out);
            assert!(c.eom < 1e-8 && c.aba < 1e-8 && c.contact < 1e-8, "tick {k}");
            assert!(c.cone < 1e-7 && c.torque < 1e-7, "tick {k}");
        }
    }
    println!("varied: mean {:.1} iterations, max {max_it}", total_it as f64 / 300.0);
}

/// The same tick repeated gives the same answer (the tick keeps no state that
/// changes it: warm starts shorten solves, they do not move the optimum beyond the
/// solver's tolerance), solved every time. How long a tick takes is measured by
/// `cargo bench --bench wbc_tick` (`./scripts/bench_wbc.sh`), never here.
#[test]
fn a_repeated_tick_gives_the_same_answer() {
    for solver in WbcSolver::ALL {
        let (mut ctl, mut data, q, v, mut r) = setup(solver);
        r.com_acc = Vector3::new(0.1, 0.05, 0.0);
        let first = ctl.step(&mut data, &q, &v, &r).unwrap().clone();
        assert!(
            first.status.usable() && !first.fallback,
            "{solver:?}: {:?}",
            first.status
        );
        for k in 0..20 {
            let out = ctl.step(&mut data, &q, &v, &r).unwrap();
            assert!(
                out.status.usable() && !out.fallback,
                "{solver:?} tick {k}: {:?}",
                out.status
            );
            let d = (&out.tau - &first.tau).amax();
            assert!(d < 1e-6, "{solver:?} tick {k}: torques {d} N·m from the first tick's");
        }
    }
}
