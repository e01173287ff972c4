//! The real-time `Mpc`: backends agree with each other and with
//! the exact fast path; every error path returns a typed error and the next tick
//! recovers; infeasible QPs get the documented fallback.

mod common;

use common::{preview_at, rel_close, walk_timeline, Plant};
use poise_mpc_core::{
    BackendKind, BackendSetupError, ClarabelSettings, CommandSource, ConstraintSet, DasSettings, DualActiveSet,
    Formulation, IpmSettings, Measurement, Mpc, MpcConfig, MpcSetupError, Output, Params, Preview, QpBackend, QpStatus,
    SetupFieldChanged, StepError, TickProgress, WarmStart,
};

fn objectives(f: Formulation) -> &'static [Output] {
    match f {
        Formulation::A | Formulation::B => &[Output::Cp],
        _ => &[Output::Cop, Output::Cp],
    }
}

/// A deterministic pseudo-random stream (xorshift), so failures reproduce.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

fn solve(config: MpcConfig, m: &Measurement, preview: &Preview<'_>) -> (Vec<f64>, CommandSource, QpStatus) {
    let mut mpc = Mpc::new(config).expect("config is valid");
    let cmd = mpc.step(m, preview).expect("inputs are valid");
    (cmd.predicted_cop.to_vec(), cmd.source, cmd.status)
}

/// Condensed equals sparse equals our Riccati IPM equals the fast path, on random
/// instances of every formulation, with and without active constraints.
#[test]
fn backends_and_fast_path_agree_for_every_formulation() {
    let params = Params::default().n(60);
    let tl = walk_timeline(&params, 10.0);
    let mut rng = Rng(0x5eed);
    let mut solved_constrained = 0;
    for f in Formulation::ALL {
        for &objective in objectives(f) {
            for trial in 0..4 {
                let k = (rng.uniform(0.0, 900.0)) as usize;
                let preview = preview_at(&tl, objective, k, params.n);
                let p = tl.pref[k] + rng.uniform(-0.05, 0.05);
                let x = p + rng.uniform(-0.03, 0.03);
                let push = if trial % 2 == 0 { 0.0 } else { rng.uniform(-1.5, 1.5) };
                let m = Measurement {
                    x,
                    xd: rng.uniform(-0.3, 0.5),
                    xdd: params.omega().powi(2) * (x - p) + push,
                    p,
                };
                let base = MpcConfig::default()
                    .formulation(f)
                    .objective(objective)
                    .params(params)
                    .fast_path(false);
                let (reference, _, status) = solve(base.backend(BackendKind::ClarabelCondensed), &m, &preview);
                if !status.is_optimal() {
                    continue;
                }
                for kind in [
                    BackendKind::ClarabelSparse,
                    BackendKind::Riccati,
                    BackendKind::DualActiveSet,
                ] {
                    if kind == BackendKind::DualActiveSet && !dual_active_set_applies(base) {
                        continue;
                    }
                    let (cop, _, st) = solve(base.backend(kind), &m, &preview);
                    assert!(st.is_optimal(), "{f} {objective} {kind:?}: {st:?}");
                    let (ok, err) = rel_close(&cop, &reference, 1e-6);
                    assert!(
                        ok,
                        "{f}-{objective} trial {trial} {kind:?} vs condensed: relative error {err:e}"
                    );
                }
                let (cop, source, _) = solve(base.fast_path(true), &m, &preview);
                let (ok, err) = rel_close(&cop, &reference, 1e-6);
                assert!(ok, "{f}-{objective} trial {trial} fast path ({source:?}): {err:e}");
                if source == CommandSource::Solver {
                    solved_constrained += 1;
                }
            }
        }
    }
    assert!(
        solved_constrained >= 5,
        "only {solved_constrained} instances had active constraints"
    );
}

/// Whether the dual active-set backend accepts this config's condensed H. Only A and B
/// may be refused (their H is the ill-conditioned one, DESIGN §4); C, D', D and E must
/// be accepted.
fn dual_active_set_applies(config: MpcConfig) -> bool {
    match Mpc::new(config.backend(BackendKind::DualActiveSet)) {
        Ok(_) => true,
        Err(MpcSetupError::Backend(BackendSetupError::NotPositiveDefinite { .. }))
            if matches!(config.formulation, Formulation::A | Formulation::B) =>
        {
            false
        }
        Err(e) => panic!("{}: {e}", config.formulation),
    }
}

