//! The whole-body inverse-dynamics QP of DESIGN §7 (paper eqs 22–25), built once
//! per robot and contact set and solved as a small dense second-order cone
//! program ([`crate::socp`]).
//!
//! # Decision variable
//!
//! The QP is posed over X = [q̈ (nv), τ (the actuated dofs: nv − 6 for a floating
//! base), f (3 per sole corner, 4 corners per stance foot, world axes)]. Each
//! foot's contact wrench is parametrised by **four corner forces** at the corners
//! of its sole rectangle ([`FootConfig::corners`]): then each friction cone is an
//! exact second-order cone per corner, ‖f_t‖ ≤ μ f_n, unilaterality is
//! f_n ≥ f_min, and the centre of pressure stays inside the sole (a convex
//! combination of the corners) without any further row — paper eq. 25's COP
//! constraint holds by construction. The foot wrench at the sole frame origin is
//! `[Σ f_i; Σ r_i × f_i]` ([`WbcOutput::wrench`]).
//!
//! # Elimination of q̈ (what the solver sees)
//!
//! The equations of motion (eq. 23), `M q̈ + h = Sᵀ τ + Σ J_cᵀ f_c` (J_c the linear
//! LOCAL_WORLD_ALIGNED Jacobian of each corner), are all nv rows of equality with
//! M positive definite, so q̈ is eliminated exactly: `q̈ = G_q x + g₀` with
//! x = [τ, f], `G_q = M⁻¹ [Sᵀ, J_cᵀ]`, `g₀ = −M⁻¹ h` (one Cholesky of M per tick).
//! Every constraint that is left acts on the raw variables — torque bounds on one
//! τ each, the cones on one corner force each — which is the structure
//! [`crate::socp::DenseIpm`] exploits; eliminating τ instead would turn the torque
//! limits into dense rows. The solver's problem, x = [τ, f] (n = 29 + 24 on G1
//! standing):
//!
//! * equalities, eq. 24: `J_foot G_q x = −J̇_foot v − J_foot g₀` (6 per stance
//!   foot, LWA);
//! * nonnegative rows, eq. 25: `τ ≤ τ_max`, `−τ ≤ τ_max` (URDF effort limits ×
//!   [`WbcConfig::torque_limit_scale`]), `−n·f_i ≤ −f_min` per corner;
//! * second-order cones, eq. 25: `(μ n·f_i, t₁·f_i, t₂·f_i) ∈ SOC(3)` per corner,
//!   n, t₁, t₂ the sole frame's z, x, y axes.
//!
//! # Cost (eq. 22), ½ Σ w ‖A_t X − b_t‖²
//!
//! COM acceleration `J_com q̈ + J̇_com v = a*_com + kp (c* − c) + kd (ċ* − ċ)`;
//! swing-foot acceleration (feet not in the contact set) `J_foot q̈ + J̇ v =` a PD
//! on the placement ([`crate::tasks::placement_error`]); per-foot COP
//! `Σ (n·f_i)(p_i − r*)_{xy} = 0` (normal-force weighted, optional); posture on the
//! one-dof joints; and regularisation of q̈, τ and f. Each q̈ term becomes a term
//! in x through `q̈ = G_q x + g₀`; the Hessian is dense in x.
//!
//! # Backends
//!
//! [`WbcSolver::Ipm`] (default): our dense interior-point method,
//! allocation-free. [`WbcSolver::Clarabel`]: Clarabel 0.11 on the same problem,
//! the reference the tests compare against. One backend per contact set
//! ([`ContactSet::Both`], `Left`, `Right`) is built in [`WholeBodyController::new`];
//! each tick fills the dense problem in place and calls its `update`; switching
//! the contact set selects another prebuilt one.
//!
//! # Real time
//!
//! [`WholeBodyController::prepare`] (dynamics, elimination, task rows, the
//! backend's `update`) and [`WholeBodyController::finish`] (extraction, fallback)
//! do not allocate, and neither does [`WholeBodyController::solve_qp`] with the
//! IPM backend (tests/wbc_alloc.rs). Clarabel 0.11's `solve()` **does** allocate:
//! its timers (`Timers` keeps a `HashMap` of named sections created on the first
//! start of each) and the info/print paths; with that backend it is the only
//! allocating call of a tick.
//!
//! # Failure
//!
//! If the backend does not return `Solved`/`AlmostSolved` (our IPM has no
//! infeasibility certificate: an infeasible QP ends in `MaxIterations` or
//! `NumericalError`), or the solution is not finite,
//! [`WholeBodyController::finish`] returns the **safe output**: q̈ = 0, the
//! contact forces of the last feasible solve for the feet of the current set
//! (zero for a foot that was not in contact then), and gravity-compensation
//! torques `τ = clamp(S (g(q) − Σ J_cᵀ f_last), ±τ_max)`, with `fallback = true`
//! and the solver status. Always finite and bounded.

