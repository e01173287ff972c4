//! The closed-loop runner of DESIGN §5: tracking without pushes, each failure rule
//! on a constructed case, interruption, observation and setup errors.

use std::sync::atomic::AtomicBool;

use poise_humanoid::LipmConfig;
use poise_mpc_core::{Formulation, Output};
use poise_sim::runner::{AxisTick, FailReason, FailureRules, Outcome, RunError, TickObserver};
use poise_sim::{run, ConstraintMode, Disturbance, NoObserver, RunConfig, RunResult, Scenario, Scheme};

fn config(scheme: Scheme, objective: Output) -> RunConfig {
    RunConfig {
        controller: LipmConfig {
            scheme,
            objective,
            ..LipmConfig::default()
        },
        ..RunConfig::default()
    }
}

fn walk(config: &RunConfig, push: Disturbance) -> RunResult {
    run(&Scenario::walk_10s(), &[push], config, &mut NoObserver, None).expect("valid setup")
}

fn rms(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

/// Without a push every scheme walks the whole 10 s, its COP inside the SP and
/// close to the reference, and it ends standing at 1.6 m. The exceptions are C and
/// D' tracking the COP: their cost does not see the COM at all (the COM mode has
/// eigenvalue e^{wT} > 1 in RESULTS.md's EV column), so the COM falls away while
/// the COP tracks perfectly; the benchmark reports them as failing unpushed. A and B
/// have no COP output (DESIGN §2) and track the CP.
#[test]
fn every_scheme_tracks_walk_10s_without_a_push() {
    for scheme in [Formulation::A, Formulation::B].map(Scheme::Formulation) {
        let r = walk(&config(scheme, Output::Cp), Disturbance::None);
        assert_eq!(r.outcome, Outcome::Survived, "{scheme} CP");
        assert!((r.axes[0].x[999] - 1.6).abs() < 0.01);
    }
    let schemes = [
        Scheme::Formulation(Formulation::C),
        Scheme::Formulation(Formulation::DPrime),
        Scheme::Formulation(Formulation::D),
        Scheme::Formulation(Formulation::E),
        Scheme::EClip,
    ];
    for scheme in schemes {
        for objective in [Output::Cop, Output::Cp] {
            let r = walk(&config(scheme, objective), Disturbance::None);
            let com_blind =
                objective == Output::Cop && matches!(scheme, Scheme::Formulation(Formulation::C | Formulation::DPrime));
            if com_blind {
                let f = r.failure().expect("a COM-blind cost cannot balance");
                assert!(
                    matches!(f.reason, FailReason::Diverged { .. }),
                    "{scheme} {objective}: {f:?}"
                );
                continue;
            }
            assert_eq!(r.outcome, Outcome::Survived, "{scheme} {objective}");
            assert_eq!(r.t.len(), 1000);
            let a = &r.axes[0];
            assert!(
                r.max_sp_usage <= 1.0 + 1e-3 / 0.12,
                "{scheme} {objective}: {}",
                r.max_sp_usage
            );
            let err = rms(&a.p, &a.pref);
            assert!(err < 0.03, "{scheme} {objective}: RMS COP error {err}");
            let last = a.x.len() - 1;
            assert!(
                (a.x[last] - 1.6).abs() < 0.01,
                "{scheme} {objective}: ends at {}",
                a.x[last]
            );
            assert!(a.xd[last].abs() < 0.01);
        }
    }
}

#[test]
fn the_two_axis_walk_sways_and_survives() {
    let cfg = RunConfig::default();
    let r = run(&Scenario::walk_10s_2d(), &[], &cfg, &mut NoObserver, None).unwrap();
    assert_eq!(r.outcome, Outcome::Survived);
    let y = &r.axes[1];
    // The COM sways between the feet but never reaches them.
    let (lo, hi) = y.x.iter().fold((0.0f64, 0.0f64), |(l, h), v| (l.min(*v), h.max(*v)));
    assert!(lo < -0.01 && hi > 0.01 && lo > -0.1 && hi < 0.1, "sway [{lo}, {hi}]");
    // x is the same walk as the 1-D scenario.
    let one_d = walk(&cfg, Disturbance::None);
    assert!(rms(&r.axes[0].x, &one_d.axes[0].x) < 1e-9);
}

#[test]
fn an_infeasible_qp_is_a_failure_under_the_hard_protocol() {
    let r = walk(&RunConfig::default(), Disturbance::impulse(2.4, 4.0));
    let f = r.failure().expect("a 4 m/s² impulse is not rejectable");
    assert!(matches!(f.reason, FailReason::QpNotSolved { axis: 0, .. }), "{f:?}");
    assert!(f.time >= 2.4 && f.time < 2.5, "{f:?}");
    // The trace ends with the failing tick.
    assert!(!r.axes[0].status.last().unwrap().is_optimal());
}

#[test]
fn soft_constraints_fail_only_physically() {
    let cfg = RunConfig {
        controller: LipmConfig {
            constraints: ConstraintMode::Soft,
            ..LipmConfig::default()
        },
        ..RunConfig::default()
    };
    // The hard QP is infeasible after this impulse; the soft one is not, and D survives.
    assert_eq!(walk(&cfg, Disturbance::impulse(2.4, 4.0)).outcome, Outcome::Survived);
    // 2 m/s² for the whole walk needs the COP 0.21 m ahead of the COM: outside the foot.
    let r = walk(&cfg, Disturbance::constant(2.0));
    let f = r.failure().expect("the push is too large physically");
    assert!(
        matches!(f.reason, FailReason::CopOutsideSupport { axis: 0, .. }),
        "soft QPs always solve, so the COP leaves the SP: {f:?}"
    );
    assert!(r.axes[0].status.iter().all(|s| s.is_optimal()));
}

#[test]
fn divergence_rule_triggers() {
    let cfg = RunConfig {
        rules: FailureRules {
            max_tracking_error: 0.01,
            ..FailureRules::default()
        },
        ..RunConfig::default()
    };
    let r = walk(&cfg, Disturbance::None);
    let f = r
        .failure()
        .expect("walking keeps the COM more than 1 cm from the COP reference");
    assert!(matches!(f.reason, FailReason::Diverged { .. }), "{f:?}");
}

#[test]
fn a_push_is_rejected_and_saturation_is_counted() {
    let r = walk(&RunConfig::default(), Disturbance::impulse(2.4, 1.0));
    assert_eq!(r.outcome, Outcome::Survived);
    let a = &r.axes[0];
    // The push is in the measured acceleration at 2.40..2.44 and nowhere else.
    let pushed: Vec<f64> =
        r.t.iter()
            .zip(&a.a_ext)
            .filter(|(_, v)| **v != 0.0)
            .map(|(t, _)| *t)
            .collect();
    assert_eq!(pushed.len(), 5, "{pushed:?}");
    let saturated = a.cop_rate_cmd.iter().filter(|v| v.abs() > 2.0 + 1e-12).count();
    assert_eq!(r.saturated_ticks, saturated);
}

#[test]
fn a_stop_flag_interrupts() {
    let stop = AtomicBool::new(true);
    let r = run(
        &Scenario::walk_10s(),
        &[],
        &RunConfig::default(),
        &mut NoObserver,
        Some(&stop),
    )
    .unwrap();
    assert_eq!(r.outcome, Outcome::Interrupted { time: 0.0 });
    assert!(r.t.is_empty());
}

/// The observer sees exactly the recorded ticks, with the horizon's predicted COP.
#[test]
fn the_observer_sees_every_tick() {
    struct Count {
        ticks: usize,
        sum_p: f64,
        horizon_ok: bool,
    }
    impl TickObserver for Count {
        fn on_tick(&mut self, _t: f64, axes: &[AxisTick<'_>]) {
            self.ticks += 1;
            self.sum_p += axes[0].measurement.p;
            self.horizon_ok &= axes.len() == 1 && axes[0].predicted_cop.len() == 250;
        }
    }
    let mut obs = Count {
        ticks: 0,
        sum_p: 0.0,
        horizon_ok: true,
    };
    let r = run(
        &Scenario::walk_10s(),
        &[Disturbance::impulse(2.4, 0.5)],
        &RunConfig::default(),
        &mut obs,
        None,
    )
    .unwrap();
    assert_eq!(obs.ticks, r.t.len());
    assert!(obs.horizon_ok);
    assert!((obs.sum_p - r.axes[0].p.iter().sum::<f64>()).abs() < 1e-9);
}

#[test]
fn setup_errors_are_typed() {
    let two = [Disturbance::None, Disturbance::None];
    let e = run(
        &Scenario::walk_10s(),
        &two,
        &RunConfig::default(),
        &mut NoObserver,
        None,
    )
    .unwrap_err();
    assert!(matches!(e, RunError::PushCount { got: 2, axes: 1 }));
    let bad = Disturbance::Impulse {
        start: 1.0,
        duration: 0.0,
        accel: 1.0,
    };
    let e = run(
        &Scenario::walk_10s(),
        &[bad],
        &RunConfig::default(),
        &mut NoObserver,
        None,
    )
    .unwrap_err();
    assert!(matches!(e, RunError::Disturbance(_)));
    let cfg = RunConfig {
        controller: LipmConfig {
            pd_max: -1.0,
            ..LipmConfig::default()
        },
        ..RunConfig::default()
    };
    let e = run(&Scenario::walk_10s(), &[], &cfg, &mut NoObserver, None).unwrap_err();
    assert!(matches!(e, RunError::Mpc(_)));
}

#[test]
fn run_config_defaults_are_the_controllers_and_setup_fields_are_refused_in_an_update() {
    let base = RunConfig::default();
    assert_eq!(base, RunConfig::with_controller(poise_humanoid::LipmConfig::default()));
    assert_eq!(base.substeps(0).validate(), Err(RunError::NoSubsteps));
    let looser = base.rules(FailureRules::default().sp_tolerance(2e-3));
    assert_eq!(looser.validate_as_update(&base), Ok(()));
    assert_eq!(
        base.substeps(20).validate_as_update(&base),
        Err(RunError::SetupFieldChanged(poise_settings::SetupFieldChanged {
            field: "substeps"
        }))
    );
}
