//! [`MultibodyPlant`]: the full-body plant of DESIGN §10, built once from a
//! `poise_wbc` [`Model`], a [`ContactGeometry`] and a [`Terrain`], then stepped.
//!
//! One step of `dt` (0.5 ms by default), semi-implicit Euler:
//! 1. generalised force: the torques saturated at the URDF effort limits, joint
//!    viscous friction, and the joint-limit springs (stiff one-sided spring-dampers);
//! 2. external forces: the contact forces of the current state (computed at the end
//!    of the previous step) and the active pushes, as LOCAL joint forces;
//! 3. forward dynamics by our ABA with those forces ([`aba_with_forces`]), no second
//!    dynamics implementation;
//! 4. `v⁺ = v + dt q̈`, `q⁺ = q ⊕ dt v⁺` ([`poise_rbd::integrate`]: the base rotates by
//!    the exponential map; its quaternion is renormalised so it stays unit);
//! 5. floating base: the base velocity corrected by the rigid twist that makes the
//!    spatial momentum equal its balance `h + dt W_ext` ([`PlantConfig::conserve_momentum`]);
//! 6. kinematics of the new state, its contact forces, COM, COPs and flags.
//!
//! So after `step`, [`MultibodyPlant::q`], [`MultibodyPlant::data`] (joint and frame
//! placements, joint velocities), [`MultibodyPlant::contacts`] and the COM/COP
//! outputs all describe the same instant `t`: a logger reads them without
//! recomputing anything. The step allocates nothing (DESIGN §9); bad input returns a
//! [`PlantError`] before any state changes. The read side (state, contacts, COPs,
//! COM, IMU) is the `readout` module.

mod readout;

use nalgebra::{DMatrix, DVector, Vector3};
use poise_rbd::spatial::{ang, join, lin};
use poise_rbd::{
    aba_with_forces, compute_drift_kinematics, compute_joint_jacobians, crba, integrate, Data, Force, FrameKind,
    Inertia, JointKind, Model,
};

use super::contact::{contact_force, ContactForce, ContactGeometry, ContactParams};
use super::error::PlantError;
use super::terrain::Terrain;

/// Maximum number of scheduled pushes (preallocated).
pub const MAX_PUSHES: usize = 16;

poise_settings::settings! {
    /// Plant settings; `Default` holds the DESIGN §10 defaults. Every field sizes or
    /// derives what [`MultibodyPlant::new`] builds (the damping cap from `dt`, the
    /// contact law, the limit springs, the IMU frame), so every field is fixed at setup;
    /// [`MultibodyPlant::set_dt`] and [`MultibodyPlant::set_contact_params`] change the
    /// step and the contact law of a built plant.
    #[derive(Debug, Clone, PartialEq)]
    pub struct PlantConfig => PlantError {
        /// Time step (s); 0.5 ms.
        [setup] pub dt: f64 = 5e-4,
        /// Contact law; `None` derives it from the robot's mass
        /// ([`ContactParams::for_mass`], 1 mm static sinkage over the foot points) and
        /// caps both dampers at `0.5 / (dt λ_max)`, λ_max the largest eigenvalue of the
        /// contact points' inverse inertia `J M⁻¹ Jᵀ` at the neutral posture, so the
        /// explicit damper stays stable on the lightest contact mode. For G1 that mode is
        /// a foot rocking on its corners (λ_max ≈ 21 /kg, about 50 g): c = 47.5 N s/m
        /// instead of the near-critical 826, so a landing bounces before it settles. A
        /// given `ContactParams` is used as it is.
        [setup] pub contact: Option<ContactParams> = None,
        /// Static sinkage used when `contact` is `None` (m); 1 mm.
        [setup] pub sinkage: f64 = 1e-3,
        /// Joint viscous friction (N m s/rad), on every actuated dof; 0.
        [setup] pub joint_damping: f64 = 0.0,
        /// Natural frequency of the joint-limit springs on each joint's effective
        /// inertia ([`poise_rbd::effective_joint_inertia`] at the neutral posture)
        /// (rad/s); 500 (ω dt = 0.25 at 0.5 ms). 0 disables the limits.
        [setup] pub limit_frequency: f64 = 500.0,
        /// Link carrying the IMU for [`super::Sensors`]; `None` uses the base joint's body.
        [setup] pub imu_link: Option<String> = None,
        /// Floating base: after each step, correct the base velocity by the rigid
        /// twist that makes the system's spatial momentum equal its balance
        /// `h⁺ = h + dt W_ext` (gravity, contacts, pushes). The plain semi-implicit
        /// step drifts the momentum by O(dt²) per step (≈1e-3 over 2 s for a tumbling
        /// G1); the correction is of the same order, so accuracy is unchanged, but a
        /// free-floating robot then keeps its momentum to rounding. On by default.
        [setup] pub conserve_momentum: bool = true,
    }
}