/// At rest in the middle of the first double support nothing is active: the fast
/// path is taken and equals the solver's answer.
#[test]
fn fast_path_is_taken_when_nothing_is_active() {
    let params = Params::default();
    let tl = walk_timeline(&params, 3.0);
    let preview = preview_at(&tl, Output::Cop, 0, params.n);
    let m = Measurement::default();
    let (fast, source, status) = solve(MpcConfig::default(), &m, &preview);
    assert_eq!((source, status), (CommandSource::FastPath, QpStatus::FastPath));
    let (slow, source, _) = solve(MpcConfig::default().fast_path(false), &m, &preview);
    assert_eq!(source, CommandSource::Solver);
    let (ok, err) = rel_close(&fast, &slow, 1e-6);
    assert!(ok, "fast path vs solver: {err:e}");
}

#[test]
fn every_input_error_is_typed_and_the_next_tick_recovers() {
    let params = Params::default();
    let tl = walk_timeline(&params, 3.0);
    let good = preview_at(&tl, Output::Cop, 10, params.n);
    let m = Measurement {
        x: 0.01,
        xd: 0.05,
        xdd: 0.0,
        p: 0.0,
    };
    let mut mpc = Mpc::new(MpcConfig::default()).unwrap();
    let nan = Measurement { xdd: f64::NAN, ..m };
    assert_eq!(
        mpc.step(&nan, &good).unwrap_err(),
        StepError::NonFiniteMeasurement("xdd")
    );
    // A finite but absurd measurement (a unit error) is refused, not turned into a
    // rate command of the same size.
    let fast = Measurement { xd: 1e300, ..m };
    assert!(matches!(
        mpc.step(&fast, &good),
        Err(StepError::MeasurementOutOfRange { name: "xd", .. })
    ));
    let short = Preview {
        reference: &tl.pref[..10],
        ..good
    };
    assert!(matches!(
        mpc.step(&m, &short),
        Err(StepError::PreviewLength {
            name: "reference",
            got: 10,
            ..
        })
    ));
    let mut pmin = good.pmin.to_vec();
    pmin[7] = good.pmax[7] + 0.1;
    let inverted = Preview { pmin: &pmin, ..good };
    assert!(matches!(
        mpc.step(&m, &inverted),
        Err(StepError::InvertedBounds { index: 7, .. })
    ));
    let mut pmax = good.pmax.to_vec();
    pmax[3] = f64::INFINITY;
    let infinite = Preview { pmax: &pmax, ..good };
    assert!(matches!(
        mpc.step(&m, &infinite),
        Err(StepError::NonFinitePreview { name: "pmax", index: 3 })
    ));
    // The controller is unchanged: its next tick equals a fresh controller's.
    let after = mpc.step(&m, &good).unwrap().predicted_cop.to_vec();
    let (fresh, _, _) = solve(MpcConfig::default(), &m, &good);
    assert_eq!(after, fresh);
}

#[test]
fn bad_configs_are_rejected() {
    assert!(Mpc::new(MpcConfig::default().pd_max(0.0)).is_err());
    assert!(Mpc::new(MpcConfig::default().objective(Output::ComVelocity)).is_err());
    assert!(Mpc::new(MpcConfig::default().params(Params::default().dt(-1.0))).is_err());
    assert!(Mpc::new(MpcConfig::default().constraints(ConstraintSet::SoftZmp { weight: f64::NAN })).is_err());
    assert!(Mpc::new(MpcConfig::default().formulation(Formulation::A).objective(Output::Cop)).is_ok());
    // A horizon past the backend's limit is refused before anything is allocated.
    assert!(matches!(
        Mpc::new(MpcConfig::default().horizon(10_000_000)),
        Err(MpcSetupError::HorizonTooLong {
            max: MpcConfig::MAX_HORIZON,
            ..
        })
    ));
    assert!(matches!(
        Mpc::new(MpcConfig::default().horizon(3_000).backend(BackendKind::DualActiveSet)),
        Err(MpcSetupError::HorizonTooLong { max: 2_000, .. })
    ));
}

/// What shapes the QP is fixed once an `Mpc` is built; the backends' settings are not.
#[test]
fn config_updates_refuse_setup_fields() {
    let config = MpcConfig::default();
    assert_eq!(
        config
            .ipm(IpmSettings::default().max_iter(9))
            .validate_as_update(&config),
        Ok(())
    );
    for (field, update) in [
        ("formulation", config.formulation(Formulation::E)),
        ("params", config.horizon(300)),
        ("backend", config.backend(BackendKind::DualActiveSet)),
        ("constraints", config.constraints(ConstraintSet::RateOnly)),
    ] {
        assert_eq!(
            update.validate_as_update(&config),
            Err(MpcSetupError::SetupFieldChanged(SetupFieldChanged { field }))
        );
    }
    assert_eq!(
        config.pd_max(-1.0).validate_as_update(&config.pd_max(-1.0)),
        Err(MpcSetupError::BadPdMax(-1.0))
    );
}

