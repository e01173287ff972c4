//! Cross-formulation checks (DESIGN §2): C, D' and D describe the same
//! physical LIPM, so for the same undisturbed motion they predict the same COP and
//! capture point; E agrees with D on consistent states.

use nalgebra::DVector;
use poise::mpc::{Formulation, LipmModel, Output, Params};

fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt();
    let den: f64 = b.iter().map(|y| y * y).sum::<f64>().sqrt();
    num / den
}

/// Runs `model` from `x0` under `inputs` and records `output` after every step.
fn simulate(model: &LipmModel, x0: DVector<f64>, inputs: &[f64], output: Output) -> Vec<f64> {
    let c = model.output_row(output).unwrap();
    let mut x = x0;
    inputs
        .iter()
        .map(|&u| {
            x = model.step(&x, u);
            (&c * &x)[0]
        })
        .collect()
}

/// A consistent initial state: at rest-ish, xdd = w² (x − p).
const X0: f64 = 0.02;
const XD0: f64 = 0.15;
const P0: f64 = -0.01;

fn inputs(n: usize, scale: f64) -> Vec<f64> {
    (0..n)
        .map(|k| scale * ((0.05 * k as f64).sin() + 0.3 * (0.21 * k as f64).cos()))
        .collect()
}

#[test]
fn d_prime_equals_c_for_the_same_cop_rate() {
    let params = Params::default();
    let w2 = params.omega().powi(2);
    let c = LipmModel::new(Formulation::C, &params).unwrap();
    let dp = LipmModel::new(Formulation::DPrime, &params).unwrap();
    let pd = inputs(300, 0.4);
    for output in [Output::Cop, Output::Cp] {
        let zc = simulate(&c, DVector::from_row_slice(&[X0, XD0, P0]), &pd, output);
        let zd = simulate(
            &dp,
            DVector::from_row_slice(&[X0, XD0, w2 * (X0 - P0), P0]),
            &pd,
            output,
        );
        let err = rel_err(&zd, &zc);
        assert!(err < 1e-12, "{output}: D' vs C relative error {err:e}");
    }
}

/// D under a piecewise-constant jerk moves the COP along a cubic within each step.
/// Integrating C's continuous LIPM, xdd = w² (x − p(t)), with RK4 on that COP path
/// must land on D's own COM state: D is the LIPM, not an approximation of it.
#[test]
fn d_follows_the_lipm_driven_by_its_own_cop() {
    let params = Params::default();
    let (w2, k, dt) = (params.omega().powi(2), params.zc_over_g(), params.dt);
    let d = LipmModel::new(Formulation::D, &params).unwrap();
    let jerk = inputs(400, 3.0);
    let mut s = DVector::from_row_slice(&[X0, XD0, w2 * (X0 - P0), P0]);
    let (mut x, mut xd) = (X0, XD0);
    let substeps = 50;
    let h = dt / substeps as f64;
    let (mut d_cp, mut lipm_cp) = (Vec::new(), Vec::new());
    for &u in &jerk {
        // The COP within the step, from D's state at its start.
        let (p0, xd0, xdd0) = (s[3], s[1], s[2]);
        let cop = |tau: f64| p0 + xd0 * tau + xdd0 * tau * tau / 2.0 + u * tau.powi(3) / 6.0 - k * u * tau;
        let f = |tau: f64, x: f64, xd: f64| (xd, w2 * (x - cop(tau)));
        (x, xd) = poise_test_support::rk4(f, x, xd, h, substeps);
        s = d.step(&s, u);
        // The LIPM invariant holds at every sample.
        let residual = s[2] - w2 * (s[0] - s[3]);
        assert!(residual.abs() < 1e-12, "invariant residual {residual:e}");
        d_cp.push(s[0] + s[1] / params.omega());
        lipm_cp.push(x + xd / params.omega());
    }
    let err = rel_err(&d_cp, &lipm_cp);
    assert!(err < 1e-10, "D vs LIPM capture point, relative error {err:e}");
}

/// On consistent states D's COP state equals the cart-table COP x − (zc/g) xdd, so
/// D and E predict the same COP and CP for the same jerk.
#[test]
fn d_equals_e_on_consistent_states() {
    let params = Params::default();
    let w2 = params.omega().powi(2);
    let d = LipmModel::new(Formulation::D, &params).unwrap();
    let e = LipmModel::new(Formulation::E, &params).unwrap();
    let jerk = inputs(300, 2.0);
    let xdd0 = w2 * (X0 - P0);
    for output in [Output::Cop, Output::Cp] {
        let zd = simulate(&d, DVector::from_row_slice(&[X0, XD0, xdd0, P0]), &jerk, output);
        let ze = simulate(&e, DVector::from_row_slice(&[X0, XD0, xdd0]), &jerk, output);
        let err = rel_err(&zd, &ze);
        assert!(err < 1e-12, "{output}: D vs E relative error {err:e}");
    }
}

/// With a push the two part ways: D keeps the unexplained acceleration as a
/// persisting residual, while E reads the same acceleration as a COP shift.
#[test]
fn d_and_e_part_ways_when_acceleration_is_unexplained() {
    let params = Params::default();
    let w2 = params.omega().powi(2);
    let push = 0.5;
    let d = LipmModel::new(Formulation::D, &params).unwrap();
    let e = LipmModel::new(Formulation::E, &params).unwrap();
    let xdd = w2 * (X0 - P0) + push;
    let zd = simulate(&d, DVector::from_row_slice(&[X0, XD0, xdd, P0]), &[0.0], Output::Cop);
    let ze = simulate(&e, DVector::from_row_slice(&[X0, XD0, xdd]), &[0.0], Output::Cop);
    // E's COP is off by (zc/g) * push from the measured one, D's is not.
    let gap = (ze[0] - zd[0]).abs();
    assert!((gap - params.zc_over_g() * push).abs() < 1e-3, "gap {gap}");
}