use nalgebra::{DMatrix, DVector, Vector2, Vector3, Vector6};

use crate::dense;
use crate::error::WbcError;
pub use crate::socp::WbcStatus;
use crate::socp::{ClarabelSocp, DenseIpm, SocpBackend, SocpDims, SocpProblem, SocpSettings};
use crate::tasks;
use poise_rbd::spatial::{skew, Motion, Se3};
use poise_rbd::ReferenceFrame;
use poise_rbd::{Data, JointKind, Model};

/// Which feet are in rigid contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactSet {
    Both,
    Left,
    Right,
}

impl ContactSet {
    const ALL: [ContactSet; 3] = [ContactSet::Both, ContactSet::Left, ContactSet::Right];
    fn index(self) -> usize {
        match self {
            ContactSet::Both => 0,
            ContactSet::Left => 1,
            ContactSet::Right => 2,
        }
    }
    /// Whether foot 0 (left) / 1 (right) is in contact.
    pub fn has(self, foot: usize) -> bool {
        matches!(
            (self, foot),
            (ContactSet::Both, _) | (ContactSet::Left, 0) | (ContactSet::Right, 1)
        )
    }
}

/// A foot: its sole frame and the four corners of its sole rectangle.
#[derive(Debug, Clone, PartialEq)]
pub struct FootConfig {
    /// Frame name (a URDF link); contact rows act on this frame.
    pub frame: String,
    /// Sole corners in that frame (m). Their convex hull is the support polygon.
    pub corners: [Vector3<f64>; 4],
}

impl FootConfig {
    /// A vendored robot's foot as a whole-body-controller foot: its link and its four
    /// sole corners; `None` for a foot that is not a four-cornered sole (Solo12's
    /// point feet).
    pub fn from_foot(foot: &poise_rbd::Foot) -> Option<FootConfig> {
        let corners: [Vector3<f64>; 4] = foot.points.clone().try_into().ok()?;
        Some(FootConfig {
            frame: foot.link.to_string(),
            corners,
        })
    }

    /// Unitree G1 (29 dof rev 1.0): the `*_ankle_roll_link` frames and their sole
    /// rectangles ([`poise_rbd::Robot::feet`]).
    pub fn g1(left: bool) -> FootConfig {
        let feet = poise_rbd::Robot::G1.feet();
        let foot = &feet[if left { 0 } else { 1 }];
        FootConfig::from_foot(foot).expect("G1's feet are four-cornered soles")
    }
}

/// Task weights of the cost (eq. 22).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WbcWeights {
    pub com: f64,
    pub swing: f64,
    pub cop: f64,
    pub posture: f64,
    /// Base (pelvis) orientation: the free-flyer's angular acceleration toward the
    /// orientation of the posture reference q* (DESIGN §11). Without it the base is
    /// free to rotate inside the COM task's null space, and a robot standing on
    /// compliant ground tips over within a second.
    pub base_orientation: f64,
    /// Centroidal angular momentum: the contact forces' moment about the COM,
    /// Σ (p_c − c) × f_c = k̇, toward k̇* = −K k (K = `angular_momentum_damping`).
    /// With the COM task fixing Σ f, this fixes the overall COP at the cart-table
    /// point c − (zc/g) c̈ the MPC planned with; without it the WBC is free to
    /// realise the COM acceleration by spinning the upper body (hip strategy),
    /// and the COP drifts away from the MPC's.
    pub angular_momentum: f64,
    pub qdd_reg: f64,
    pub tau_reg: f64,
    pub force_reg: f64,
}