/// `MpcConfig` carries each backend's settings to the backend it builds: an iteration
/// limit of one stops a constrained tick's solve after one iteration, where the
/// defaults solve it in several.
#[test]
fn backend_settings_reach_the_backend() {
    let params = Params::default();
    let tl = walk_timeline(&params, 3.0);
    let preview = preview_at(&tl, Output::Cop, 0, params.n);
    let pushed = Measurement {
        xd: 0.6,
        ..Measurement::default()
    };
    let ipm = IpmSettings::default().dual_start(false).warm_active_set(false);
    let base = MpcConfig::default().fast_path(false).fallback_soft_weight(None);
    let cases = [
        (base.ipm(ipm), base.ipm(ipm.max_iter(1).reduced_tol_factor(1.0))),
        (
            base.backend(BackendKind::DualActiveSet),
            base.backend(BackendKind::DualActiveSet)
                .dual_active_set(DasSettings::default().max_iter(1).warm_start(WarmStart::Off)),
        ),
        (
            base.backend(BackendKind::ClarabelSparse),
            base.backend(BackendKind::ClarabelSparse)
                .clarabel(ClarabelSettings::default().max_iter(1)),
        ),
    ];
    for (default, capped) in cases {
        let kind = default.backend;
        let mut reference = Mpc::new(default).unwrap();
        let full = reference.step(&pushed, &preview).unwrap();
        assert_eq!(
            (full.status, full.source),
            (QpStatus::Solved, CommandSource::Solver),
            "{kind:?}"
        );
        assert!(full.iterations > 1, "{kind:?}: {} iterations", full.iterations);
        let mut mpc = Mpc::new(capped).unwrap();
        assert_eq!(mpc.config().backend_settings, capped.backend_settings);
        let cut = mpc.step(&pushed, &preview).unwrap();
        assert_eq!((cut.status, cut.iterations), (QpStatus::MaxIterations, 1), "{kind:?}");
    }
    // Invalid backend settings are refused at construction, as the backend would.
    assert!(matches!(
        Mpc::new(base.ipm(IpmSettings::default().step_fraction(1.5))),
        Err(MpcSetupError::Backend(BackendSetupError::Ocp(_)))
    ));
}

/// A measured COP 0.18 m beyond the support polygon (say, the preview moved the SP
/// under a foot that landed elsewhere) cannot re-enter it at the rate limit in one
/// step, so the hard QP is infeasible: the status says so, the command is the
/// soft-relaxed optimum, and the next ordinary tick is solved normally.
#[test]
fn infeasible_qp_gets_the_soft_fallback_and_the_controller_recovers() {
    let params = Params::default();
    let tl = walk_timeline(&params, 3.0);
    let preview = preview_at(&tl, Output::Cop, 0, params.n);
    let w2 = params.omega().powi(2);
    let runaway = Measurement {
        x: 0.3,
        xd: 0.0,
        xdd: w2 * (0.3 - 0.3),
        p: 0.3,
    };
    for kind in BackendKind::ALL {
        let mut mpc = Mpc::new(MpcConfig::default().backend(kind)).unwrap();
        let cmd = mpc.step(&runaway, &preview).unwrap();
        assert_eq!(cmd.status, QpStatus::PrimalInfeasible, "{kind:?}");
        assert_eq!(cmd.source, CommandSource::SoftFallback, "{kind:?}");
        assert!(cmd.cop_rate.abs() <= 2.0 + 1e-6, "{kind:?}: rate {}", cmd.cop_rate);
        let ok = mpc.step(&Measurement::default(), &preview).unwrap();
        assert!(ok.status.is_optimal(), "{kind:?}: {:?}", ok.status);
    }
    // Without the soft fallback the previous plan is shifted; without one, hold.
    let mut mpc = Mpc::new(MpcConfig::default().fallback_soft_weight(None)).unwrap();
    assert_eq!(mpc.step(&runaway, &preview).unwrap().source, CommandSource::Hold);
    mpc.step(&Measurement::default(), &preview).unwrap();
    assert_eq!(mpc.step(&runaway, &preview).unwrap().source, CommandSource::ShiftedPlan);
}