impl PlantConfig {
    /// The step finite and positive, the sinkage positive, the joint damping and the
    /// limit frequency finite and ≥ 0 (a given contact law is checked once the plant
    /// knows the robot, with the derived one).
    pub fn validate(&self) -> Result<(), PlantError> {
        check_dt(self.dt)?;
        for (name, value) in [
            ("sinkage", self.sinkage),
            ("joint_damping", self.joint_damping),
            ("limit_frequency", self.limit_frequency),
        ] {
            if !value.is_finite() || value < 0.0 || (name == "sinkage" && value == 0.0) {
                return Err(PlantError::BadSetting {
                    name,
                    value,
                    reason: "must be finite and non-negative (sinkage positive)",
                });
            }
        }
        Ok(())
    }
}

/// A force and torque (world frame, torque about the link origin) on a link over
/// `[start, start + duration)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Push {
    /// Frame index of the link.
    pub frame: usize,
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
    pub start: f64,
    pub duration: f64,
}

impl Push {
    fn active(&self, t: f64) -> bool {
        t >= self.start && t < self.start + self.duration
    }
}

/// A contact point resolved to its joint.
#[derive(Debug, Clone, Copy)]
struct PointInfo {
    joint: usize,
    /// Position in the joint frame.
    r: Vector3<f64>,
    foot: Option<usize>,
}

/// A joint-limit spring on one dof.
#[derive(Debug, Clone, Copy)]
struct Limit {
    iq: usize,
    iv: usize,
    lower: f64,
    upper: f64,
    k: f64,
    c: f64,
}

/// A foot: its link frame and joint.
#[derive(Debug, Clone)]
pub struct Foot {
    pub link: String,
    pub frame: usize,
    pub joint: usize,
}

/// The floating-base (or fixed-base) multibody plant with compliant contact.
#[derive(Debug, Clone)]
pub struct MultibodyPlant {
    model: Model,
    data: Data,
    terrain: Terrain,
    params: ContactParams,
    dt: f64,
    joint_damping: f64,
    /// First actuated velocity index (6 with a free-flyer, else 0).
    v0: usize,
    mass: f64,
    t: f64,
    q: DVector<f64>,
    v: DVector<f64>,
    q_next: DVector<f64>,
    v_next: DVector<f64>,
    tau: DVector<f64>,
    tau_applied: DVector<f64>,
    ddq: DVector<f64>,
    fext: Vec<Force>,
    limits: Vec<Limit>,
    points: Vec<PointInfo>,
    anchors: Vec<Option<Vector3<f64>>>,
    contacts: Vec<ContactForce>,
    feet: Vec<Foot>,
    foot_cop: Vec<Option<Vector3<f64>>>,
    cop: Option<Vector3<f64>>,
    /// Frames whose origins flag non-foot contact.
    watch: Vec<usize>,
    non_foot_contact: bool,
    pushes: Vec<Push>,
    com: Vector3<f64>,
    com_vel: Vector3<f64>,
    com_acc: Vector3<f64>,
    imu: (usize, usize),
    imu_specific_force: Vector3<f64>,
    mobility: f64,
    conserve_momentum: bool,
    /// The momentum balance's spatial momentum about the world origin (world axes).
    momentum: Force,
    /// The external wrench of the current state about the world origin.
    wrench: Force,
}

