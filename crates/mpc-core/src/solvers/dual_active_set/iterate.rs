//! The Goldfarb–Idnani dual iteration (Goldfarb & Idnani 1983; as in quadprog and DAQP),
//! extended to box-constrained multipliers for exact L1 soft rows.
//!
//! # State
//!
//! Every side is *free* (λ = 0), *active* (an equality in the working set, λ ∈ [0, w])
//! or *saturated* (a soft side at λ = w: its fixed w g_s moves into the linear term and
//! the side may be violated, which is what the exact L1 penalty w·max(0, g U − b) allows).
//! An active side carries a direction σ = ±1: σ = +1 entered from free (its multiplier
//! ν = λ grows from 0), σ = −1 entered from saturated (ν = w − λ grows from 0, i.e. the
//! side is the reversed constraint −g U ≤ −b). Then every active side is a standard GI
//! constraint σ g U ≤ σ b with multiplier ν ∈ [0, w], and the linear term is
//! f_eff = f + Σ_{saturated or σ = −1} w g_s. Hard sides have w = ∞ and σ = +1 always.
//!
//! The iterate is always dual feasible and primal optimal on the working set (GI's
//! "S-pair"), in the transformed space: v = v0 − Σ ν_j σ_j m_j, v0 = −L⁻¹ f_eff.
//!
//! # Iteration
//!
//! Pick the most violated side p (a free side with g U > b, or a saturated one with
//! g U < b, i.e. whose multiplier should come off the cap) and raise its multiplier t
//! along GI's direction: primal step −t z with z the part of a = σ m_p orthogonal to the
//! active span, active multipliers ν −= t r with r = R⁻¹ Q₁ᵀ a. The step is the least of
//!
//! * the full step, after which p holds with equality: p joins the working set;
//! * p's own cap w_p: p becomes saturated (σ = +1) or free (σ = −1) and the next side is
//!   picked;
//! * an active multiplier reaching 0 or its cap: that side leaves (to free or
//!   saturated), and the step toward p continues with the smaller working set.
//!
//! With z = 0 (a depends on the active normals) the step is purely dual; if nothing then
//! limits it and p is hard, the constraints are inconsistent: `PrimalInfeasible`.
//! The dual objective increases at every non-degenerate step; the iteration ends when
//! nothing is violated (optimal) or at the iteration cap.

// Dense kernels read best as index loops over the math's subscripts.
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector, DVectorViewMut};

use crate::problem::OcpQp;

use super::data::{m_dot, side_values, Sides, Tick};
use super::factor::ActiveQr;
use super::settings::DasSettings;

/// Where a side stands in the current iterate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum SideState {
    Free,
    Active,
    Saturated,
}

/// How an iteration ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Outcome {
    Optimal,
    Infeasible,
    MaxIterations,
}

/// Everything the iteration mutates, sized at construction.
#[derive(Debug, Clone)]
pub(super) struct Iterate {
    pub qr: ActiveQr,
    pub state: Vec<SideState>,
    /// Working set in the column order of the QR: side, direction σ, multiplier ν.
    pub act: Vec<usize>,
    pub dir: Vec<f64>,
    pub nu: Vec<f64>,
    /// Transformed primal v = Lᵀ U.
    pub v: DVector<f64>,
    v0: DVector<f64>,
    /// U as nu × N, and the rollout's states.
    pub inputs: DMatrix<f64>,
    pub states: DMatrix<f64>,
    /// G U − b per side.
    values: Vec<f64>,
    a: Vec<f64>,
    perp: Vec<f64>,
    r: Vec<f64>,
    y: Vec<f64>,
    c: Vec<f64>,
    pub iterations: u32,
}

impl Iterate {
    pub fn new(sides: &Sides) -> Self {
        let (nv, ns) = (sides.nv, sides.len());
        let crate::problem::OcpDims { nx, nu, n, .. } = sides.dims;
        Self {
            qr: ActiveQr::new(nv),
            state: vec![SideState::Free; ns],
            act: Vec::with_capacity(nv),
            dir: Vec::with_capacity(nv),
            nu: Vec::with_capacity(nv),
            v: DVector::zeros(nv),
            v0: DVector::zeros(nv),
            inputs: DMatrix::zeros(nu, n),
            states: DMatrix::zeros(nx, n + 1),
            values: vec![0.0; ns],
            a: vec![0.0; nv],
            perp: vec![0.0; nv],
            r: vec![0.0; nv],
            y: vec![0.0; nv],
            c: vec![0.0; nv],
            iterations: 0,
        }
    }

    /// Nothing active or saturated: the iterate is the unconstrained optimum.
    pub fn reset_cold(&mut self, tick: &Tick) {
        self.clear();
        self.v.copy_from(&tick.vf);
        self.v.neg_mut();
    }

