//! Realistic and random `OcpQp` instances shared by the OCP solver tests.
// Each test binary uses a different subset; index loops follow the math.
#![allow(dead_code, clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};
use poise_mpc_core::{Formulation, LipmModel, Output, Params};
use poise_mpc_core::{OcpDims, OcpQp, QpBackend, QpStatus};

pub mod against_clarabel;

/// SplitMix64: small deterministic generator (no rand dependency in this crate).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unif(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unif()
    }
    /// ±1.
    pub fn sign(&mut self) -> f64 {
        if self.next_u64() & 1 == 0 {
            1.0
        } else {
            -1.0
        }
    }
    pub fn normal(&mut self) -> f64 {
        let u1 = self.unif().max(1e-300);
        let u2 = self.unif();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// The LIPM variants used in the tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// Formulation D, [x, xd, xdd, p], jerk input, rate row xd − (zc/g) u.
    D,
    /// Formulation C, [x, xd, p], input pd, rate row u.
    C,
    /// Formulation E, [x, xd, xdd], jerk input, COP x − (zc/g) xdd, rate row xd − (zc/g) u.
    E,
    /// D augmented with a constant external-acceleration state (nx = 5).
    D5,
}

pub const VARIANTS: [Variant; 4] = [Variant::D, Variant::C, Variant::E, Variant::D5];

/// Samples per step (0.4 s) and per double-support phase (0.2 s) of the reference.
pub const STEP_SAMPLES: usize = 40;
pub const DS_SAMPLES: usize = 20;

/// Walking-like COP reference: `step` m every 0.4 s (40 samples), with a 0.2 s linear
/// transfer (double support) at the end of each step, starting `phase` samples in.
pub fn staircase(len: usize, phase: usize, step: f64) -> Vec<f64> {
    (0..len)
        .map(|k| {
            let t = k + phase;
            let (i, s) = (t / STEP_SAMPLES, t % STEP_SAMPLES);
            let ramp = s.saturating_sub(STEP_SAMPLES - DS_SAMPLES) as f64 / DS_SAMPLES as f64;
            step * (i as f64 + ramp)
        })
        .collect()
}

/// COP bounds: the support polygon of the stance foot (reference ± `half_width`) and, in
/// double support, the hull of both feet.
pub fn support_bounds(len: usize, phase: usize, step: f64, half_width: f64) -> (Vec<f64>, Vec<f64>) {
    let foot = |t: usize| step * (t / STEP_SAMPLES) as f64;
    (0..len)
        .map(|k| {
            let t = k + phase;
            let (a, s) = (foot(t), t % STEP_SAMPLES);
            let b = if s >= STEP_SAMPLES - DS_SAMPLES {
                foot(t + DS_SAMPLES)
            } else {
                a
            };
            (a.min(b) - half_width, a.max(b) + half_width)
        })
        .unzip()
}

/// Options for [`lipm_qp`].
#[derive(Debug, Clone, Copy)]
pub struct LipmCase {
    pub variant: Variant,
    pub n: usize,
    /// COP bound half-width around the reference (0.12 m).
    pub half_width: f64,
    /// COP rate limit (2 m/s).
    pub rate: f64,
    /// Soft weight of the COP row (0 = hard) and of the rate row.
    pub soft_cop: f64,
    pub soft_rate: f64,
    /// Step length of the reference staircase and phase.
    pub step: f64,
    pub phase: usize,
}

impl LipmCase {
    pub fn new(variant: Variant, n: usize) -> Self {
        Self {
            variant,
            n,
            half_width: 0.12,
            rate: 2.0,
            soft_cop: 0.0,
            soft_rate: 0.0,
            step: 0.3,
            phase: 0,
        }
    }
}

pub struct LipmInstance {
    pub qp: OcpQp,
    /// COP row of the state.
    pub c: DVector<f64>,
    pub omega: f64,
    pub zc_over_g: f64,
}