impl MultibodyPlant {
    /// Build the plant: resolve the contact points and feet to joints, size every
    /// buffer, derive the contact law and joint-limit springs, and start at the
    /// neutral configuration at rest (call [`MultibodyPlant::reset`] or
    /// [`MultibodyPlant::reset_above_terrain`] next).
    pub fn new(
        model: Model,
        geometry: &ContactGeometry,
        terrain: Terrain,
        config: &PlantConfig,
    ) -> Result<MultibodyPlant, PlantError> {
        config.validate()?;
        let floating = model.joints.get(1).is_some_and(|j| j.kind == JointKind::FreeFlyer);
        let v0 = if floating { 6 } else { 0 };
        let mass = model.total_mass();

        let link = |name: &str| -> Result<usize, PlantError> {
            model
                .frame_id(name)
                .filter(|&f| model.frames[f].kind == FrameKind::Body)
                .ok_or_else(|| PlantError::UnknownLink(name.to_string()))
        };
        let mut points = Vec::with_capacity(geometry.len());
        let mut feet = Vec::with_capacity(geometry.feet.len());
        for (k, foot) in geometry.feet.iter().enumerate() {
            let f = link(&foot.link)?;
            let fr = &model.frames[f];
            feet.push(Foot {
                link: foot.link.clone(),
                frame: f,
                joint: fr.parent_joint,
            });
            for p in &foot.points {
                points.push(PointInfo {
                    joint: fr.parent_joint,
                    r: fr.placement.act_point(p),
                    foot: Some(k),
                });
            }
        }
        for (name, p) in &geometry.others {
            let fr = &model.frames[link(name)?];
            points.push(PointInfo {
                joint: fr.parent_joint,
                r: fr.placement.act_point(p),
                foot: None,
            });
        }
        if points.iter().any(|p| !p.r.iter().all(|x| x.is_finite())) {
            return Err(PlantError::BadSetting {
                name: "contact point",
                value: f64::NAN,
                reason: "must be finite",
            });
        }
        let watch = model
            .frames
            .iter()
            .enumerate()
            .filter(|(_, f)| {
                f.kind == FrameKind::Body && f.parent_joint != 0 && !feet.iter().any(|ft| ft.joint == f.parent_joint)
            })
            .map(|(k, _)| k)
            .collect();
        let imu_frame = match &config.imu_link {
            Some(name) => link(name)?,
            None => model
                .frames
                .iter()
                .position(|f| f.kind == FrameKind::Body && f.parent_joint == 1)
                .unwrap_or(0),
        };
        let imu = (imu_frame, model.frames[imu_frame].parent_joint);

        let mut data = Data::new(&model);
        let q = poise_rbd::neutral(&model);
        let mobility = contact_mobility(&model, &mut data, &q, &points)?;
        let params = match config.contact {
            Some(p) => p,
            None => {
                let mut p = ContactParams::for_mass(mass, model.gravity.norm(), geometry.foot_points(), config.sinkage);
                // The dampers act explicitly: keep dt c λ_max ≤ 1/2 on the lightest
                // contact mode so light feet do not chatter (a stable, less damped bounce).
                let cap = 0.5 / (config.dt * mobility.max(1e-12));
                p.damping = p.damping.min(cap);
                p.tangential_damping = p.tangential_damping.min(cap);
                p
            }
        };
        params.validate()?;
        let diag = poise_rbd::effective_joint_inertia(&model, &mut data, &q)?;
        let w = config.limit_frequency;
        let limits = model
            .joints
            .iter()
            .filter(|j| matches!(j.kind, JointKind::Revolute { .. } | JointKind::Prismatic { .. }) && w > 0.0)
            .map(|j| {
                let m = diag[j.idx_v].max(1e-9);
                Limit {
                    iq: j.idx_q,
                    iv: j.idx_v,
                    lower: model.lower_position_limit[j.idx_q],
                    upper: model.upper_position_limit[j.idx_q],
                    k: m * w * w,
                    c: 2.0 * m * w,
                }
            })
            .collect();
        let (nq, nv, nj, np) = (model.nq, model.nv, model.njoints(), points.len());
        let mut plant = MultibodyPlant {
            data,
            terrain,
            params,
            dt: config.dt,
            joint_damping: config.joint_damping,
            v0,
            mass,
            t: 0.0,
            q: q.clone(),
            v: DVector::zeros(nv),
            q_next: DVector::zeros(nq),
            v_next: DVector::zeros(nv),
            tau: DVector::zeros(nv),
            tau_applied: DVector::zeros(nv - v0),
            ddq: DVector::zeros(nv),
            fext: vec![Force::zeros(); nj],
            limits,
            anchors: vec![None; np],
            contacts: points.iter().map(|p| ContactForce::idle(p.foot)).collect(),
            points,
            foot_cop: vec![None; feet.len()],
            feet,
            cop: None,
            watch,
            non_foot_contact: false,
            pushes: Vec::with_capacity(MAX_PUSHES),
            com: Vector3::zeros(),
            com_vel: Vector3::zeros(),
            com_acc: Vector3::zeros(),
            imu,
            imu_specific_force: Vector3::zeros(),
            mobility,
            conserve_momentum: config.conserve_momentum && floating,
            momentum: Force::zeros(),
            wrench: Force::zeros(),
            model,
        };
        plant.reset(&q, &DVector::zeros(nv))?;
        Ok(plant)
    }