/// Hold (no QP solved, no previous plan) keeps the COP where it is: its COP-rate
/// command is 0 for every formulation, even for a COM running at 5 m/s, where a zero
/// input would command D's rate ẋ = 5 m/s against pd_max = 2 (and A's and B's a jump
/// of the COP to 0).
#[test]
fn hold_commands_a_still_cop() {
    let params = Params::default();
    let tl = walk_timeline(&params, 3.0);
    let w2 = params.omega().powi(2);
    // The COP 0.18 m outside the support, further than the rate limit lets it come
    // back in one tick: every formulation's hard QP is infeasible.
    let runaway = Measurement {
        x: 0.3,
        xd: 5.0,
        xdd: w2 * (0.3 - 0.3),
        p: 0.3,
    };
    for formulation in Formulation::ALL {
        let objective = if matches!(formulation, Formulation::A | Formulation::B) {
            Output::Cp
        } else {
            Output::Cop
        };
        let preview = preview_at(&tl, objective, 0, params.n);
        let config = MpcConfig::default()
            .formulation(formulation)
            .objective(objective)
            .fallback_soft_weight(None);
        let mut mpc = Mpc::new(config).unwrap();
        let cmd = mpc.step(&runaway, &preview).unwrap();
        assert_eq!(cmd.source, CommandSource::Hold, "{formulation:?}: {:?}", cmd.status);
        assert!(
            cmd.cop_rate.abs() < 1e-9,
            "{formulation:?}: hold commands {} m/s",
            cmd.cop_rate
        );
        // D's rate is the one at t_k: its jerk moves the COP by u T³/6 in the tick.
        assert!(
            (cmd.next_cop - runaway.p).abs() < 1e-4,
            "{formulation:?}: next COP {}",
            cmd.next_cop
        );
    }
}

/// With soft ZMP constraints the same state is simply solved.
#[test]
fn soft_constraints_always_have_a_solution() {
    let params = Params::default();
    let tl = walk_timeline(&params, 3.0);
    let preview = preview_at(&tl, Output::Cop, 0, params.n);
    let runaway = Measurement {
        x: 0.3,
        xd: 0.0,
        xdd: 0.0,
        p: 0.3,
    };
    // The COP starts 0.3 m outside the support and moves at most 2 m/s: the hard QP
    // is infeasible, so every soft optimum leaves the support. They are one optimum:
    // every backend's first input and predicted COP equal the first backend's.
    let mut first: Option<(BackendKind, f64, Vec<f64>)> = None;
    for kind in BackendKind::ALL {
        let mut mpc = Mpc::new(MpcConfig::default().backend(kind).constraints(ConstraintSet::soft())).unwrap();
        let cmd = mpc.step(&runaway, &preview).unwrap();
        assert_eq!(cmd.status, QpStatus::Solved, "{kind:?}");
        let violation: f64 = cmd
            .predicted_cop
            .iter()
            .zip(preview.pmin.iter().zip(preview.pmax))
            .map(|(p, (lo, hi))| (lo - p).max(0.0) + (p - hi).max(0.0))
            .sum();
        assert!(
            violation > 1e-2,
            "{kind:?}: the soft optimum leaves the support by only {violation}"
        );
        match &first {
            None => first = Some((kind, cmd.u0, cmd.predicted_cop.to_vec())),
            Some((reference, u0, cop)) => {
                let (close, rel) = rel_close(&[cmd.u0], &[*u0], 1e-4);
                assert!(close, "{kind:?} u0 {} against {reference:?}'s {u0} ({rel:.1e})", cmd.u0);
                let d = cmd
                    .predicted_cop
                    .iter()
                    .zip(cop)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(d < 1e-4, "{kind:?}: predicted COP {d} m from {reference:?}'s");
            }
        }
    }
}

/// A fresh controller with soft COP bounds and the COM already running at 0.5–10 m/s
/// (the strong first ticks of issue 21): the default Riccati IPM solves each soft QP
/// within its default 50 iterations (before its soft start, 2 m/s and faster hit the
/// limit and fell to "hold"), to Clarabel's answer, and within a third more iterations
/// than Clarabel; the dual active set, one side per iteration, solves them too within
/// its default limit. Every command stays within the actuator's ±pd_max.
#[test]
fn soft_qps_of_fast_fresh_starts_are_solved_by_every_backend() {
    let params = Params::default();
    let n = params.n;
    let (zero, lo, hi) = (vec![0.0; n], vec![-0.1; n], vec![0.1; n]);
    let preview = Preview {
        reference: &zero,
        pmin: &lo,
        pmax: &hi,
    };
    let config = MpcConfig::default().constraints(ConstraintSet::soft());
    let (mut ipm_total, mut clarabel_total) = (0, 0);
    for xd in [0.5, 1.0, 2.0, 3.0, 5.0, 10.0] {
        let m = Measurement {
            x: 0.0,
            xd,
            xdd: 0.0,
            p: 0.0,
        };
        let mut clarabel = Mpc::new(config.backend(BackendKind::ClarabelSparse)).unwrap();
        let reference = clarabel.step(&m, &preview).unwrap();
        assert_eq!(reference.status, QpStatus::Solved, "xd {xd}: Clarabel");
        clarabel_total += reference.iterations;
        for kind in [BackendKind::Riccati, BackendKind::DualActiveSet] {
            let mut mpc = Mpc::new(config.backend(kind)).unwrap();
            let cmd = mpc.step(&m, &preview).unwrap();
            assert_eq!(
                (cmd.status, cmd.source),
                (QpStatus::Solved, CommandSource::Solver),
                "xd {xd}: {kind:?} after {} iterations",
                cmd.iterations
            );
            let (close, rel) = rel_close(cmd.inputs, reference.inputs, 1e-6);
            assert!(close, "xd {xd}: {kind:?} inputs {rel:.1e} from Clarabel's");
            assert!(
                cmd.cop_rate.abs() <= 2.0 + 1e-6,
                "xd {xd}: {kind:?} rate {}",
                cmd.cop_rate
            );
            if kind == BackendKind::Riccati {
                ipm_total += cmd.iterations;
            }
        }
    }
    assert!(
        3 * ipm_total <= 4 * clarabel_total,
        "Riccati IPM {ipm_total} iterations against Clarabel's {clarabel_total}"
    );
}

