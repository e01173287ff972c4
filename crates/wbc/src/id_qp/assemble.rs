//! Filling the reduced problem of one contact set from the dynamics each tick
//! (stage 1, [`WholeBodyController::prepare`]): the elimination of q̈ (eq. 23),
//! the stance equalities (eq. 24), the unilateral and cone rows (eq. 25) and the
//! cost (eq. 22); and building that problem's fixed structure once per contact
//! set ([`build_qp`]).

use nalgebra::{DMatrix, DVector, Vector3};
use poise_rbd::spatial::skew;
use poise_rbd::{Data, Model, ReferenceFrame};

use super::config::{ContactSet, WbcConfig, WbcSolver};
use super::controller::WholeBodyController;
use super::references::{check_reference, WbcReference};
use crate::dense;
use crate::error::WbcError;
use crate::socp::{ClarabelSocp, DenseIpm, SocpBackend, SocpDims, SocpInfo, SocpProblem, SocpSettings, WbcStatus};
use crate::tasks;

/// One contact set's QP: the backend, the dense problem it is filled from, and
/// the elimination of q̈ (`q̈ = G_q x + g₀`).
pub(super) struct ContactQp {
    pub(super) set: ContactSet,
    /// Stance feet (0 left, 1 right) in variable order.
    pub(super) stance: Vec<usize>,
    pub(super) n: usize,
    pub(super) problem: SocpProblem,
    pub(super) backend: Box<dyn SocpBackend>,
    /// Generalized force map `[Sᵀ, J_cᵀ]` (nv × n).
    pub(super) bmat: DMatrix<f64>,
    /// `M⁻¹ bmat` (nv × n).
    pub(super) gq: DMatrix<f64>,
    /// `D^{1/2} G_q` for the diagonal q̈ terms (nv × n).
    pub(super) dgq: DMatrix<f64>,
    /// Task rows in x: COM (3 × n) and swing foot (6 × n).
    pub(super) com_rows: DMatrix<f64>,
    pub(super) swing_rows: DMatrix<f64>,
    /// Whether G has the unilateral rows (only for a positive minimum normal
    /// force: with f_min = 0 they are implied by the cones, and a redundant row at
    /// the apex of a cone makes the duals non-unique and stalls the IPM).
    pub(super) unilateral: bool,
    /// First row of the unilateral and SOC blocks in G.
    pub(super) row_fn: usize,
    pub(super) row_soc: usize,
    pub(super) last: SocpInfo,
}

pub(super) const NC: usize = 4;
/// Bound of an inactive unilateral row, N: −n·f ≤ this never binds.
pub(super) const UNILATERAL_SLACK: f64 = 1e4;