/// Builds the tracking QP of DESIGN §3 in stage-wise form: Q = cᵀc, q_k = −cᵀ zref_k,
/// R = 1e-6, rows [COP bound (infinite at stage 0), COP rate], terminal COP bound.
/// x0 is zero: set it with [`lipm_state`].
pub fn lipm_qp(case: &LipmCase) -> LipmInstance {
    let params = Params::default();
    let (form, nx) = match case.variant {
        Variant::D => (Formulation::D, 4),
        Variant::C => (Formulation::C, 3),
        Variant::E => (Formulation::E, 3),
        Variant::D5 => (Formulation::D, 5),
    };
    let model = LipmModel::new(form, &params).unwrap();
    let cop = model.output_row(Output::Cop).unwrap();
    let k_zg = params.zc_over_g();
    let mut a = DMatrix::zeros(nx, nx);
    let mut b = DMatrix::zeros(nx, 1);
    let m = model.ad.nrows();
    a.view_mut((0, 0), (m, m)).copy_from(&model.ad);
    b.view_mut((0, 0), (m, 1)).copy_from(&model.bd);
    let mut c = DVector::zeros(nx);
    for j in 0..m {
        c[j] = cop[j];
    }
    if case.variant == Variant::D5 {
        // Constant external acceleration: x += T²/2 a, xd += T a.
        let t = params.dt;
        a[(0, 4)] = 0.5 * t * t;
        a[(1, 4)] = t;
        a[(4, 4)] = 1.0;
    }
    let n = case.n;
    let dims = OcpDims {
        nx,
        nu: 1,
        n,
        ng: 2,
        ng_terminal: 1,
    };
    let mut qp = OcpQp::zeros(dims);
    qp.a = a;
    qp.b = b;
    qp.q = &c * c.transpose();
    qp.q_terminal = qp.q.clone();
    qp.r = DMatrix::from_element(1, 1, params.r);
    let zref = staircase(n + 1, case.phase, case.step);
    for k in 0..=n {
        qp.q_lin.set_column(k, &(&c * -zref[k]));
    }
    // Row 0: COP bound on x_k (k >= 1). Row 1: COP rate.
    for j in 0..nx {
        qp.d[(0, j)] = c[j];
    }
    match case.variant {
        Variant::C => qp.e[(1, 0)] = 1.0,
        _ => {
            qp.d[(1, 1)] = 1.0;
            qp.e[(1, 0)] = -k_zg;
        }
    }
    let (lo, up) = support_bounds(n + 1, case.phase, case.step, case.half_width);
    for k in 0..n {
        if k >= 1 {
            qp.lower[(0, k)] = lo[k];
            qp.upper[(0, k)] = up[k];
        }
        qp.lower[(1, k)] = -case.rate;
        qp.upper[(1, k)] = case.rate;
    }
    qp.soft_weight[0] = case.soft_cop;
    qp.soft_weight[1] = case.soft_rate;
    qp.d_terminal = DMatrix::from_row_slice(1, nx, c.as_slice());
    qp.lower_terminal[0] = lo[n];
    qp.upper_terminal[0] = up[n];
    qp.soft_weight_terminal[0] = case.soft_cop;
    LipmInstance {
        qp,
        c,
        omega: params.omega(),
        zc_over_g: k_zg,
    }
}

/// A state with COP `p`, COM `x = p + dx`, velocity `xd` and an acceleration that the COP
/// explains except for `push` (m/s²).
pub fn lipm_state(variant: Variant, p: f64, dx: f64, xd: f64, push: f64) -> DVector<f64> {
    let params = Params::default();
    let w2 = params.omega().powi(2);
    let x = p + dx;
    let xdd = w2 * (x - p) + push;
    match variant {
        Variant::D => DVector::from_vec(vec![x, xd, xdd, p]),
        Variant::D5 => DVector::from_vec(vec![x, xd, xdd, p, 0.3 * push]),
        Variant::C => DVector::from_vec(vec![x, xd, p]),
        // E has no independent COP: p = x − (zc/g) xdd; choose xdd to match p, then push.
        Variant::E => {
            let xdd = (x - p) / params.zc_over_g() + push;
            DVector::from_vec(vec![x, xd, xdd])
        }
    }
}

/// A random realistic initial state near the start of the staircase.
pub fn random_lipm_state(variant: Variant, rng: &mut Rng, pushed: bool) -> DVector<f64> {
    let p = rng.range(-0.05, 0.05);
    let dx = rng.range(-0.03, 0.03);
    let xd = rng.range(0.0, 0.6);
    // E has no independent COP: a push moves its COP by (zc/g) push at once, so only
    // small pushes keep the first COP bound reachable.
    let (lo, hi) = if variant == Variant::E { (0.2, 0.6) } else { (0.5, 2.0) };
    let push = if pushed { rng.sign() * rng.range(lo, hi) } else { 0.0 };
    lipm_state(variant, p, dx, xd, push)
}

