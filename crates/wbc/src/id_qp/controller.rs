//! The whole-body controller: construction (one backend per contact set), the
//! three stages of a tick and their outputs, and the safe output of a failed
//! solve (module docs of [`crate::id_qp`]).

use nalgebra::{DMatrix, DVector, Vector2, Vector3, Vector6};
use poise_rbd::spatial::Motion;
use poise_rbd::{Data, JointKind, Model};

use super::assemble::{build_qp, row_dot, ContactQp, NC};
use super::config::{ContactSet, WbcConfig, WbcWeights};
use super::references::WbcReference;
use crate::dense;
use crate::error::WbcError;
use crate::socp::{SocpProblem, WbcStatus};

/// Per-task errors `A_t X − b_t` of the returned solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskErrors {
    /// Achieved minus desired COM acceleration (desired includes the PD term).
    pub com_acc: Vector3<f64>,
    /// Swing-foot acceleration error norm per foot (0 for a stance foot).
    pub swing: [f64; 2],
    /// COP minus reference per foot (0 without a reference or contact).
    pub cop: [Vector2<f64>; 2],
    /// Norm of the joint acceleration minus the posture PD acceleration.
    pub posture: f64,
    /// Norm of the base angular acceleration minus its orientation PD acceleration.
    pub base_orientation: f64,
    /// Achieved minus desired rate of the centroidal angular momentum, N·m.
    pub angular_momentum_rate: Vector3<f64>,
}

/// Output of one tick.
#[derive(Debug, Clone, PartialEq)]
pub struct WbcOutput {
    pub qdd: DVector<f64>,
    /// Actuated torques (nv − 6 for a floating base), in dof order.
    pub tau: DVector<f64>,
    /// Corner forces per foot (world axes), zero for a foot not in contact.
    pub forces: [[Vector3<f64>; 4]; 2],
    /// Wrench per foot at its sole frame origin, world axes, `[force; torque]`.
    pub wrench: [Vector6<f64>; 2],
    /// COP per foot (world), `None` without contact or with zero normal force.
    pub cop: [Option<Vector3<f64>>; 2],
    pub contacts: ContactSet,
    pub errors: TaskErrors,
    pub status: WbcStatus,
    /// True when the safe output replaced the QP solution.
    pub fallback: bool,
    pub iterations: u32,
    /// The backend's solve time, s.
    pub solve_time: f64,
}

/// The whole-body inverse-dynamics controller (DESIGN §7, paper eqs 22–25).
pub struct WholeBodyController {
    pub(super) model: Model,
    pub(super) config: WbcConfig,
    pub(super) foot_frames: [usize; 2],
    /// Velocity indices of the actuated dofs.
    pub(super) actuated: Vec<usize>,
    pub(super) tau_max: DVector<f64>,
    pub(super) qps: Vec<ContactQp>,
    pub(super) active: usize,
    // Per-tick scratch.
    pub(super) j_foot: [DMatrix<f64>; 2],
    pub(super) j_point: DMatrix<f64>,
    pub(super) drift_foot: [Motion; 2],
    /// Spatial velocity J v of each foot (LOCAL_WORLD_ALIGNED).
    pub(super) vel_foot: [Motion; 2],
    pub(super) com_des: Vector3<f64>,
    pub(super) com_drift: Vector3<f64>,
    /// Desired centroidal angular momentum rate −K k, world.
    pub(super) kdot_des: Vector3<f64>,
    pub(super) swing_des: [Motion; 2],
    pub(super) posture_des: DVector<f64>,
    pub(super) cop_ref: [Option<Vector2<f64>>; 2],
    /// Corner positions (world) and sole axes per foot.
    pub(super) corner_world: [[Vector3<f64>; 4]; 2],
    pub(super) sole_axes: [[Vector3<f64>; 3]; 2],
    pub(super) last_forces: [[Vector3<f64>; 4]; 2],
    pub(super) tau_full: DVector<f64>,
    /// Sparse LᵀDL factor of M on the dof tree, `g₀ = −M⁻¹ h`, and nv scratch.
    pub(super) l_mass: DMatrix<f64>,
    pub(super) dof_parent: Vec<usize>,
    /// Weight of each dof's PD target in the diagonal q̈ cost: `weights.posture` on
    /// one-dof joints, `weights.base_orientation` on the free-flyer's angular dofs,
    /// 0 elsewhere; and √d of that cost.
    pub(super) dof_weight: Vec<f64>,
    pub(super) sqrt_d: DVector<f64>,
    pub(super) g0: DVector<f64>,
    pub(super) tmp_v: DVector<f64>,
    pub(super) out: WbcOutput,
}