/// D/COP walks walk-10s in closed loop and keeps the COP in the support polygon.
#[test]
fn d_cop_walks_walk_10s_in_closed_loop() {
    let params = Params::default();
    let tl = walk_timeline(&params, 10.0);
    let mut mpc = Mpc::new(MpcConfig::default()).unwrap();
    let mut plant = Plant::new(&params);
    for k in 0..1000 {
        let preview = preview_at(&tl, Output::Cop, k, params.n);
        let cmd = mpc.step(&plant.measure(0.0), &preview).unwrap();
        assert!(cmd.status.is_optimal(), "tick {k}: {:?}", cmd.status);
        plant.step(cmd.cop_rate.clamp(-2.0, 2.0), 0.0, params.dt);
        assert!(
            plant.p >= tl.pmin[k + 1] - 1e-3 && plant.p <= tl.pmax[k + 1] + 1e-3,
            "tick {k}: COP {}",
            plant.p
        );
    }
    assert!((plant.x - 1.6).abs() < 0.02, "final COM {}", plant.x);
}

/// The dual active-set backend on every constraint set, in closed loop with pushes: each
/// tick's answer (warm-started from the last active set, the default, and shifted by a
/// stage) equals a cold solve of the same QP, statuses included; soft and rate-only QPs
/// are always solved. Formulations C, D and E.
#[test]
fn dual_active_set_warm_start_equals_cold_in_closed_loop() {
    let params = Params::default().n(100);
    let tl = walk_timeline(&params, 10.0);
    let mut checked = [0usize; 3];
    for (f, constraints) in [
        (Formulation::D, ConstraintSet::ZmpAndRate),
        (Formulation::D, ConstraintSet::soft()),
        (Formulation::D, ConstraintSet::SoftZmp { weight: 0.2 }),
        (Formulation::E, ConstraintSet::ZmpAndRate),
        (Formulation::C, ConstraintSet::RateOnly),
    ] {
        let config = MpcConfig::default()
            .formulation(f)
            .params(params)
            .constraints(constraints)
            .backend(BackendKind::DualActiveSet)
            .fast_path(false);
        let mut mpc = Mpc::new(config).unwrap();
        let cold_settings = DasSettings::default().warm_start(WarmStart::Off);
        let mut cold = DualActiveSet::new(mpc.last_qp(), cold_settings).unwrap();
        let mut shifted =
            DualActiveSet::new(mpc.last_qp(), DasSettings::default().warm_start(WarmStart::Shifted)).unwrap();
        let mut plant = Plant::new(&params);
        let (mut it_warm, mut it_cold, mut it_shifted) = (0u32, 0u32, 0u32);
        for k in 0..400 {
            let push = match k {
                150..=154 | 250..=254 => 2.0,
                300..=340 => -0.4,
                _ => 0.0,
            };
            let preview = preview_at(&tl, Output::Cop, k, params.n);
            let cmd = mpc.step(&plant.measure(push), &preview).unwrap();
            let (status, source, iterations) = (cmd.status, cmd.source, cmd.iterations);
            let inputs = cmd.inputs.to_vec();
            let cop_rate = cmd.cop_rate;
            let qp = mpc.last_qp();
            let ic = cold.solve(qp);
            let is = shifted.solve(qp);
            assert_eq!(ic.status, status, "{f} {constraints:?} tick {k}");
            assert_eq!(is.status, status, "{f} {constraints:?} tick {k} shifted");
            if source == CommandSource::Solver {
                let (ok, err) = rel_close(&inputs, cold.inputs().as_slice(), 1e-9);
                assert!(ok, "{f} {constraints:?} tick {k}: warm vs cold {err:e}");
                let (ok, err) = rel_close(shifted.inputs().as_slice(), cold.inputs().as_slice(), 1e-9);
                assert!(ok, "{f} {constraints:?} tick {k}: shifted vs cold {err:e}");
                it_warm += iterations;
                it_cold += ic.iterations;
                it_shifted += is.iterations;
                checked[0] += 1;
            }
            if constraints != ConstraintSet::ZmpAndRate {
                assert!(status.is_optimal(), "{f} {constraints:?} tick {k}: {status:?}");
            }
            if status == QpStatus::PrimalInfeasible {
                checked[1] += 1;
            }
            if status == QpStatus::Solved && iterations > 0 {
                checked[2] += 1;
            }
            plant.step(cop_rate.clamp(-2.0, 2.0), push, params.dt);
        }
        println!(
            "{f} {constraints:?}: iterations warm (unshifted, default) {it_warm}, shifted {it_shifted}, cold {it_cold}"
        );
        // The default warm start is the one that helps (iteration counts, not timing).
        assert!(it_warm <= it_shifted && it_warm <= it_cold, "{f} {constraints:?}");
    }
    assert!(checked[0] > 1000 && checked[1] > 0 && checked[2] > 200, "{checked:?}");
}