impl Default for WbcWeights {
    fn default() -> Self {
        Self {
            com: 1e3,
            swing: 1e2,
            cop: 1e-3,
            posture: 1e-1,
            base_orientation: 10.0,
            angular_momentum: 0.0,
            qdd_reg: 1e-6,
            tau_reg: 1e-6,
            force_reg: 1e-7,
        }
    }
}

/// Settings of the whole-body QP; `Default` holds the G1 values. Builder methods
/// per field (Clarabel style), checked by [`WbcConfig::validate`] in `new`.
#[derive(Debug, Clone, PartialEq)]
pub struct WbcConfig {
    /// Left foot, right foot.
    pub feet: [FootConfig; 2],
    /// Friction coefficient μ (default 0.7).
    pub friction: f64,
    /// Minimum normal force per corner, N (default 0).
    pub min_normal_force: f64,
    /// Whether the reference may raise the minimum normal force of one foot
    /// ([`WbcReference::min_normal_force`], e.g. to press a landing foot flat onto
    /// the ground); builds the unilateral rows (default false).
    pub per_foot_min_normal_force: bool,
    /// Multiplies the URDF effort limits (default 1).
    pub torque_limit_scale: f64,
    pub weights: WbcWeights,
    /// COM PD gains (default 50, 2√50).
    pub com_kp: f64,
    pub com_kd: f64,
    /// Swing-foot placement PD gains (default 400, 40).
    pub swing_kp: f64,
    pub swing_kd: f64,
    /// Posture PD gains, also those of the base orientation (default 20, 2√20).
    pub posture_kp: f64,
    pub posture_kd: f64,
    /// Velocity damping of the stance contacts, 1/s (default 20): the stance rows
    /// ask J q̈ + J̇v = −k J v instead of 0. Rigid contact (eq. 24) is k = 0; on real
    /// or compliant ground a stance foot moves a little and the undamped constraint
    /// lets that velocity persist, so the feet drift until the robot falls.
    pub contact_damping: f64,
    /// Damping K of the centroidal angular momentum task, 1/s (default 10).
    pub angular_momentum_damping: f64,
    /// Interior-point iteration limit (default 100).
    pub max_iter: u32,
    /// Relative gap and feasibility tolerance of the solver (default 1e-10).
    pub tolerance: f64,
    /// Which backend solves the QP (default [`WbcSolver::Ipm`]).
    pub solver: WbcSolver,
}

/// The backend of the whole-body QP ([`crate::socp`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WbcSolver {
    /// Our dense interior-point method: allocation-free, the fast one.
    #[default]
    Ipm,
    /// Clarabel 0.11, the reference (its `solve()` allocates).
    Clarabel,
}

impl WbcSolver {
    pub const ALL: [WbcSolver; 2] = [WbcSolver::Ipm, WbcSolver::Clarabel];
    pub fn label(self) -> &'static str {
        match self {
            WbcSolver::Ipm => "ipm",
            WbcSolver::Clarabel => "clarabel",
        }
    }
}

impl std::str::FromStr for WbcSolver {
    type Err = WbcError;
    fn from_str(s: &str) -> Result<Self, WbcError> {
        match s {
            "ipm" => Ok(WbcSolver::Ipm),
            "clarabel" => Ok(WbcSolver::Clarabel),
            _ => Err(WbcError::UnknownSolver(s.to_string())),
        }
    }
}