impl WholeBodyController {
    /// Loads nothing: takes a floating-base `model`, resolves the foot frames, and
    /// builds one QP backend per contact set (the only allocating call).
    pub fn new(model: Model, config: WbcConfig) -> Result<Self, WbcError> {
        config.validate()?;
        let floating = model
            .joints
            .get(1)
            .map(|j| j.kind == poise_rbd::JointKind::FreeFlyer)
            .unwrap_or(false);
        if !floating {
            return Err(WbcError::NotFloating);
        }
        let mut foot_frames = [0usize; 2];
        for (k, f) in config.feet.iter().enumerate() {
            foot_frames[k] = model
                .frame_id(&f.frame)
                .ok_or_else(|| WbcError::UnknownFrame(f.frame.clone()))?;
        }
        let nv = model.nv;
        let actuated: Vec<usize> = (6..nv).collect();
        let tau_max = DVector::from_fn(actuated.len(), |k, _| {
            let e = model.effort_limit[actuated[k]];
            if e > 0.0 && e.is_finite() {
                e * config.torque_limit_scale
            } else {
                1e4
            }
        });
        let mut qps = Vec::with_capacity(3);
        for set in ContactSet::ALL {
            qps.push(build_qp(&model, &config, set, &actuated, &tau_max)?);
        }
        let na = actuated.len();
        let z3 = Vector3::zeros();
        let out = WbcOutput {
            qdd: DVector::zeros(nv),
            tau: DVector::zeros(na),
            forces: [[z3; 4]; 2],
            wrench: [Vector6::zeros(); 2],
            cop: [None, None],
            contacts: ContactSet::Both,
            errors: TaskErrors {
                com_acc: z3,
                swing: [0.0; 2],
                cop: [Vector2::zeros(); 2],
                posture: 0.0,
                base_orientation: 0.0,
                angular_momentum_rate: z3,
            },
            status: WbcStatus::NotSolved,
            fallback: false,
            iterations: 0,
            solve_time: 0.0,
        };
        let mut dof_weight = vec![0.0; nv];
        fill_dof_weights(&model, &config.weights, &mut dof_weight);
        Ok(WholeBodyController {
            foot_frames,
            actuated,
            tau_max,
            qps,
            active: 0,
            j_foot: [DMatrix::zeros(6, nv), DMatrix::zeros(6, nv)],
            j_point: DMatrix::zeros(3, nv),
            drift_foot: [Motion::zeros(); 2],
            vel_foot: [Motion::zeros(); 2],
            com_des: z3,
            com_drift: z3,
            kdot_des: z3,
            swing_des: [Motion::zeros(); 2],
            posture_des: DVector::zeros(nv),
            cop_ref: [None, None],
            corner_world: [[z3; 4]; 2],
            sole_axes: [[z3; 3]; 2],
            last_forces: [[z3; 4]; 2],
            tau_full: DVector::zeros(nv),
            l_mass: DMatrix::zeros(nv, nv),
            dof_parent: dense::dof_parents(&model),
            dof_weight,
            sqrt_d: DVector::zeros(nv),
            g0: DVector::zeros(nv),
            tmp_v: DVector::zeros(nv),
            out,
            model,
            config,
        })
    }

