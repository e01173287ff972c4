//! The contact law of DESIGN §10 and the contact-point sets of the vendored robots.
//!
//! Per point, with penetration depth d along the terrain normal n:
//! - normal force `f_n = max(0, k d + c ḋ)` (compliant, never pulling);
//! - tangential force from a stiction spring-damper anchored where the point
//!   touched down, `f_t = −k_t e − c_t v_t` with e the tangential offset from the
//!   anchor, limited to `μ f_n`; when the limit is hit the anchor slides so that
//!   the spring alone gives the limit force. This is regularised Coulomb friction
//!   that really sticks: a resting point creeps only by the spring's elastic
//!   deflection, never by a velocity-proportional slip.

use nalgebra::Vector3;
use poise_rbd::Robot;

use super::error::PlantError;

poise_settings::settings! {
    /// Contact law constants (per point). No `Default`: they follow the robot's mass
    /// ([`ContactParams::for_mass`]). None is fixed at setup: a built plant takes new
    /// ones through [`super::MultibodyPlant::set_contact_params`].
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct ContactParams => PlantError, no_default {
        /// Normal stiffness k (N/m).
        pub stiffness: f64,
        /// Normal damping c (N s/m).
        pub damping: f64,
        /// Tangential (stiction) stiffness k_t (N/m).
        pub tangential_stiffness: f64,
        /// Tangential damping c_t (N s/m).
        pub tangential_damping: f64,
        /// Coulomb friction coefficient μ.
        pub mu: f64,
    }
}

impl ContactParams {
    /// Defaults from the robot's mass (DESIGN §10): `support_points` points carrying
    /// the weight `m g` sink `sinkage` (1 mm by default) statically, so
    /// `k = m g / (n sinkage)`; the damping makes the whole body's vertical bounce
    /// on those n springs critically damped, `c = 2 √(k m / n)`, i.e. a bounce at
    /// `ω = √(g / sinkage)` ≈ 99 rad/s for 1 mm, far below the 0.5 ms step's
    /// stability limit. The tangential spring-damper copies the normal one (k_t = k,
    /// c_t = c), so a sticking foot deflects about `sinkage · f_t / f_n`; μ = 0.8.
    /// Without gravity (`gravity` = 0) the standard 9.81 m/s² sizes the springs.
    pub fn for_mass(mass: f64, gravity: f64, support_points: usize, sinkage: f64) -> ContactParams {
        let n = support_points.max(1) as f64;
        let gravity = if gravity > 0.0 { gravity } else { 9.81 };
        let k = mass * gravity / (n * sinkage);
        let c = 2.0 * (k * mass / n).sqrt();
        ContactParams {
            stiffness: k,
            damping: c,
            tangential_stiffness: k,
            tangential_damping: c,
            mu: 0.8,
        }
    }

    /// Stiffnesses finite and positive, dampers and μ finite and ≥ 0.
    pub fn validate(&self) -> Result<(), PlantError> {
        let check = |name, value: f64, positive: bool| {
            if !value.is_finite() || value < 0.0 || (positive && value == 0.0) {
                Err(PlantError::BadSetting {
                    name,
                    value,
                    reason: if positive {
                        "must be finite and positive"
                    } else {
                        "must be finite and non-negative"
                    },
                })
            } else {
                Ok(())
            }
        };
        check("stiffness", self.stiffness, true)?;
        check("damping", self.damping, false)?;
        check("tangential_stiffness", self.tangential_stiffness, true)?;
        check("tangential_damping", self.tangential_damping, false)?;
        check("mu", self.mu, false)
    }
}

/// A foot: a link and its contact points in that link's frame (m). Its COP is
/// reported; contact on any other link raises the non-foot flag.
#[derive(Debug, Clone, PartialEq)]
pub struct FootPoints {
    pub link: String,
    pub points: Vec<Vector3<f64>>,
}

/// Where the robot can touch the ground.
///
/// `feet` produce forces and COPs. `others` are extra force-producing points on
/// other links (e.g. knees or hands, to let a fall land on them); contact at any of
/// them raises the non-foot flag. Independently of these points, every link origin
/// that is not a foot is checked against the terrain each step and raises the flag
/// when it is below the surface, so a fall is detected even without extra points.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactGeometry {
    pub feet: Vec<FootPoints>,
    pub others: Vec<(String, Vector3<f64>)>,
}

impl ContactGeometry {
    /// A vendored robot's feet ([`Robot::feet`]: G1's and simple_humanoid's four sole
    /// corners, Solo12's foot-ball centres), with no extra points.
    pub fn of(robot: Robot) -> ContactGeometry {
        ContactGeometry {
            feet: robot
                .feet()
                .into_iter()
                .map(|f| FootPoints {
                    link: f.link.to_string(),
                    points: f.points,
                })
                .collect(),
            others: vec![],
        }
    }

    /// Total number of force-producing points.
    pub fn len(&self) -> usize {
        self.feet.iter().map(|f| f.points.len()).sum::<usize>() + self.others.len()
    }