    /// Restart at (q, v), t = 0, forgetting every stiction anchor.
    pub fn reset(&mut self, q: &DVector<f64>, v: &DVector<f64>) -> Result<(), PlantError> {
        check_state(&self.model, q, v)?;
        self.q.copy_from(q);
        self.normalize_base();
        self.v.copy_from(v);
        self.t = 0.0;
        self.anchors.fill(None);
        self.ddq.fill(0.0);
        self.com_acc = Vector3::zeros();
        self.evaluate(true)?;
        // Until the first step: the reading of the IMU at rest, −g in its frame.
        self.imu_specific_force = self.data.o_m_f[self.imu.0].rotation.transpose() * -self.model.gravity;
        Ok(())
    }

    /// Restart at rest at `q` with the base shifted vertically so the lowest contact
    /// point is `clearance` above the terrain (negative: that deep below it, at most
    /// 1 cm; at most 10 m above).
    pub fn reset_above_terrain(&mut self, q: &DVector<f64>, clearance: f64) -> Result<(), PlantError> {
        // Deeper than 1 cm the contact springs would throw the robot up (a drop of
        // −1 m sent G1 28 m high); higher than 10 m is no drop test.
        if !(clearance.is_finite() && (-0.01..=10.0).contains(&clearance)) {
            return Err(PlantError::BadSetting {
                name: "clearance",
                value: clearance,
                reason: "must be finite, from -0.01 m (into the ground) to 10 m",
            });
        }
        if self.v0 != 6 {
            return Err(PlantError::BadSetting {
                name: "reset_above_terrain",
                value: clearance,
                reason: "needs a floating base",
            });
        }
        let v = DVector::zeros(self.model.nv);
        let mut q = q.clone();
        // The depth is along each plane's normal; two passes settle the vertical shift.
        for _ in 0..3 {
            self.reset(&q, &v)?;
            let lowest = self
                .contacts
                .iter()
                .map(|c| -c.depth / c.normal.z)
                .fold(f64::INFINITY, f64::min);
            if lowest.is_finite() {
                q[self.model.joints[1].idx_q + 2] += clearance - lowest;
            }
        }
        self.reset(&q, &v)
    }

    /// Change the time step (checked; the plant keeps its old one on error). The
    /// derived damping cap (see [`PlantConfig::contact`]) keeps its construction-dt
    /// value, so a longer step may need a new plant.
    pub fn set_dt(&mut self, dt: f64) -> Result<(), PlantError> {
        check_dt(dt)?;
        self.dt = dt;
        Ok(())
    }

    /// Retune the contact law of a built plant, e.g. softer or more slippery ground
    /// (checked with [`ContactParams::validate_as_update`]; the plant keeps its old
    /// law on error). Allocation-free; the stiction anchors are kept, so a sticking
    /// point goes on sticking under the new springs.
    pub fn set_contact_params(&mut self, params: ContactParams) -> Result<(), PlantError> {
        params.validate_as_update(&self.params)?;
        self.params = params;
        Ok(())
    }

    /// Replace the terrain (not a real-time call: the old terrain is dropped).
    pub fn set_terrain(&mut self, terrain: Terrain) -> Result<(), PlantError> {
        self.terrain = terrain;
        self.anchors.fill(None);
        self.evaluate(false)
    }