    pub fn model(&self) -> &Model {
        &self.model
    }
    pub fn config(&self) -> &WbcConfig {
        &self.config
    }
    /// Replaces the configuration of the built controller from the next
    /// `prepare` on: weights, gains, friction and damping take effect; a change
    /// to a `[setup]` field ([`WbcConfig::SETUP_FIELDS`]: feet, minimum normal
    /// force, torque limit scale, solver and its settings) is refused with
    /// [`WbcError::SetupFieldChanged`], and an invalid config with
    /// [`WbcError::BadSetting`]; either way the controller keeps its config.
    /// Takes `config` by value and does not allocate.
    pub fn update_config(&mut self, config: WbcConfig) -> Result<(), WbcError> {
        config.validate_as_update(&self.config)?;
        fill_dof_weights(&self.model, &config.weights, &mut self.dof_weight);
        self.config = config;
        Ok(())
    }
    /// Frame indices of the left and right sole frames.
    pub fn foot_frames(&self) -> [usize; 2] {
        self.foot_frames
    }
    /// Torque limits of the actuated dofs.
    pub fn torque_limits(&self) -> &DVector<f64> {
        &self.tau_max
    }
    /// Sole corners in the world from the last `prepare`.
    pub fn corners_world(&self) -> &[[Vector3<f64>; 4]; 2] {
        &self.corner_world
    }
    /// Last output.
    pub fn output(&self) -> &WbcOutput {
        &self.out
    }
    /// The reduced problem (x = [τ, f]) of the active contact set as last
    /// prepared, for inspection and tests.
    pub fn problem(&self) -> &SocpProblem {
        &self.qps[self.active].problem
    }

    /// One control tick: [`Self::prepare`], [`Self::solve_qp`], [`Self::finish`].
    /// Returns the output held in the controller (no per-tick allocation with the
    /// IPM backend).
    pub fn step(
        &mut self,
        data: &mut Data,
        q: &DVector<f64>,
        v: &DVector<f64>,
        reference: &WbcReference,
    ) -> Result<&WbcOutput, WbcError> {
        self.prepare(data, q, v, reference)?;
        self.solve_qp();
        self.finish(data, q, v)
    }

    /// Stage 2: the backend's solve on the active contact set. Allocation-free
    /// with [`crate::WbcSolver::Ipm`]; **allocates** with [`crate::WbcSolver::Clarabel`]
    /// (Clarabel 0.11's timers).
    pub fn solve_qp(&mut self) {
        let qp = &mut self.qps[self.active];
        qp.last = qp.backend.solve();
    }