    /// No point at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of foot points (the `n` of [`ContactParams::for_mass`]).
    pub fn foot_points(&self) -> usize {
        self.feet.iter().map(|f| f.points.len()).sum()
    }
}

/// One point's contact state and force after a step (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactForce {
    /// Point position (m).
    pub position: Vector3<f64>,
    /// Point velocity (m/s).
    pub velocity: Vector3<f64>,
    /// Force the ground applies to the robot (N).
    pub force: Vector3<f64>,
    /// Normal force component f_n ≥ 0 (N).
    pub normal_force: f64,
    /// Penetration depth along the normal, positive below the surface (m).
    pub depth: f64,
    /// Terrain normal at the point.
    pub normal: Vector3<f64>,
    /// Below the surface.
    pub in_contact: bool,
    /// The friction limit was hit this step (the anchor slid).
    pub sliding: bool,
    /// Foot index, `None` for a non-foot point.
    pub foot: Option<usize>,
}

impl ContactForce {
    pub(crate) fn idle(foot: Option<usize>) -> ContactForce {
        ContactForce {
            position: Vector3::zeros(),
            velocity: Vector3::zeros(),
            force: Vector3::zeros(),
            normal_force: 0.0,
            depth: 0.0,
            normal: Vector3::z(),
            in_contact: false,
            sliding: false,
            foot,
        }
    }
}

/// The contact law for one point at `x` moving at `xd`, with the terrain's depth
/// and normal there; `anchor` is the stiction anchor (world), `None` when the
/// point was not touching. Returns (force, f_n, sliding) and updates the anchor.
#[inline]
pub(crate) fn contact_force(
    p: &ContactParams,
    x: &Vector3<f64>,
    xd: &Vector3<f64>,
    depth: f64,
    n: &Vector3<f64>,
    anchor: &mut Option<Vector3<f64>>,
) -> (Vector3<f64>, f64, bool) {
    if depth <= 0.0 {
        *anchor = None;
        return (Vector3::zeros(), 0.0, false);
    }
    let on_surface = x + n * depth;
    let a = anchor.get_or_insert(on_surface);
    let f_n = (p.stiffness * depth - p.damping * n.dot(xd)).max(0.0);
    let off = x - *a;
    let e = off - n * n.dot(&off);
    let vt = xd - n * n.dot(xd);
    let mut f_t = -e * p.tangential_stiffness - vt * p.tangential_damping;
    let limit = p.mu * f_n;
    let mag = f_t.norm();
    let sliding = mag > limit;
    if sliding {
        f_t = if mag > 0.0 {
            f_t * (limit / mag)
        } else {
            Vector3::zeros()
        };
        // Slide the anchor so the spring alone gives the limit force.
        *a = on_surface + f_t / p.tangential_stiffness;
    }
    (n * f_n + f_t, f_n, sliding)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn law_is_compliant_sticks_and_slides() {
        let p = ContactParams {
            stiffness: 1e4,
            damping: 100.0,
            tangential_stiffness: 1e4,
            tangential_damping: 0.0,
            mu: 0.5,
        };
        let n = Vector3::z();
        let mut anchor = None;
        // Touch-down at rest, 1 mm deep: f = k d, the anchor at the touch point.
        let (f, fnorm, slide) = contact_force(
            &p,
            &Vector3::new(0.0, 0.0, -1e-3),
            &Vector3::zeros(),
            1e-3,
            &n,
            &mut anchor,
        );
        assert!((fnorm - 10.0).abs() < 1e-12 && (f - n * 10.0).norm() < 1e-12 && !slide);
        // 0.2 mm tangential offset: spring force 2 N < μ f_n = 5 N, sticks.
        let x = Vector3::new(2e-4, 0.0, -1e-3);
        let (f, _, slide) = contact_force(&p, &x, &Vector3::zeros(), 1e-3, &n, &mut anchor);
        assert!((f.x + 2.0).abs() < 1e-12 && !slide);
        // 1 mm offset: 10 N > 5 N, slides at exactly μ f_n; the anchor follows.
        let x = Vector3::new(1e-3, 0.0, -1e-3);
        let (f, _, slide) = contact_force(&p, &x, &Vector3::zeros(), 1e-3, &n, &mut anchor);
        assert!(slide && (f.x + 5.0).abs() < 1e-12);
        assert!((anchor.unwrap().x - (1e-3 - 5.0 / 1e4)).abs() < 1e-15);
        // Moving up fast: the damper would pull; the normal force clamps at zero.
        let (f, fnorm, _) = contact_force(&p, &x, &Vector3::new(0.0, 0.0, 1.0), 1e-3, &n, &mut anchor);
        assert_eq!((fnorm, f), (0.0, Vector3::zeros()));
        // Leaving the ground forgets the anchor.
        contact_force(&p, &x, &Vector3::zeros(), -1e-3, &n, &mut anchor);
        assert!(anchor.is_none());
    }
}