/// A random generic problem (any nx, nu, ng, cross term S ≠ 0, some infinite sides, some
/// soft rows), feasible by construction: the bounds contain the rows of a random
/// trajectory that satisfies the dynamics.
pub fn random_qp(rng: &mut Rng, nx: usize, nu: usize, n: usize, ng: usize, ngt: usize) -> OcpQp {
    let dims = OcpDims {
        nx,
        nu,
        n,
        ng,
        ng_terminal: ngt,
    };
    let mut qp = OcpQp::zeros(dims);
    // A: a random matrix rescaled to spectral radius 1.02 (slightly unstable, like the
    // LIPM's 1.03 per step), so that trajectories stay O(1) over the horizon.
    let a0 = DMatrix::from_fn(nx, nx, |i, j| if i == j { 1.0 } else { 0.0 } + 0.15 * rng.normal());
    let radius = a0.complex_eigenvalues().iter().map(|c| c.norm()).fold(0.0, f64::max);
    qp.a = a0 * (1.02 / radius);
    qp.b = DMatrix::from_fn(nx, nu, |_, _| 0.3 * rng.normal());
    let r = DMatrix::from_fn(nu, nu, |_, _| rng.normal());
    qp.r = &r * r.transpose() + DMatrix::identity(nu, nu) * 0.1;
    qp.s = DMatrix::from_fn(nu, nx, |_, _| 0.05 * rng.normal());
    let mq = DMatrix::from_fn(nx, nx, |_, _| rng.normal());
    // Q ⪰ Sᵀ R⁻¹ S keeps the stage Hessian PSD.
    let rinv = qp.r.clone().try_inverse().unwrap();
    qp.q = &mq * mq.transpose() * 0.5 + qp.s.transpose() * &rinv * &qp.s;
    qp.q = (&qp.q + qp.q.transpose()) * 0.5;
    qp.q_terminal = &qp.q * 2.0;
    qp.q_lin = DMatrix::from_fn(nx, n + 1, |_, _| rng.normal());
    qp.r_lin = DMatrix::from_fn(nu, n, |_, _| rng.normal());
    qp.d = DMatrix::from_fn(ng, nx, |_, _| rng.normal());
    qp.e = DMatrix::from_fn(ng, nu, |_, _| rng.normal());
    qp.d_terminal = DMatrix::from_fn(ngt, nx, |_, _| rng.normal());
    qp.x0 = DVector::from_fn(nx, |_, _| rng.normal());
    for i in 0..ng {
        if rng.unif() < 0.3 {
            qp.soft_weight[i] = rng.range(1.0, 10.0);
        }
    }
    for i in 0..ngt {
        if rng.unif() < 0.3 {
            qp.soft_weight_terminal[i] = rng.range(1.0, 10.0);
        }
    }
    // A feasible trajectory: random inputs with a stabilising-ish damping of the state.
    let mut x = qp.x0.clone();
    for k in 0..n {
        let u = DVector::from_fn(nu, |_, _| 0.5 * rng.normal()) - &qp.b.transpose() * &x * 0.5;
        let g = &qp.d * &x + &qp.e * &u;
        for i in 0..ng {
            let lo_inf = rng.unif() < 0.15;
            let up_inf = rng.unif() < 0.15;
            qp.lower[(i, k)] = if lo_inf {
                f64::NEG_INFINITY
            } else {
                g[i] - rng.range(0.05, 1.0)
            };
            qp.upper[(i, k)] = if up_inf {
                f64::INFINITY
            } else {
                g[i] + rng.range(0.05, 1.0)
            };
        }
        x = &qp.a * &x + &qp.b * &u;
    }
    let g = &qp.d_terminal * &x;
    for i in 0..ngt {
        qp.lower_terminal[i] = g[i] - rng.range(0.05, 1.0);
        qp.upper_terminal[i] = g[i] + rng.range(0.05, 1.0);
    }
    qp
}