impl Default for WbcConfig {
    fn default() -> Self {
        Self {
            feet: [FootConfig::g1(true), FootConfig::g1(false)],
            friction: 0.7,
            min_normal_force: 0.0,
            per_foot_min_normal_force: false,
            torque_limit_scale: 1.0,
            weights: WbcWeights::default(),
            com_kp: 50.0,
            com_kd: 2.0 * 50f64.sqrt(),
            swing_kp: 400.0,
            swing_kd: 40.0,
            posture_kp: 20.0,
            posture_kd: 2.0 * 20f64.sqrt(),
            contact_damping: 20.0,
            angular_momentum_damping: 10.0,
            max_iter: 100,
            tolerance: 1e-10,
            solver: WbcSolver::Ipm,
        }
    }
}

impl WbcConfig {
    pub fn feet(mut self, left: FootConfig, right: FootConfig) -> Self {
        self.feet = [left, right];
        self
    }
    pub fn friction(mut self, mu: f64) -> Self {
        self.friction = mu;
        self
    }
    pub fn min_normal_force(mut self, f: f64) -> Self {
        self.min_normal_force = f;
        self
    }
    pub fn torque_limit_scale(mut self, s: f64) -> Self {
        self.torque_limit_scale = s;
        self
    }
    pub fn weights(mut self, w: WbcWeights) -> Self {
        self.weights = w;
        self
    }
    pub fn com_gains(mut self, kp: f64, kd: f64) -> Self {
        self.com_kp = kp;
        self.com_kd = kd;
        self
    }
    pub fn swing_gains(mut self, kp: f64, kd: f64) -> Self {
        self.swing_kp = kp;
        self.swing_kd = kd;
        self
    }
    pub fn contact_damping(mut self, k: f64) -> Self {
        self.contact_damping = k;
        self
    }
    pub fn angular_momentum_damping(mut self, k: f64) -> Self {
        self.angular_momentum_damping = k;
        self
    }
    pub fn posture_gains(mut self, kp: f64, kd: f64) -> Self {
        self.posture_kp = kp;
        self.posture_kd = kd;
        self
    }
    pub fn max_iter(mut self, n: u32) -> Self {
        self.max_iter = n;
        self
    }
    pub fn tolerance(mut self, t: f64) -> Self {
        self.tolerance = t;
        self
    }
    pub fn solver(mut self, s: WbcSolver) -> Self {
        self.solver = s;
        self
    }