    fn clear(&mut self) {
        self.qr.clear();
        self.state.fill(SideState::Free);
        self.act.clear();
        self.dir.clear();
        self.nu.clear();
        self.iterations = 0;
    }

    /// Seeds the working set with `active` (sides entered from free) and `saturated`,
    /// solves the equality-constrained problem on it and drops sides until every
    /// multiplier is within its box: a valid GI start however poor the guess.
    pub fn reset_warm(
        &mut self,
        sides: &Sides,
        tick: &Tick,
        settings: &DasSettings,
        active: impl Iterator<Item = (usize, f64)>,
        saturated: impl Iterator<Item = usize>,
    ) {
        self.clear();
        for s in saturated {
            if sides.weight[s].is_finite() {
                self.state[s] = SideState::Saturated;
            }
        }
        for (s, dir) in active {
            if self.state[s] != SideState::Free || (dir < 0.0 && !sides.weight[s].is_finite()) {
                continue;
            }
            for (ai, mi) in self.a.iter_mut().zip(sides.m_col(s)) {
                *ai = dir * mi;
            }
            let norm = self.qr.project(&self.a, &mut self.perp);
            if norm > settings.dependency_tol * sides.m_norm[s] && self.qr.append(&self.perp, norm) {
                self.act.push(s);
                self.dir.push(dir);
                self.nu.push(0.0);
                self.state[s] = SideState::Active;
            }
        }
        self.settle(sides, tick);
    }

    /// Warm start from the working set this iterate already holds (the last solve's
    /// optimum): its factorisation depends only on which sides are active, since H and
    /// G are constant, so it is kept as it is. Only the multipliers are recomputed for
    /// this tick's f and b. O(nv q) instead of the O(nv q²) of rebuilding.
    pub fn rewarm(&mut self, sides: &Sides, tick: &Tick) {
        self.iterations = 0;
        self.settle(sides, tick);
    }

    /// Solves on the working set and drops sides until every multiplier is within
    /// its box: a valid GI start however poor the guess.
    fn settle(&mut self, sides: &Sides, tick: &Tick) {
        loop {
            self.equality_solve(sides, tick);
            let scale = 1.0 + self.nu.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let mut dropped = false;
            for j in (0..self.act.len()).rev() {
                let (w, nu) = (sides.weight[self.act[j]], self.nu[j]);
                let below = nu < -1e-12 * scale;
                let above = nu > w + 1e-12 * scale;
                if below || above || !nu.is_finite() {
                    // Leaving at 0: back where it entered from; at w: the other end.
                    let to_sat = (self.dir[j] < 0.0) != above;
                    self.drop_active(j, if to_sat { SideState::Saturated } else { SideState::Free });
                    dropped = true;
                }
            }
            if !dropped {
                break;
            }
        }
        for j in 0..self.act.len() {
            self.nu[j] = self.nu[j].clamp(0.0, sides.weight[self.act[j]]);
        }
    }

    /// The exact optimum on the working set, from scratch: v0 = −L⁻¹ f_eff,
    /// ν = R⁻¹ (Q₁ᵀ v0 − R⁻ᵀ b_A), v = v0 + Q₁ (R⁻ᵀ b_A − Q₁ᵀ v0). Removes the drift of
    /// the incremental updates; also the warm start's solve.
    pub fn equality_solve(&mut self, sides: &Sides, tick: &Tick) {
        self.v0.copy_from(&tick.vf);
        self.v0.neg_mut();
        let v0 = self.v0.as_mut_slice();
        for s in 0..sides.len() {
            if self.state[s] == SideState::Saturated {
                let w = sides.weight[s];
                for (vi, mi) in v0.iter_mut().zip(sides.m_col(s)) {
                    *vi -= w * mi;
                }
            }
        }
        for j in 0..self.act.len() {
            if self.dir[j] < 0.0 {
                let (s, w) = (self.act[j], sides.weight[self.act[j]]);
                for (vi, mi) in v0.iter_mut().zip(sides.m_col(s)) {
                    *vi -= w * mi;
                }
            }
        }
        let q = self.act.len();
        for j in 0..q {
            self.a[j] = self.dir[j] * tick.b[self.act[j]];
        }
        self.qr.solve_rt(&self.a, &mut self.y);
        self.qr.qt_mul(v0, &mut self.c);
        for j in 0..q {
            self.c[j] -= self.y[j];
        }
        self.nu.resize(q, 0.0);
        self.qr.solve_r(&self.c, &mut self.nu);
        self.v.copy_from(&self.v0);
        for j in 0..q {
            self.c[j] = -self.c[j];
        }
        self.qr.q_mul_add(1.0, &self.c, self.v.as_mut_slice());
    }

