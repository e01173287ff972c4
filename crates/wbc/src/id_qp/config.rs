//! Settings of the whole-body QP (DESIGN §7): the feet and their sole corners,
//! the contact sets, the task weights of eq. 22, the PD gains and the backend.

use nalgebra::Vector3;

use crate::error::WbcError;

/// Which feet are in rigid contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactSet {
    Both,
    Left,
    Right,
}

impl ContactSet {
    pub(super) const ALL: [ContactSet; 3] = [ContactSet::Both, ContactSet::Left, ContactSet::Right];
    pub(super) fn index(self) -> usize {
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