    /// Schedule a push on a link: `force` (N, world) at the link origin and `torque`
    /// (N m, world) over `[start, start + duration)` s.
    pub fn add_push(
        &mut self,
        link: &str,
        force: Vector3<f64>,
        torque: Vector3<f64>,
        start: f64,
        duration: f64,
    ) -> Result<(), PlantError> {
        let frame = self
            .model
            .frame_id(link)
            .filter(|&f| self.model.frames[f].kind == FrameKind::Body)
            .ok_or_else(|| PlantError::UnknownLink(link.to_string()))?;
        if !(force.iter().chain(torque.iter()).all(|x| x.is_finite()) && start.is_finite() && duration.is_finite()) {
            return Err(PlantError::BadSetting {
                name: "push",
                value: f64::NAN,
                reason: "force, torque and times must be finite",
            });
        }
        if start < 0.0 || duration <= 0.0 {
            return Err(PlantError::BadSetting {
                name: "push",
                value: if start < 0.0 { start } else { duration },
                reason: "a push starts at t >= 0 and lasts > 0 s",
            });
        }
        if self.pushes.len() == MAX_PUSHES {
            return Err(PlantError::TooManyPushes(MAX_PUSHES));
        }
        self.pushes.push(Push {
            frame,
            force,
            torque,
            start,
            duration,
        });
        Ok(())
    }

    /// Remove every scheduled push.
    pub fn clear_pushes(&mut self) {
        self.pushes.clear();
    }

    /// Advance one step with joint torques `tau` (one per actuated dof, in the
    /// model's velocity order after the base). Allocation-free; on error nothing
    /// changes.
    pub fn step(&mut self, tau: &[f64]) -> Result<(), PlantError> {
        let na = self.model.nv - self.v0;
        if tau.len() != na {
            return Err(PlantError::TorqueSize {
                expected: na,
                got: tau.len(),
            });
        }
        if let Some(index) = tau.iter().position(|t| !t.is_finite()) {
            return Err(PlantError::NonFiniteTorque { index });
        }
        self.tau.fill(0.0);
        for (k, &t) in tau.iter().enumerate() {
            let iv = self.v0 + k;
            let lim = self.model.effort_limit[iv];
            let t = t.clamp(-lim, lim);
            self.tau_applied[k] = t;
            self.tau[iv] = t - self.joint_damping * self.v[iv];
        }
        for l in &self.limits {
            let (q, v) = (self.q[l.iq], self.v[l.iv]);
            // One-sided: the spring-damper pushes back into the range, never pulls.
            let f = if q > l.upper {
                (-l.k * (q - l.upper) - l.c * v).min(0.0)
            } else if q < l.lower {
                (l.k * (l.lower - q) - l.c * v).max(0.0)
            } else {
                0.0
            };
            self.tau[l.iv] += f;
        }
        self.fill_external_forces();
        let ddq = aba_with_forces(&self.model, &mut self.data, &self.q, &self.v, &self.tau, &self.fext)?;
        self.v_next.copy_from(&self.v);
        self.v_next.axpy(self.dt, ddq, 1.0);
        self.ddq.copy_from(ddq);
        integrate(&self.model, &self.q, &self.v_next, self.dt, &mut self.q_next)
            .map_err(|_| PlantError::Diverged { t: self.t })?;
        if !(self.q_next.iter().all(|x| x.is_finite()) && self.v_next.iter().all(|x| x.is_finite())) {
            return Err(PlantError::Diverged { t: self.t });
        }
        // The accelerometer reads the specific force of the step's dynamics:
        // ABA's `a_gf` already includes the −g offset of the universe.
        let (f, j) = self.imu;
        let pl = self.model.frames[f].placement;
        let a = pl.act_inv_motion(&self.data.a_gf[j]);
        let vel = pl.act_inv_motion(&self.data.v[j]);
        self.imu_specific_force = lin(&a) + ang(&vel).cross(&lin(&vel));

        std::mem::swap(&mut self.q, &mut self.q_next);
        std::mem::swap(&mut self.v, &mut self.v_next);
        self.normalize_base();
        self.t += self.dt;
        let momentum = self.momentum;
        self.momentum += self.wrench * self.dt;
        compute_drift_kinematics(&self.model, &mut self.data, &self.q, &self.v)?;
        if self.conserve_momentum && self.mass > 0.0 {
            self.project_momentum();
            if !self.v.iter().all(|x| x.is_finite()) {
                // Undo: the old state is still in q_next / v_next.
                std::mem::swap(&mut self.q, &mut self.q_next);
                std::mem::swap(&mut self.v, &mut self.v_next);
                self.t -= self.dt;
                self.momentum = momentum;
                compute_drift_kinematics(&self.model, &mut self.data, &self.q, &self.v)?;
                return Err(PlantError::Diverged { t: self.t });
            }
        }
        self.outputs(false);
        Ok(())
    }