/// A tick in slices (`begin` + `advance`, a few solver iterations per call) returns
/// exactly what `step` returns, in closed loop with pushes, on a tick whose hard QP is
/// infeasible (soft fallback, spread over slices too), and after an input error; a
/// controller that cannot pause (Clarabel) finishes in `begin`.
#[test]
fn a_tick_in_slices_equals_one_step() {
    let params = Params::default();
    let tl = walk_timeline(&params, 10.0);
    let w2 = params.omega().powi(2);
    let runaway = Measurement {
        x: 0.3,
        xd: 0.0,
        xdd: w2 * (0.3 - 0.3),
        p: 0.3,
    };
    for (constraints, slice) in [
        (ConstraintSet::ZmpAndRate, 2),
        (ConstraintSet::soft(), 3),
        (ConstraintSet::ZmpAndRate, 0),
    ] {
        let config = MpcConfig::default().constraints(constraints);
        let mut whole = Mpc::new(config).unwrap();
        let mut sliced = Mpc::new(config).unwrap();
        let mut plant = Plant::new(&params);
        let mut slices_seen = 0;
        for k in 0..300 {
            let push = match k {
                100..=104 => 2.0,
                200..=203 => -1.5,
                _ => 0.0,
            };
            let preview = preview_at(&tl, Output::Cop, k, params.n);
            let m = if k == 150 { runaway } else { plant.measure(push) };
            let reference = whole.step(&m, &preview).unwrap();
            let (status, source, iterations) = (reference.status, reference.source, reference.iterations);
            let (inputs, cop_rate) = (reference.inputs.to_vec(), reference.cop_rate);
            let mut progress = sliced.begin(&m, &preview, slice).unwrap();
            let mut calls = 1;
            while progress == TickProgress::Running {
                assert!(sliced.in_progress() && sliced.command().is_none(), "tick {k}");
                progress = sliced.advance(slice.max(1));
                calls += 1;
            }
            slices_seen += calls - 1;
            let got = sliced.command().expect("a finished tick has its command");
            assert_eq!(
                (got.status, got.source, got.iterations),
                (status, source, iterations),
                "tick {k}"
            );
            assert_eq!(got.inputs, &inputs[..], "tick {k}");
            assert_eq!(got.cop_rate, cop_rate, "tick {k}");
            if k == 150 && constraints.has_hard_zmp() {
                assert_eq!(
                    (status, source),
                    (QpStatus::PrimalInfeasible, CommandSource::SoftFallback)
                );
                assert!(calls > 2, "the fallback ran in slices too: {calls} calls");
            }
            if k == 160 {
                // An error abandons nothing it should not: the next tick works.
                let bad = Measurement { x: f64::NAN, ..m };
                assert!(sliced.begin(&bad, &preview, slice).is_err());
                assert!(!sliced.in_progress());
            }
            plant.step(cop_rate.clamp(-2.0, 2.0), push, params.dt);
        }
        assert!(slices_seen > 20, "{constraints:?}: only {slices_seen} extra slices");
    }
    let mut clarabel = Mpc::new(MpcConfig::default().backend(BackendKind::ClarabelSparse)).unwrap();
    let preview = preview_at(&tl, Output::Cop, 0, params.n);
    assert_eq!(clarabel.begin(&runaway, &preview, 1).unwrap(), TickProgress::Ready);
    assert_eq!(clarabel.command().unwrap().source, CommandSource::SoftFallback);
}