/// Dense KKT solve of the equality-constrained QP (all bounds ignored): variables
/// [u_0, x_1, u_1, …, x_N]; returns (inputs nu × N, states nx × (N+1)).
pub fn dense_unconstrained(qp: &OcpQp) -> (DMatrix<f64>, DMatrix<f64>) {
    let OcpDims { nx, nu, n, .. } = qp.dims;
    let nb = nx + nu;
    let (kkt, rhs) = dense_unconstrained_parts(qp);
    let sol = kkt.lu().solve(&rhs).expect("KKT is nonsingular");
    let mut inputs = DMatrix::zeros(nu, n);
    let mut states = DMatrix::zeros(nx, n + 1);
    states.set_column(0, &qp.x0);
    for k in 0..n {
        inputs.set_column(k, &sol.rows(k * nb, nu));
        states.set_column(k + 1, &sol.rows(k * nb + nu, nx));
    }
    (inputs, states)
}

/// KKT matrix and right-hand side of the equality-constrained QP (dynamics only).
pub fn dense_unconstrained_parts(qp: &OcpQp) -> (DMatrix<f64>, DVector<f64>) {
    let OcpDims { nx, nu, n, .. } = qp.dims;
    let nb = nx + nu;
    let nz = n * nb;
    let ne = n * nx;
    let ui = |k: usize| k * nb;
    let xi = |k: usize| (k - 1) * nb + nu;
    let mut kkt = DMatrix::zeros(nz + ne, nz + ne);
    let mut rhs = DVector::zeros(nz + ne);
    for k in 0..n {
        kkt.view_mut((ui(k), ui(k)), (nu, nu)).copy_from(&qp.r);
        let mut ru = qp.r_lin.column(k).into_owned();
        if k == 0 {
            ru += &qp.s * &qp.x0;
        } else {
            kkt.view_mut((xi(k), xi(k)), (nx, nx)).copy_from(&qp.q);
            kkt.view_mut((ui(k), xi(k)), (nu, nx)).copy_from(&qp.s);
            kkt.view_mut((xi(k), ui(k)), (nx, nu)).copy_from(&qp.s.transpose());
            rhs.rows_mut(xi(k), nx).copy_from(&(-qp.q_lin.column(k)));
        }
        rhs.rows_mut(ui(k), nu).copy_from(&(-ru));
    }
    kkt.view_mut((xi(n), xi(n)), (nx, nx)).copy_from(&qp.q_terminal);
    rhs.rows_mut(xi(n), nx).copy_from(&(-qp.q_lin.column(n)));
    // Dynamics rows: x_{k+1} − A x_k − B u_k = (A x0 at k = 0).
    for k in 0..n {
        let row = nz + k * nx;
        let mut blk = |r: usize, c: usize, m: &DMatrix<f64>| {
            kkt.view_mut((r, c), m.shape()).copy_from(m);
            kkt.view_mut((c, r), (m.ncols(), m.nrows())).copy_from(&m.transpose());
        };
        blk(row, xi(k + 1), &DMatrix::identity(nx, nx));
        blk(row, ui(k), &(-&qp.b));
        if k > 0 {
            blk(row, xi(k), &(-&qp.a));
        } else {
            rhs.rows_mut(row, nx).copy_from(&(&qp.a * &qp.x0));
        }
    }
    (kkt, rhs)
}

/// Removes every bound (all ±∞).
pub fn unbounded(mut qp: OcpQp) -> OcpQp {
    qp.lower.fill(f64::NEG_INFINITY);
    qp.upper.fill(f64::INFINITY);
    qp.lower_terminal.fill(f64::NEG_INFINITY);
    qp.upper_terminal.fill(f64::INFINITY);
    qp
}

/// Number of constraint sides active (within `tol`) at a solution.
pub fn active_sides(qp: &OcpQp, states: &DMatrix<f64>, inputs: &DMatrix<f64>, tol: f64) -> usize {
    let OcpDims { n, ng, .. } = qp.dims;
    let mut count = 0;
    for k in 0..n {
        let g = &qp.d * states.column(k) + &qp.e * inputs.column(k);
        for i in 0..ng {
            if (g[i] - qp.lower[(i, k)]).abs() < tol || (g[i] - qp.upper[(i, k)]).abs() < tol {
                count += 1;
            }
        }
    }
    let g = &qp.d_terminal * states.column(n);
    for i in 0..qp.dims.ng_terminal {
        if (g[i] - qp.lower_terminal[i]).abs() < tol || (g[i] - qp.upper_terminal[i]).abs() < tol {
            count += 1;
        }
    }
    count
}