    fn normalize_base(&mut self) {
        if self.v0 == 6 {
            let iq = self.model.joints[1].idx_q;
            let mut quat = self.q.fixed_rows_mut::<4>(iq + 3);
            let n = quat.norm();
            if n > 0.0 {
                quat /= n;
            }
        }
    }

    /// Contact forces of the current state and the active pushes as LOCAL joint
    /// forces (`data` holds the current kinematics).
    fn fill_external_forces(&mut self) {
        self.fext.fill(Force::zeros());
        let weight = self.model.gravity * self.mass;
        let mut w = join(&weight, &self.com.cross(&weight));
        for (p, c) in self.points.iter().zip(&self.contacts) {
            if c.in_contact {
                let fl = self.data.o_m_i[p.joint].rotation.transpose() * c.force;
                self.fext[p.joint] += join(&fl, &p.r.cross(&fl));
                w += join(&c.force, &c.position.cross(&c.force));
            }
        }
        for push in &self.pushes {
            if push.active(self.t) {
                let j = self.model.frames[push.frame].parent_joint;
                let m = &self.data.o_m_i[j];
                let at = self.data.o_m_f[push.frame].translation;
                let arm = at - m.translation;
                let rt = m.rotation.transpose();
                self.fext[j] += join(&(rt * push.force), &(rt * (push.torque + arm.cross(&push.force))));
                w += join(&push.force, &(push.torque + at.cross(&push.force)));
            }
        }
        self.wrench = w;
    }

    /// Spatial momentum about the world origin and the composite inertia (world) of
    /// the current kinematics.
    fn momentum_and_inertia(&self) -> (Force, Inertia) {
        let mut h = Force::zeros();
        let mut total = Inertia::zero();
        for i in 1..self.model.njoints() {
            let (m, b) = (&self.data.o_m_i[i], &self.model.inertias[i]);
            h += m.act_force(&b.mul_motion(&self.data.v[i]));
            total = total.add(&b.transformed(m));
        }
        (h, total)
    }

    /// Add to the whole robot the rigid twist that brings its momentum to the
    /// balance's (see [`PlantConfig::conserve_momentum`]).
    fn project_momentum(&mut self) {
        let (h, total) = self.momentum_and_inertia();
        let dh = self.momentum - h;
        let (dp, dl) = (lin(&dh), ang(&dh));
        let c = total.lever;
        let Some(ic_inv) = total.inertia.try_inverse() else {
            return;
        };
        let w = ic_inv * (dl - c.cross(&dp));
        let vc = dp / total.mass;
        let dv = join(&(vc - w.cross(&c)), &w);
        let db = self.data.o_m_i[1].act_inv_motion(&dv);
        for r in 0..6 {
            self.v[r] += db[r];
        }
        for i in 1..self.model.njoints() {
            let d = self.data.o_m_i[i].act_inv_motion(&dv);
            self.data.v[i] += d;
        }
    }

    /// Kinematics and outputs of a new state (reset, terrain change).
    fn evaluate(&mut self, reset: bool) -> Result<(), PlantError> {
        compute_drift_kinematics(&self.model, &mut self.data, &self.q, &self.v)?;
        if self.conserve_momentum && self.mass > 0.0 {
            self.momentum = self.momentum_and_inertia().0;
        }
        self.outputs(reset);
        Ok(())
    }