impl WholeBodyController {
    /// Stage 1 (allocation-free): dynamics and kinematics at (q, v), the
    /// elimination of q̈, task rows, and the backend's `update` for
    /// `reference.contacts`.
    pub fn prepare(
        &mut self,
        data: &mut Data,
        q: &DVector<f64>,
        v: &DVector<f64>,
        r: &WbcReference,
    ) -> Result<(), WbcError> {
        let model = &self.model;
        let nv = model.nv;
        check_reference(model, r)?;
        poise_rbd::crba(model, data, q)?;
        poise_rbd::nonlinear_effects(model, data, q, v)?;
        poise_rbd::jacobian_center_of_mass(model, data, q)?;
        poise_rbd::compute_drift_kinematics(model, data, q, v)?;
        self.com_drift = tasks::com_drift(model, data);
        let jc = &data.jacobian_com;
        let com_vel = Vector3::new(row_dot(jc, 0, v), row_dot(jc, 1, v), row_dot(jc, 2, v));
        let cfg = &self.config;
        self.com_des = r.com_acc + (r.com_pos - data.com) * cfg.com_kp + (r.com_vel - com_vel) * cfg.com_kd;
        self.kdot_des = -poise_rbd::centroidal_angular_momentum(model, data) * cfg.angular_momentum_damping;
        for k in 0..2 {
            let f = self.foot_frames[k];
            poise_rbd::frame_jacobian(model, data, f, ReferenceFrame::LocalWorldAligned, &mut self.j_foot[k])?;
            self.drift_foot[k] = poise_rbd::frame_acceleration(model, data, f, ReferenceFrame::LocalWorldAligned)?;
            let o_m_f = data.o_m_f[f];
            let rot = o_m_f.rotation;
            self.sole_axes[k] = [
                rot.column(2).into_owned(),
                rot.column(0).into_owned(),
                rot.column(1).into_owned(),
            ];
            for c in 0..NC {
                self.corner_world[k][c] = o_m_f.act_point(&cfg.feet[k].corners[c]);
            }
            let vel = poise_rbd::frame_velocity(model, data, f, ReferenceFrame::LocalWorldAligned)?;
            self.vel_foot[k] = vel;
            let fr = &r.feet[k];
            let err = tasks::placement_error(&fr.placement, &o_m_f);
            self.swing_des[k] = tasks::pd(&fr.acceleration, &err, &(fr.velocity - vel), cfg.swing_kp, cfg.swing_kd);
        }
        self.posture_des.fill(0.0);
        tasks::posture_acceleration(
            model,
            &r.posture,
            q,
            v,
            cfg.posture_kp,
            cfg.posture_kd,
            &mut self.posture_des,
        );
        self.cop_ref = r.cop;
        self.active = r.contacts.index();
        let qp = &mut self.qps[self.active];
        let na = self.actuated.len();
        let n = qp.n;
        let w = &cfg.weights;
        // Generalized force map: force columns J_cᵀ (the τ columns are constant).
        for (s, &foot) in qp.stance.iter().enumerate() {
            let o = data.o_m_f[self.foot_frames[foot]].translation;
            for c in 0..NC {
                let rc = self.corner_world[foot][c] - o;
                tasks::point_jacobian(&self.j_foot[foot], &rc, &mut self.j_point);
                let col0 = na + 3 * (NC * s + c);
                for ax in 0..3 {
                    for i in 0..nv {
                        qp.bmat[(i, col0 + ax)] = self.j_point[(ax, i)];
                    }
                }
            }
        }
        // Elimination of q̈ (eq. 23): G_q = M⁻¹ B, g₀ = −M⁻¹ h, with M's sparse
        // LᵀDL factorisation on the kinematic tree (no fill-in: dofs on different
        // branches never couple, and a torque column of B touches only its
        // ancestors on the way up).
        self.l_mass.copy_from(&data.mass_matrix);
        dense::ltdl_in_place(&mut self.l_mass, &self.dof_parent).map_err(WbcError::MassMatrix)?;
        qp.gq.copy_from(&qp.bmat);
        dense::ltdl_solve_columns(&self.l_mass, &self.dof_parent, &mut qp.gq);
        self.g0.copy_from(&data.nle);
        self.g0.neg_mut();
        dense::ltdl_solve(&self.l_mass, &self.dof_parent, self.g0.as_mut_slice());
        let pr = &mut qp.problem;
        // Stance equalities (eq. 24): J_foot G_q x = −J̇v − J_foot g₀.
        for (s, &foot) in qp.stance.iter().enumerate() {
            dense::mul_rows_into(&self.j_foot[foot], &qp.gq, &mut pr.e, 6 * s);
            for i in 0..6 {
                pr.e_rhs[6 * s + i] = -self.drift_foot[foot][i]
                    - cfg.contact_damping * self.vel_foot[foot][i]
                    - row_dot(&self.j_foot[foot], i, &self.g0);
            }
        }
        // Unilateral and SOC rows (the torque rows are constant).
        for (s, &foot) in qp.stance.iter().enumerate() {
            let [nn, t1, t2] = self.sole_axes[foot];
            for c in 0..NC {
                let col0 = na + 3 * (NC * s + c);
                let rn = qp.row_fn + NC * s + c;
                let rs = qp.row_soc + 3 * (NC * s + c);
                for ax in 0..3 {
                    pr.g[(rs, col0 + ax)] = -cfg.friction * nn[ax];
                    pr.g[(rs + 1, col0 + ax)] = -t1[ax];
                    pr.g[(rs + 2, col0 + ax)] = -t2[ax];
                }
                if qp.unilateral {
                    for ax in 0..3 {
                        pr.g[(rn, col0 + ax)] = -nn[ax];
                    }
                    let f_min = if cfg.per_foot_min_normal_force {
                        cfg.min_normal_force.max(r.min_normal_force[foot])
                    } else {
                        cfg.min_normal_force
                    };
                    // Without a minimum the row would repeat the cone's own
                    // n·f >= 0 at its apex (see `ContactQp::unilateral`): keep it
                    // slack instead.
                    pr.h[rn] = if f_min > 0.0 { -f_min } else { UNILATERAL_SLACK };
                }
            }
        }
        // Cost. COM: ‖J_com q̈ − (com_des − drift)‖² = ‖(J_com G_q) x − b‖².
        pr.p.fill(0.0);
        pr.q.fill(0.0);
        dense::mul_rows_into(&data.jacobian_com, &qp.gq, &mut qp.com_rows, 0);
        let bc = self.com_des - self.com_drift;
        let mut b3 = bc;
        for i in 0..3 {
            b3[i] -= row_dot(&data.jacobian_com, i, &self.g0);
        }
        dense::add_gram(&qp.com_rows, w.com, &mut pr.p);
        pr.q.gemv_tr(-w.com, &qp.com_rows, &b3, 1.0);
        for foot in 0..2 {
            if !r.contacts.has(foot) && w.swing > 0.0 {
                dense::mul_rows_into(&self.j_foot[foot], &qp.gq, &mut qp.swing_rows, 0);
                let mut bs = self.swing_des[foot] - self.drift_foot[foot];
                for i in 0..6 {
                    bs[i] -= row_dot(&self.j_foot[foot], i, &self.g0);
                }
                dense::add_gram(&qp.swing_rows, w.swing, &mut pr.p);
                pr.q.gemv_tr(-w.swing, &qp.swing_rows, &bs, 1.0);
            }
        }
        // Diagonal q̈ terms: ½ Σ d_i q̈_i² + l_i q̈_i, d = reg + posture, l = −posture q̈*.
        for i in 0..nv {
            let posture = self.dof_weight[i];
            let d = w.qdd_reg + posture;
            self.sqrt_d[i] = d.sqrt();
            // Gradient in q̈ at g₀: D g₀ + l.
            self.tmp_v[i] = d * self.g0[i] - posture * self.posture_des[i];
        }
        for c in 0..n {
            for i in 0..nv {
                qp.dgq[(i, c)] = self.sqrt_d[i] * qp.gq[(i, c)];
            }
        }
        dense::add_gram(&qp.dgq, 1.0, &mut pr.p);
        pr.q.gemv_tr(1.0, &qp.gq, &self.tmp_v, 1.0);
        for k in 0..na {
            pr.p[(k, k)] += w.tau_reg;
        }
        for i in na..n {
            pr.p[(i, i)] += w.force_reg;
        }
        for (s, &foot) in qp.stance.iter().enumerate() {
            if let Some(cr) = self.cop_ref[foot] {
                let nn = self.sole_axes[foot][0];
                for ax in 0..2 {
                    // Row: Σ_c (p_c − r)_ax nᵀ f_c.
                    for c1 in 0..NC {
                        let g1 = self.corner_world[foot][c1][ax] - cr[ax];
                        for c2 in 0..NC {
                            let g2 = self.corner_world[foot][c2][ax] - cr[ax];
                            let (o1, o2) = (na + 3 * (NC * s + c1), na + 3 * (NC * s + c2));
                            for x1 in 0..3 {
                                for x2 in 0..3 {
                                    pr.p[(o1 + x1, o2 + x2)] += w.cop * g1 * g2 * nn[x1] * nn[x2];
                                }
                            }
                        }
                    }
                }
            }
        }
        if w.angular_momentum > 0.0 {
            // ½ w ‖Σ_c [p_c − c]× f_c − k̇*‖²: 3 rows in the force columns only.
            let com = data.com;
            let arm = |s: usize, c: usize| skew(&(self.corner_world[qp.stance[s]][c] - com));
            let ns = qp.stance.len();
            for s1 in 0..ns {
                for c1 in 0..NC {
                    let a1 = arm(s1, c1);
                    let o1 = na + 3 * (NC * s1 + c1);
                    let g = a1.transpose() * self.kdot_des;
                    for x in 0..3 {
                        pr.q[o1 + x] -= w.angular_momentum * g[x];
                    }
                    for s2 in 0..ns {
                        for c2 in 0..NC {
                            let block = a1.transpose() * arm(s2, c2) * w.angular_momentum;
                            let o2 = na + 3 * (NC * s2 + c2);
                            for x1 in 0..3 {
                                for x2 in 0..3 {
                                    pr.p[(o1 + x1, o2 + x2)] += block[(x1, x2)];
                                }
                            }
                        }
                    }
                }
            }
        }
        qp.backend.update(&qp.problem)
    }
}