    /// Stage 3 (allocation-free): extract the solution (q̈ = G_q x + g₀), or the
    /// safe output.
    pub fn finish(&mut self, data: &mut Data, q: &DVector<f64>, v: &DVector<f64>) -> Result<&WbcOutput, WbcError> {
        let model = &self.model;
        let nv = model.nv;
        let na = self.actuated.len();
        let qp = &self.qps[self.active];
        let x = qp.backend.solution();
        let info = qp.last;
        let status = info.status;
        let finite = x.len() == qp.n && x.iter().all(|x| x.is_finite());
        let out = &mut self.out;
        out.status = status;
        out.iterations = info.iterations;
        out.solve_time = info.solve_time;
        out.contacts = qp.set;
        out.fallback = !(status.usable() && finite);
        let z3 = Vector3::zeros();
        out.forces = [[z3; 4]; 2];
        if !out.fallback {
            out.qdd.copy_from(&self.g0);
            for (c, &xc) in x.iter().enumerate() {
                if xc != 0.0 {
                    for i in 0..nv {
                        out.qdd[i] += qp.gq[(i, c)] * xc;
                    }
                }
            }
            out.tau.as_mut_slice().copy_from_slice(&x[..na]);
            for (s, &foot) in qp.stance.iter().enumerate() {
                for c in 0..NC {
                    let o = na + 3 * (NC * s + c);
                    out.forces[foot][c] = Vector3::new(x[o], x[o + 1], x[o + 2]);
                }
            }
            self.last_forces = out.forces;
        } else {
            // Safe output: qdd = 0, last feasible forces on the current stance feet,
            // gravity compensation clamped to the limits.
            out.qdd.fill(0.0);
            poise_rbd::generalized_gravity(model, data, q)?;
            self.tau_full.copy_from(&data.g);
            for (s, &foot) in qp.stance.iter().enumerate() {
                for c in 0..NC {
                    let f = self.last_forces[foot][c];
                    let f = if f.iter().all(|x| x.is_finite()) { f } else { z3 };
                    out.forces[foot][c] = f;
                    let o = na + 3 * (NC * s + c);
                    for ax in 0..3 {
                        for i in 0..nv {
                            // B's force columns hold J_cᵀ.
                            self.tau_full[i] -= qp.bmat[(i, o + ax)] * f[ax];
                        }
                    }
                }
            }
            for (k, &d) in self.actuated.iter().enumerate() {
                let t = self.tau_full[d];
                out.tau[k] = if t.is_finite() {
                    t.clamp(-self.tau_max[k], self.tau_max[k])
                } else {
                    0.0
                };
            }
        }
        // Wrenches, COPs, task errors.
        for foot in 0..2 {
            let o = data.o_m_f[self.foot_frames[foot]].translation;
            let (mut fsum, mut tsum, mut fn_sum, mut cop) = (z3, z3, 0.0, z3);
            let n = self.sole_axes[foot][0];
            for c in 0..NC {
                let f = out.forces[foot][c];
                let pc = self.corner_world[foot][c];
                fsum += f;
                tsum += (pc - o).cross(&f);
                let fnc = n.dot(&f);
                fn_sum += fnc;
                cop += pc * fnc;
            }
            out.wrench[foot] = Vector6::new(fsum.x, fsum.y, fsum.z, tsum.x, tsum.y, tsum.z);
            out.cop[foot] = if qp.set.has(foot) && fn_sum > 1e-9 {
                Some(cop / fn_sum)
            } else {
                None
            };
            out.errors.cop[foot] = match (out.cop[foot], self.cop_ref[foot]) {
                (Some(c), Some(r)) => Vector2::new(c.x - r.x, c.y - r.y),
                _ => Vector2::zeros(),
            };
            out.errors.swing[foot] = if qp.set.has(foot) {
                0.0
            } else {
                let mut e = 0.0;
                for i in 0..6 {
                    let ai = row_dot(&self.j_foot[foot], i, &out.qdd) + self.drift_foot[foot][i];
                    e += (ai - self.swing_des[foot][i]).powi(2);
                }
                e.sqrt()
            };
        }
        let mut com = self.com_drift - self.com_des;
        for r in 0..3 {
            com[r] += row_dot(&data.jacobian_com, r, &out.qdd);
        }
        out.errors.com_acc = com;
        let mut moment = z3;
        for foot in 0..2 {
            for c in 0..NC {
                moment += (self.corner_world[foot][c] - data.com).cross(&out.forces[foot][c]);
            }
        }
        out.errors.angular_momentum_rate = moment - self.kdot_des;
        let (mut pe, mut oe) = (0.0, 0.0);
        for j in model.joints.iter().skip(1) {
            if j.nq() == 1 && j.nv() == 1 {
                pe += (out.qdd[j.idx_v] - self.posture_des[j.idx_v]).powi(2);
            } else if j.kind == JointKind::FreeFlyer {
                for i in j.idx_v + 3..j.idx_v + 6 {
                    oe += (out.qdd[i] - self.posture_des[i]).powi(2);
                }
            }
        }
        out.errors.posture = pe.sqrt();
        out.errors.base_orientation = oe.sqrt();
        let _ = v;
        Ok(&self.out)
    }
}

/// Writes the PD-target weight of every dof into `weight` (nv; see
/// `WholeBodyController::dof_weight`); entries of other dofs are left as they are.
fn fill_dof_weights(model: &Model, w: &WbcWeights, weight: &mut [f64]) {
    for j in model.joints.iter().skip(1) {
        if j.nq() == 1 && j.nv() == 1 {
            weight[j.idx_v] = w.posture;
        } else if j.kind == JointKind::FreeFlyer {
            weight[j.idx_v + 3..j.idx_v + 6].fill(w.base_orientation);
        }
    }
}