/// Dense KKT solve with the sides that are active at (states, inputs) (within `tol`)
/// imposed as equalities: the exact optimum when the active set is right (hard rows only).
pub fn dense_active_set(
    qp: &OcpQp,
    states: &DMatrix<f64>,
    inputs: &DMatrix<f64>,
    tol: f64,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let OcpDims {
        nx,
        nu,
        n,
        ng,
        ng_terminal,
    } = qp.dims;
    let nb = nx + nu;
    let nz = n * nb;
    let ui = |k: usize| k * nb;
    let xi = |k: usize| (k - 1) * nb + nu;
    // Active rows: (stage, row coefficients over z, rhs).
    let mut act: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
    for k in 0..=n {
        let (rows, terminal) = if k < n { (ng, false) } else { (ng_terminal, true) };
        for i in 0..rows {
            let (drow, erow) = if terminal {
                (qp.d_terminal.row(i).into_owned(), None)
            } else {
                (qp.d.row(i).into_owned(), Some(qp.e.row(i).into_owned()))
            };
            let (lo, up) = if terminal {
                (qp.lower_terminal[i], qp.upper_terminal[i])
            } else {
                (qp.lower[(i, k)], qp.upper[(i, k)])
            };
            let mut g = (&drow * states.column(k))[0];
            if let Some(e) = &erow {
                g += (e * inputs.column(k))[0];
            }
            let bound = if (g - lo).abs() < tol {
                lo
            } else if (g - up).abs() < tol {
                up
            } else {
                continue;
            };
            let mut coeffs = Vec::new();
            let mut rhs = bound;
            if k == 0 {
                rhs -= (&drow * &qp.x0)[0];
            } else {
                for j in 0..nx {
                    coeffs.push((xi(k) + j, drow[j]));
                }
            }
            if let Some(e) = &erow {
                for j in 0..nu {
                    coeffs.push((ui(k) + j, e[j]));
                }
            }
            act.push((coeffs, rhs));
        }
    }
    let ne = n * nx + act.len();
    let dim = nz + ne;
    let mut kkt = DMatrix::zeros(dim, dim);
    let mut rhs = DVector::zeros(dim);
    let (k0, r0) = dense_unconstrained_parts(qp);
    kkt.view_mut((0, 0), (nz + n * nx, nz + n * nx)).copy_from(&k0);
    rhs.rows_mut(0, nz + n * nx).copy_from(&r0);
    for (a, (coeffs, b)) in act.iter().enumerate() {
        let row = nz + n * nx + a;
        for &(c, v) in coeffs {
            kkt[(row, c)] = v;
            kkt[(c, row)] = v;
        }
        rhs[row] = *b;
    }
    let sol = kkt.lu().solve(&rhs).expect("KKT is nonsingular");
    let mut inputs = DMatrix::zeros(nu, n);
    let mut states = DMatrix::zeros(nx, n + 1);
    states.set_column(0, &qp.x0);
    for k in 0..n {
        inputs.set_column(k, &sol.rows(ui(k), nu));
        states.set_column(k + 1, &sol.rows(xi(k + 1), nx));
    }
    (inputs, states)
}

/// The optimal state trajectory of the (soft) phase-0 plan from a nominal state, per
/// variant: computed once per test binary.
fn nominal_plan(variant: Variant) -> DMatrix<f64> {
    use poise_mpc_core::QpBackend;
    use poise_mpc_core::{IpmSettings, RiccatiIpm};
    use std::sync::{Mutex, OnceLock};
    type PlanCache = Mutex<Vec<(Variant, DMatrix<f64>)>>;
    static PLANS: OnceLock<PlanCache> = OnceLock::new();
    let plans = PLANS.get_or_init(|| Mutex::new(Vec::new()));
    let mut plans = plans.lock().unwrap();
    if let Some((_, p)) = plans.iter().find(|(v, _)| *v == variant) {
        return p.clone();
    }
    let mut case = LipmCase::new(variant, 250);
    case.soft_cop = 1e3;
    case.soft_rate = 1e3;
    let mut inst = lipm_qp(&case);
    inst.qp.x0 = lipm_state(variant, 0.0, 0.0, 0.3, 0.0);
    let mut ipm = RiccatiIpm::new(&inst.qp, IpmSettings::default()).unwrap();
    let info = ipm.solve(&inst.qp);
    assert!(info.status.is_optimal(), "nominal plan: {info:?}");
    plans.push((variant, ipm.states().clone()));
    ipm.states().clone()
}