/// The Riccati IPM's warm active set (the default: each QP first tries the last solved
/// QP's active set one stage on) in closed loop with pushes, hard and soft constraints:
/// every tick equals a cold solve of the same QP (warm active set off), statuses
/// included (to 1e-6 in u with hard rows; with soft ones, whose QP is flat along u, no
/// worse than 1e-8 in the objective and to 1e-4 in u), and most constrained ticks after
/// the first of a stretch take the warm path (at most 4 equality-constrained solves,
/// against 5–30 IPM iterations).
#[test]
fn riccati_warm_active_set_equals_cold_in_closed_loop() {
    use poise_mpc_core::{IpmSettings, RiccatiIpm};
    let params = Params::default();
    let tl = walk_timeline(&params, 10.0);
    for constraints in [ConstraintSet::ZmpAndRate, ConstraintSet::soft()] {
        let mut mpc = Mpc::new(MpcConfig::default().constraints(constraints)).unwrap();
        let mut cold = RiccatiIpm::new(mpc.last_qp(), IpmSettings::default().warm_active_set(false)).unwrap();
        let mut plant = Plant::new(&params);
        let (mut solved, mut warm) = (0, 0);
        for k in 0..450 {
            let push = match k {
                240..=244 | 260..=264 | 280..=284 => 1.0,
                350..=352 => -2.5,
                _ => 0.0,
            };
            let preview = preview_at(&tl, Output::Cop, k, params.n);
            let cmd = mpc.step(&plant.measure(push), &preview).unwrap();
            let (status, source, iterations, cop_rate) = (cmd.status, cmd.source, cmd.iterations, cmd.cop_rate);
            let inputs = cmd.inputs.to_vec();
            if source == CommandSource::Solver {
                let qp = mpc.last_qp();
                let u = nalgebra::DMatrix::from_row_slice(1, inputs.len(), &inputs);
                let mut x = nalgebra::DMatrix::zeros(qp.dims.nx, qp.dims.n + 1);
                poise_mpc_core::CondensedOcp::rollout(qp, &u, &mut x);
                let objective = qp.objective(&x, &u);
                let info = cold.solve(qp);
                assert_eq!(info.status, status, "{constraints:?} tick {k}");
                // Soft rows leave the IPM's u less exact along flat directions (R/Q =
                // 1e-6), and ρ_soft = 1e4 turns tolerance-level differences in violation
                // into ~1e-9 of the objective: there the warm point must be no worse than
                // 1e-8 in the objective, which is what decides optimality on such a flat
                // QP, and within 1e-4 in u.
                let soft = constraints != ConstraintSet::ZmpAndRate;
                let (ok, err) = rel_close(&inputs, cold.inputs().as_slice(), if soft { 1e-4 } else { 1e-6 });
                assert!(
                    objective <= info.objective + 1e-8 * (1.0 + info.objective.abs()),
                    "{constraints:?} tick {k}: objective {objective} vs cold {}",
                    info.objective
                );
                assert!(ok, "{constraints:?} tick {k}: warm vs cold {err:e}");
                solved += 1;
                warm += usize::from(iterations <= 4);
            }
            plant.step(cop_rate.clamp(-2.0, 2.0), push, params.dt);
        }
        assert!(
            solved >= 20 && warm * 2 >= solved,
            "{constraints:?}: {warm} warm of {solved}"
        );
    }
}

/// `Mpc::reset` resets the backends too: the same QP solved again after a reset takes
/// the same path as the first time (the Riccati IPM's warm active set forgotten).
#[test]
fn reset_makes_the_next_solve_a_first_one() {
    let params = Params::default();
    let tl = walk_timeline(&params, 10.0);
    // The first tick after a 1 m/s² push whose QP has active constraints.
    let mut probe = Mpc::new(MpcConfig::default()).unwrap();
    let mut plant = Plant::new(&params);
    let (mut pushed, mut k_hard) = (Measurement::default(), 0);
    for k in 0..300 {
        let push = if (240..245).contains(&k) { 1.0 } else { 0.0 };
        let m = plant.measure(push);
        let cmd = probe.step(&m, &preview_at(&tl, Output::Cop, k, params.n)).unwrap();
        if cmd.source == CommandSource::Solver {
            (pushed, k_hard) = (m, k);
            break;
        }
        plant.step(cmd.cop_rate.clamp(-2.0, 2.0), push, params.dt);
    }
    assert!(k_hard > 0, "no constrained tick");
    let preview = preview_at(&tl, Output::Cop, k_hard, params.n);
    let mut mpc = Mpc::new(MpcConfig::default().fast_path(false)).unwrap();
    let first = mpc.step(&pushed, &preview).unwrap();
    let (status, iterations, inputs) = (first.status, first.iterations, first.inputs.to_vec());
    assert_eq!(status, QpStatus::Solved);
    assert!(iterations > 4, "the first solve runs the IPM ({iterations} iterations)");
    mpc.reset();
    let again = mpc.step(&pushed, &preview).unwrap();
    assert_eq!((again.status, again.iterations), (status, iterations));
    assert_eq!(again.inputs, &inputs[..]);
}