    /// Every number finite; μ, tolerance, limit scale > 0; weights, gains,
    /// min normal force ≥ 0; max_iter ≥ 1.
    pub fn validate(&self) -> Result<(), WbcError> {
        let w = &self.weights;
        let nonneg = [
            ("min_normal_force", self.min_normal_force),
            ("weights.com", w.com),
            ("weights.swing", w.swing),
            ("weights.cop", w.cop),
            ("weights.posture", w.posture),
            ("weights.base_orientation", w.base_orientation),
            ("weights.angular_momentum", w.angular_momentum),
            ("weights.qdd_reg", w.qdd_reg),
            ("weights.tau_reg", w.tau_reg),
            ("weights.force_reg", w.force_reg),
            ("com_kp", self.com_kp),
            ("com_kd", self.com_kd),
            ("swing_kp", self.swing_kp),
            ("swing_kd", self.swing_kd),
            ("posture_kp", self.posture_kp),
            ("posture_kd", self.posture_kd),
            ("contact_damping", self.contact_damping),
            ("angular_momentum_damping", self.angular_momentum_damping),
        ];
        for (name, value) in nonneg {
            if !(value.is_finite() && value >= 0.0) {
                return Err(WbcError::BadSetting {
                    name,
                    value,
                    reason: "must be finite and >= 0",
                });
            }
        }
        for (name, value) in [
            ("friction", self.friction),
            ("tolerance", self.tolerance),
            ("torque_limit_scale", self.torque_limit_scale),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(WbcError::BadSetting {
                    name,
                    value,
                    reason: "must be finite and > 0",
                });
            }
        }
        if self.max_iter == 0 {
            return Err(WbcError::BadSetting {
                name: "max_iter",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        for f in &self.feet {
            if f.corners.iter().any(|c| !c.iter().all(|x| x.is_finite())) {
                return Err(WbcError::BadSetting {
                    name: "feet.corners",
                    value: f64::NAN,
                    reason: "must be finite",
                });
            }
        }
        Ok(())
    }
}

/// A foot placement target (for a swing foot), LOCAL_WORLD_ALIGNED velocity and
/// acceleration feed-forward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootReference {
    pub placement: Se3,
    pub velocity: Motion,
    pub acceleration: Motion,
}

/// The per-tick reference: contact set, COM command from the MPC, swing-foot
/// targets, optional COP references (world x, y) and the posture q*.
#[derive(Debug, Clone, PartialEq)]
pub struct WbcReference {
    pub contacts: ContactSet,
    /// Desired COM acceleration (the MPC command), world.
    pub com_acc: Vector3<f64>,
    /// COM position and velocity references for the PD feedback.
    pub com_pos: Vector3<f64>,
    pub com_vel: Vector3<f64>,
    /// Left, right foot targets (used when the foot is not in the contact set).
    pub feet: [FootReference; 2],
    /// COP references per foot, world x and y (used when the foot is in contact).
    pub cop: [Option<Vector2<f64>>; 2],
    /// Posture reference q* (nq; only the one-dof joints are used).
    pub posture: DVector<f64>,
    /// Minimum normal force per corner of each foot in contact, N, on top of
    /// [`WbcConfig::min_normal_force`] (the larger applies). Used only with
    /// [`WbcConfig::per_foot_min_normal_force`].
    pub min_normal_force: [f64; 2],
}

impl WbcReference {
    /// Hold the current state: COM at its current position and velocity, zero COM
    /// acceleration, feet at their current placements, posture q* = q, both feet
    /// in contact. Allocates (construction only).
    pub fn hold(
        controller: &WholeBodyController,
        data: &mut Data,
        q: &DVector<f64>,
        v: &DVector<f64>,
    ) -> Result<Self, WbcError> {
        let model = &controller.model;
        let jc = poise_rbd::jacobian_center_of_mass(model, data, q)?;
        let com_vel = Vector3::from_iterator((jc * v).iter().copied());
        let com_pos = data.com;
        poise_rbd::frame_placements(model, data);
        let feet = controller.foot_frames.map(|f| FootReference {
            placement: data.o_m_f[f],
            velocity: Motion::zeros(),
            acceleration: Motion::zeros(),
        });
        Ok(WbcReference {
            contacts: ContactSet::Both,
            com_acc: Vector3::zeros(),
            com_pos,
            com_vel,
            feet,
            cop: [None, None],
            posture: q.clone(),
            min_normal_force: [0.0; 2],
        })
    }
}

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

/// One contact set's QP: the backend, the dense problem it is filled from, and
/// the elimination of q̈ (`q̈ = G_q x + g₀`).
struct ContactQp {
    set: ContactSet,
    /// Stance feet (0 left, 1 right) in variable order.
    stance: Vec<usize>,
    n: usize,
    problem: SocpProblem,
    backend: Box<dyn SocpBackend>,
    /// Generalized force map `[Sᵀ, J_cᵀ]` (nv × n).
    bmat: DMatrix<f64>,
    /// `M⁻¹ bmat` (nv × n).
    gq: DMatrix<f64>,
    /// `D^{1/2} G_q` for the diagonal q̈ terms (nv × n).
    dgq: DMatrix<f64>,
    /// Task rows in x: COM (3 × n) and swing foot (6 × n).
    com_rows: DMatrix<f64>,
    swing_rows: DMatrix<f64>,
    /// Whether G has the unilateral rows (only for a positive minimum normal
    /// force: with f_min = 0 they are implied by the cones, and a redundant row at
    /// the apex of a cone makes the duals non-unique and stalls the IPM).
    unilateral: bool,
    /// First row of the unilateral and SOC blocks in G.
    row_fn: usize,
    row_soc: usize,
    last: crate::socp::SocpInfo,
}

/// The whole-body inverse-dynamics controller (DESIGN §7, paper eqs 22–25).
pub struct WholeBodyController {
    model: Model,
    config: WbcConfig,
    foot_frames: [usize; 2],
    /// Velocity indices of the actuated dofs.
    actuated: Vec<usize>,
    tau_max: DVector<f64>,
    qps: Vec<ContactQp>,
    active: usize,
    // Per-tick scratch.
    j_foot: [DMatrix<f64>; 2],
    j_point: DMatrix<f64>,
    drift_foot: [Motion; 2],
    /// Spatial velocity J v of each foot (LOCAL_WORLD_ALIGNED).
    vel_foot: [Motion; 2],
    com_des: Vector3<f64>,
    com_drift: Vector3<f64>,
    /// Desired centroidal angular momentum rate −K k, world.
    kdot_des: Vector3<f64>,
    swing_des: [Motion; 2],
    posture_des: DVector<f64>,
    cop_ref: [Option<Vector2<f64>>; 2],
    /// Corner positions (world) and sole axes per foot.
    corner_world: [[Vector3<f64>; 4]; 2],
    sole_axes: [[Vector3<f64>; 3]; 2],
    last_forces: [[Vector3<f64>; 4]; 2],
    tau_full: DVector<f64>,
    /// Sparse LᵀDL factor of M on the dof tree, `g₀ = −M⁻¹ h`, and nv scratch.
    l_mass: DMatrix<f64>,
    dof_parent: Vec<usize>,
    /// Weight of each dof's PD target in the diagonal q̈ cost: `weights.posture` on
    /// one-dof joints, `weights.base_orientation` on the free-flyer's angular dofs,
    /// 0 elsewhere; and √d of that cost.
    dof_weight: Vec<f64>,
    sqrt_d: DVector<f64>,
    g0: DVector<f64>,
    tmp_v: DVector<f64>,
    out: WbcOutput,
}

const NC: usize = 4;
/// Bound of an inactive unilateral row, N: −n·f ≤ this never binds.
const UNILATERAL_SLACK: f64 = 1e4;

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
            dof_weight: dof_weights(&model, &config.weights),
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