/// A state met while walking the staircase: the state at sample `phase` (< 250) of the
/// optimal plan started from a nominal state, perturbed by a few mm and cm/s, plus a push
/// (0.5–2 m/s² of unexplained acceleration; 0.2–0.6 for E) when `pushed`.
pub fn walking_state(variant: Variant, phase: usize, rng: &mut Rng, pushed: bool) -> DVector<f64> {
    let mut x = nominal_plan(variant).column(phase).into_owned();
    let nx = x.len();
    x[0] += rng.range(-0.005, 0.005);
    x[1] += rng.range(-0.05, 0.05);
    if variant == Variant::C {
        // C's COP is decoupled from the COM: perturb it directly.
        x[2] += rng.range(-0.03, 0.03);
    }
    if pushed {
        let (lo, hi) = if variant == Variant::E { (0.2, 0.6) } else { (0.5, 2.0) };
        let push = rng.sign() * rng.range(lo, hi);
        match variant {
            // C has no acceleration state: push the velocity (0.1 s of push) and move the
            // COP, which would otherwise be blind to the COM.
            Variant::C => {
                x[1] += 0.1 * push;
                x[2] += 0.05 * push;
            }
            Variant::D5 => {
                x[2.min(nx - 1)] += push;
                x[4] = 0.3 * push;
            }
            _ => x[2] += push,
        }
    }
    x
}

/// The walking instances (every variant, N = 100, phase 13 pushed and phase 29 not)
/// solved by `build`'s backend, each answer checked against the dense KKT solve of the
/// sides active at it within `active_tol` ([`dense_active_set`]): inputs within 1e-8
/// (relative), and the states within `states_tol` (relative) when given. The primal
/// infeasible instances are skipped; at least six must be checked.
pub fn exact_active_set_sweep<B: QpBackend>(build: impl Fn(&OcpQp) -> B, active_tol: f64, states_tol: Option<f64>) {
    let mut rng = Rng::new(21);
    let mut checked = 0;
    for variant in VARIANTS {
        for (phase, pushed) in [(13, true), (29, false)] {
            let mut case = LipmCase::new(variant, 100);
            case.phase = phase;
            let mut qp = lipm_qp(&case).qp;
            qp.x0 = walking_state(variant, phase, &mut rng, pushed);
            let mut a = build(&qp);
            let info = a.solve(&qp);
            if info.status == QpStatus::PrimalInfeasible {
                continue;
            }
            assert!(info.status.is_optimal(), "{variant:?} phase {phase}: {info:?}");
            let (u, x) = dense_active_set(&qp, a.states(), a.inputs(), active_tol);
            let d = (a.inputs() - &u).norm() / u.norm();
            assert!(
                d < 1e-8,
                "{variant:?} phase {phase}: inputs {d:.2e} from the active-set solution"
            );
            if let Some(tol) = states_tol {
                assert!((a.states() - &x).norm() <= tol * x.norm());
            }
            checked += 1;
        }
    }
    assert!(checked >= 6);
}

/// A walking instance (D, N = 80) and its broken copies for the recovery tests: a NaN
/// in x0, in a bound and in the cost, the wrong horizon, a malformed A, and a state no
/// input can bring inside the support (hard rows: infeasible).
pub struct BadInputs {
    pub good: OcpQp,
    pub nan_x0: OcpQp,
    pub nan_bound: OcpQp,
    pub nan_cost: OcpQp,
    pub wrong_size: OcpQp,
    pub malformed: OcpQp,
    pub infeasible: OcpQp,
}

pub fn bad_inputs() -> BadInputs {
    let mut rng = Rng::new(8);
    let mut good = lipm_qp(&LipmCase::new(Variant::D, 80)).qp;
    good.x0 = walking_state(Variant::D, 10, &mut rng, true);
    let mut nan_x0 = good.clone();
    nan_x0.x0[2] = f64::NAN;
    let mut nan_bound = good.clone();
    nan_bound.upper[(1, 7)] = f64::NAN;
    let mut nan_cost = good.clone();
    nan_cost.q_lin[(3, 9)] = f64::NAN;
    let wrong_size = lipm_qp(&LipmCase::new(Variant::D, 81)).qp;
    let mut malformed = good.clone();
    malformed.a = DMatrix::zeros(3, 3);
    let mut infeasible = good.clone();
    infeasible.x0 = lipm_state(Variant::D, 0.3, 0.0, 0.0, 0.0);
    BadInputs {
        good,
        nan_x0,
        nan_bound,
        nan_cost,
        wrong_size,
        malformed,
        infeasible,
    }
}