/// Row r of `m` times `x`, without a temporary (`row.dot(&x.transpose())`
/// allocates the transpose).
pub(super) fn row_dot(m: &DMatrix<f64>, r: usize, x: &DVector<f64>) -> f64 {
    (0..m.ncols()).map(|c| m[(r, c)] * x[c]).sum()
}

pub(super) fn build_qp(
    model: &Model,
    cfg: &WbcConfig,
    set: ContactSet,
    actuated: &[usize],
    tau_max: &DVector<f64>,
) -> Result<ContactQp, WbcError> {
    let nv = model.nv;
    let na = actuated.len();
    let stance: Vec<usize> = (0..2).filter(|&f| set.has(f)).collect();
    let ns = stance.len();
    let n = na + 3 * NC * ns;
    let unilateral = cfg.min_normal_force > 0.0 || cfg.per_foot_min_normal_force;
    let dims = SocpDims {
        n,
        p: 6 * ns,
        nonneg: 2 * na + if unilateral { NC * ns } else { 0 },
        soc: NC * ns,
    };
    let row_fn = 2 * na;
    let row_soc = dims.nonneg;
    let mut mask = DMatrix::from_element(dims.m(), n, false);
    for k in 0..na {
        mask[(k, k)] = true;
        mask[(na + k, k)] = true;
    }
    for s in 0..ns {
        for c in 0..NC {
            let col0 = na + 3 * (NC * s + c);
            for ax in 0..3 {
                if unilateral {
                    mask[(row_fn + NC * s + c, col0 + ax)] = true;
                }
                for r in 0..3 {
                    mask[(row_soc + 3 * (NC * s + c) + r, col0 + ax)] = true;
                }
            }
        }
    }
    let mut problem = SocpProblem::new(dims, mask)?;
    for k in 0..na {
        problem.g[(k, k)] = 1.0;
        problem.h[k] = tau_max[k];
        problem.g[(na + k, k)] = -1.0;
        problem.h[na + k] = tau_max[k];
    }
    // A valid placeholder for the setup (flat sole axes); overwritten every tick.
    for s in 0..ns {
        for c in 0..NC {
            let col0 = na + 3 * (NC * s + c);
            let rs = row_soc + 3 * (NC * s + c);
            if unilateral {
                problem.g[(row_fn + NC * s + c, col0 + 2)] = -1.0;
            }
            problem.g[(rs, col0 + 2)] = -cfg.friction;
            problem.g[(rs + 1, col0)] = -1.0;
            problem.g[(rs + 2, col0 + 1)] = -1.0;
        }
    }
    for i in 0..n {
        problem.p[(i, i)] = 1.0;
    }
    let settings = SocpSettings {
        max_iter: cfg.max_iter,
        tolerance: cfg.tolerance,
        ..SocpSettings::default()
    };
    let backend: Box<dyn SocpBackend> = match cfg.solver {
        WbcSolver::Ipm => Box::new(DenseIpm::new(&problem, settings)?),
        WbcSolver::Clarabel => Box::new(ClarabelSocp::new(&problem, settings)?),
    };
    let mut bmat = DMatrix::zeros(nv, n);
    for (k, &d) in actuated.iter().enumerate() {
        bmat[(d, k)] = 1.0;
    }
    Ok(ContactQp {
        set,
        stance,
        n,
        problem,
        backend,
        bmat,
        gq: DMatrix::zeros(nv, n),
        dgq: DMatrix::zeros(nv, n),
        com_rows: DMatrix::zeros(3, n),
        swing_rows: DMatrix::zeros(6, n),
        unilateral,
        row_fn,
        row_soc,
        last: SocpInfo {
            status: WbcStatus::NotSolved,
            iterations: 0,
            solve_time: 0.0,
        },
    })
}