    /// Removes working-set entry j, which becomes `to`.
    fn drop_active(&mut self, j: usize, to: SideState) {
        self.qr.remove(j);
        let s = self.act.remove(j);
        self.dir.remove(j);
        self.nu.remove(j);
        self.state[s] = to;
    }

    /// U = L⁻ᵀ v into `inputs`, then G U − b for every side.
    pub fn primal(&mut self, qp: &OcpQp, sides: &Sides, tick: &Tick) {
        let nv = sides.nv;
        {
            let u = self.inputs.as_mut_slice();
            u.copy_from_slice(self.v.as_slice());
            let mut u = DVectorViewMut::from_slice(u, nv);
            sides.l.tr_solve_lower_triangular_mut(&mut u);
        }
        side_values(qp, sides, tick, &self.inputs, &mut self.states, &mut self.values);
    }

    /// Runs the dual iteration from the current iterate until optimal, infeasible or
    /// the iteration cap.
    pub fn run(&mut self, qp: &OcpQp, sides: &Sides, tick: &Tick, settings: &DasSettings) -> Outcome {
        loop {
            self.primal(qp, sides, tick);
            let mut worst = settings.primal_tol;
            let mut pick = None;
            for s in 0..sides.len() {
                let (viol, dir) = match self.state[s] {
                    SideState::Free => (self.values[s], 1.0),
                    SideState::Saturated => (-self.values[s], -1.0),
                    SideState::Active => continue,
                };
                if viol > worst {
                    worst = viol;
                    pick = Some((s, dir));
                }
            }
            let Some((p, dir)) = pick else {
                return Outcome::Optimal;
            };
            if let Some(outcome) = self.enter(p, dir, sides, tick, settings) {
                return outcome;
            }
        }
    }

    /// Raises the multiplier of side p (direction `dir`) until p holds, saturates or the
    /// problem is proven infeasible. `Some` ends the solve.
    fn enter(&mut self, p: usize, dir: f64, sides: &Sides, tick: &Tick, settings: &DasSettings) -> Option<Outcome> {
        let wp = sides.weight[p];
        for (ai, mi) in self.a.iter_mut().zip(sides.m_col(p)) {
            *ai = dir * mi;
        }
        let bp = dir * tick.b[p];
        let mut taken = 0.0;
        loop {
            if self.iterations >= settings.max_iter {
                return Some(Outcome::MaxIterations);
            }
            self.iterations += 1;
            let q = self.act.len();
            let norm = self.qr.project(&self.a, &mut self.perp);
            self.qr.solve_r(self.qr.d1(), &mut self.r);
            let dependent = norm <= settings.dependency_tol * sides.m_norm[p];
            let viol = dir * m_dot(sides, p, self.v.as_slice()) - bp;
            let full = if dependent {
                f64::INFINITY
            } else {
                (viol / (norm * norm)).max(0.0)
            };
            let own = wp - taken;
            // Partial step: the first active multiplier to reach 0 (r > 0) or its cap.
            let rmax = self.r[..q].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let eps = 1e-13 * (1.0 + rmax);
            let mut partial = f64::INFINITY;
            let mut leaving = None;
            for j in 0..q {
                let (rj, nu, w) = (self.r[j], self.nu[j], sides.weight[self.act[j]]);
                let (t, to_cap) = if rj > eps {
                    (nu.max(0.0) / rj, false)
                } else if rj < -eps && w.is_finite() {
                    ((w - nu).max(0.0) / -rj, true)
                } else {
                    continue;
                };
                if t < partial {
                    partial = t;
                    leaving = Some((j, to_cap));
                }
            }
            let t = full.min(own).min(partial);
            if !t.is_finite() {
                return Some(Outcome::Infeasible);
            }
            if !dependent {
                for (vi, zi) in self.v.iter_mut().zip(&self.perp) {
                    *vi -= t * zi;
                }
            }
            for j in 0..q {
                self.nu[j] -= t * self.r[j];
            }
            taken += t;
            if full <= own && full <= partial {
                if self.qr.append(&self.perp, norm) {
                    self.act.push(p);
                    self.dir.push(dir);
                    self.nu.push(taken);
                    self.state[p] = SideState::Active;
                }
                return None;
            }
            if own <= partial {
                self.state[p] = if dir > 0.0 {
                    SideState::Saturated
                } else {
                    SideState::Free
                };
                return None;
            }
            if let Some((j, to_cap)) = leaving {
                let to_sat = (self.dir[j] < 0.0) != to_cap;
                self.drop_active(j, if to_sat { SideState::Saturated } else { SideState::Free });
            }
        }
    }
}