    /// Stage 2: the backend's solve on the active contact set. Allocation-free
    /// with [`WbcSolver::Ipm`]; **allocates** with [`WbcSolver::Clarabel`]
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

/// The PD-target weight of every dof (see `WholeBodyController::dof_weight`).
fn dof_weights(model: &Model, w: &WbcWeights) -> Vec<f64> {
    let mut weight = vec![0.0; model.nv];
    for j in model.joints.iter().skip(1) {
        if j.nq() == 1 && j.nv() == 1 {
            weight[j.idx_v] = w.posture;
        } else if j.kind == JointKind::FreeFlyer {
            weight[j.idx_v + 3..j.idx_v + 6].fill(w.base_orientation);
        }
    }
    weight
}

/// Row r of `m` times `x`, without a temporary (`row.dot(&x.transpose())`
/// allocates the transpose).
fn row_dot(m: &DMatrix<f64>, r: usize, x: &DVector<f64>) -> f64 {
    (0..m.ncols()).map(|c| m[(r, c)] * x[c]).sum()
}

fn check_reference(model: &Model, r: &WbcReference) -> Result<(), WbcError> {
    poise_rbd::check_vec("reference.posture", model.nq, &r.posture)?;
    let vecs_finite = r
        .com_acc
        .iter()
        .chain(r.com_pos.iter())
        .chain(r.com_vel.iter())
        .all(|x| x.is_finite());
    let feet_finite = r.feet.iter().all(|f| {
        f.placement
            .rotation
            .iter()
            .chain(f.placement.translation.iter())
            .chain(f.velocity.iter())
            .chain(f.acceleration.iter())
            .all(|x| x.is_finite())
    });
    let cop_finite = r.cop.iter().flatten().all(|c| c.iter().all(|x| x.is_finite()));
    let fmin_ok = r.min_normal_force.iter().all(|f| f.is_finite() && *f >= 0.0);
    if vecs_finite && feet_finite && cop_finite && fmin_ok {
        Ok(())
    } else {
        Err(WbcError::NonFiniteReference)
    }
}

fn build_qp(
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
        last: crate::socp::SocpInfo {
            status: WbcStatus::NotSolved,
            iterations: 0,
            solve_time: 0.0,
        },
    })
}