    /// Contact forces, COM, COPs and the non-foot flag of the current state (its
    /// kinematics are in `data`). `reset`: the COM acceleration is Newton's or zero.
    fn outputs(&mut self, reset: bool) {
        let mut total = Vector3::zeros();
        for (k, p) in self.points.iter().enumerate() {
            let m = &self.data.o_m_i[p.joint];
            let x = m.act_point(&p.r);
            let vl = self.data.v[p.joint];
            let xd = m.rotation * (lin(&vl) + ang(&vl).cross(&p.r));
            let tp = self.terrain.query(&x);
            let (force, normal_force, sliding) =
                contact_force(&self.params, &x, &xd, tp.depth, &tp.normal, &mut self.anchors[k]);
            total += force;
            self.contacts[k] = ContactForce {
                position: x,
                velocity: xd,
                force,
                normal_force,
                depth: tp.depth,
                normal: tp.normal,
                in_contact: tp.depth > 0.0,
                sliding,
                foot: p.foot,
            };
        }
        // COPs: normal-force-weighted mean of the touching points.
        let (mut sw, mut sx) = (0.0, Vector3::zeros());
        for (i, cop) in self.foot_cop.iter_mut().enumerate() {
            let (mut w, mut x) = (0.0, Vector3::zeros());
            for c in self.contacts.iter().filter(|c| c.foot == Some(i)) {
                w += c.normal_force;
                x += c.position * c.normal_force;
            }
            *cop = (w > 0.0).then(|| x / w);
            sw += w;
            sx += x;
        }
        self.cop = (sw > 0.0).then(|| sx / sw);
        self.non_foot_contact = self.contacts.iter().any(|c| c.foot.is_none() && c.in_contact)
            || self
                .watch
                .iter()
                .any(|&f| self.terrain.query(&self.data.o_m_f[f].translation).depth > 0.0);
        let (c, cv) = poise_rbd::center_of_mass_and_velocity(&self.model, &self.data);
        if self.v0 == 6 && self.mass > 0.0 {
            // Newton: m c̈ = m g + Σ external forces, exact at this instant.
            for push in self.pushes.iter().filter(|p| p.active(self.t)) {
                total += push.force;
            }
            self.com_acc = self.model.gravity + total / self.mass;
        } else if !reset {
            self.com_acc = (cv - self.com_vel) / self.dt;
        }
        self.com = c;
        self.com_vel = cv;
    }
}

/// Largest eigenvalue of `J M⁻¹ Jᵀ` over all contact points (3 rows each) at q:
/// the inverse of the lightest effective mass a contact force acts on.
fn contact_mobility(model: &Model, data: &mut Data, q: &DVector<f64>, points: &[PointInfo]) -> Result<f64, PlantError> {
    if points.is_empty() {
        return Ok(0.0);
    }
    let m = crba(model, data, q)?.clone();
    compute_joint_jacobians(model, data, q)?;
    let mut jac = DMatrix::zeros(3 * points.len(), model.nv);
    for (k, p) in points.iter().enumerate() {
        let x = data.o_m_i[p.joint].act_point(&p.r);
        let mut j = p.joint;
        while j != 0 {
            let jm = &model.joints[j];
            for c in jm.idx_v..jm.idx_v + jm.nv() {
                let w = data.jacobian.fixed_view::<6, 1>(0, c);
                let (v, om) = (Vector3::new(w[0], w[1], w[2]), Vector3::new(w[3], w[4], w[5]));
                let vel = v + om.cross(&x);
                for r in 0..3 {
                    jac[(3 * k + r, c)] = vel[r];
                }
            }
            j = jm.parent;
        }
    }
    let chol = m
        .cholesky()
        .ok_or(PlantError::Dynamics(poise_rbd::DynamicsError::Singular(0)))?;
    let g = &jac * chol.solve(&jac.transpose());
    Ok(g.symmetric_eigenvalues().max())
}

fn check_dt(dt: f64) -> Result<(), PlantError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(PlantError::BadTimeStep(dt))
    }
}

fn check_state(model: &Model, q: &DVector<f64>, v: &DVector<f64>) -> Result<(), PlantError> {
    let bad = |what, expected, got| PlantError::BadState(poise_rbd::DynamicsError::Dimension { what, expected, got });
    if q.len() != model.nq {
        return Err(bad("q", model.nq, q.len()));
    }
    if v.len() != model.nv {
        return Err(bad("v", model.nv, v.len()));
    }
    if !q.iter().chain(v.iter()).all(|x| x.is_finite()) {
        return Err(PlantError::BadState(poise_rbd::DynamicsError::NonFinite("state")));
    }
    // A base quaternion off unit norm is refused, not normalised: it is a caller's
    // layout or unit error (a zero one has no direction to normalise to).
    poise_rbd::check_configuration(model, q).map_err(PlantError::BadState)
}