/// `TwoAxisMpc` (y on a worker thread) gives each axis the very command of its own
/// `Mpc` stepped alone, bit for bit, in closed loop with pushes on both axes,
/// infeasible ticks, input errors on either axis and a reset; an error on one axis
/// leaves the other's command unchanged.
#[test]
fn two_axes_on_two_threads_equal_two_controllers() {
    use poise_mpc_core::{AxisError, TwoAxisMpc, TwoAxisSettings};
    let config = MpcConfig::default();
    let params = config.params;
    let n = params.n;
    let tl = walk_timeline(&params, 10.0);
    let mut pair = TwoAxisMpc::symmetric(config, TwoAxisSettings::default()).unwrap();
    let (mut alone_x, mut alone_y) = (Mpc::new(config).unwrap(), Mpc::new(config).unwrap());
    let (mut px, mut py) = (Plant::new(&params), Plant::new(&params));
    let shifted_min: Vec<f64> = tl.pmin.iter().map(|v| v + 0.4).collect();
    let shifted_max: Vec<f64> = tl.pmax.iter().map(|v| v + 0.4).collect();
    let bad = Measurement {
        xd: f64::INFINITY,
        ..Measurement::default()
    };
    let mut solver_ticks = 0;
    for k in 0..420 {
        let (push_x, push_y) = match k {
            240..=244 => (1.5, 0.0),
            260..=264 => (1.0, -1.5),
            330..=334 => (0.0, 2.0),
            _ => (0.0, 0.0),
        };
        let (mx, my) = (px.measure(push_x), py.measure(push_y));
        let preview = preview_at(&tl, Output::Cop, k, n);
        let py_k = if k == 300 {
            Preview {
                pmin: &shifted_min[k + 1..k + 1 + n],
                pmax: &shifted_max[k + 1..k + 1 + n],
                ..preview
            }
        } else {
            preview
        };
        if k == 350 {
            pair.reset();
            alone_x.reset();
            alone_y.reset();
        }
        if k % 61 == 7 {
            // Errors on one axis at a time: the other axis ticks as usual.
            let (x_bad, y_bad) = if k % 2 == 0 { (&bad, &my) } else { (&mx, &bad) };
            let cmds = pair.step(x_bad, &preview, y_bad, &py_k);
            let (ex, ey) = (alone_x.step(x_bad, &preview), alone_y.step(y_bad, &py_k));
            assert_eq!(
                cmds.x.as_ref().err(),
                ex.as_ref().err().map(|&e| AxisError::Step(e)).as_ref()
            );
            assert_eq!(
                cmds.y.as_ref().err(),
                ey.as_ref().err().map(|&e| AxisError::Step(e)).as_ref()
            );
        }
        let cmds = pair.step(&mx, &preview, &my, &py_k);
        let (cx, cy) = (cmds.x.unwrap(), cmds.y.unwrap());
        let (ax, ay) = (alone_x.step(&mx, &preview).unwrap(), alone_y.step(&my, &py_k).unwrap());
        for (axis, got, want) in [("x", &cx, &ax), ("y", &cy, &ay)] {
            assert_eq!(
                (got.status, got.source, got.iterations, got.cop_rate.to_bits()),
                (want.status, want.source, want.iterations, want.cop_rate.to_bits()),
                "{axis} tick {k}"
            );
            assert!(
                got.inputs == want.inputs && got.predicted_cop == want.predicted_cop,
                "{axis} tick {k}"
            );
        }
        solver_ticks +=
            usize::from(cx.source != CommandSource::FastPath) + usize::from(cy.source != CommandSource::FastPath);
        let (ux, uy) = (cx.cop_rate, cy.cop_rate);
        px.step(ux.clamp(-2.0, 2.0), push_x, params.dt);
        py.step(uy.clamp(-2.0, 2.0), push_y, params.dt);
    }
    assert!(solver_ticks > 20, "{solver_ticks} solver ticks");
    assert!(pair.y().is_some());
}
