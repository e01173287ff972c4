//! Spatial algebra in Pinocchio's conventions (Featherstone, "Rigid Body Dynamics
//! Algorithms", ch. 2): motions and forces are 6-vectors with the LINEAR part
//! first, `[v; w]` and `[f; n]`, so fixtures compare one to one (DESIGN §7).
//! An [`Se3`] `aMb` maps coordinates in frame b to frame a.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// Spatial motion `[linear; angular]`.
pub type Motion = Vector6<f64>;
/// Spatial force `[force; torque]`.
pub type Force = Vector6<f64>;

#[inline]
pub fn lin(m: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(m[0], m[1], m[2])
}
#[inline]
pub fn ang(m: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(m[3], m[4], m[5])
}
#[inline]
pub fn join(l: &Vector3<f64>, a: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(l.x, l.y, l.z, a.x, a.y, a.z)
}

/// Skew matrix: `skew(a) * b == a × b`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Motion cross product `m1 × m2` (Pinocchio `Motion::cross`).
#[inline]
pub fn cross_motion(m1: &Motion, m2: &Motion) -> Motion {
    let (v, w) = (lin(m1), ang(m1));
    let (v2, w2) = (lin(m2), ang(m2));
    join(&(w.cross(&v2) + v.cross(&w2)), &w.cross(&w2))
}

/// Dual cross product `m ×* f` (Pinocchio `Motion::cross(Force)`).
#[inline]
pub fn cross_force(m: &Motion, f: &Force) -> Force {
    let (v, w) = (lin(m), ang(m));
    let (fl, n) = (lin(f), ang(f));
    join(&w.cross(&fl), &(w.cross(&n) + v.cross(&fl)))
}

/// Rigid transform `(R, p)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Se3 {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se3 {
    pub fn identity() -> Self {
        Se3 {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }
    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Se3 { rotation, translation }
    }
    /// `self * other`.
    #[inline]
    pub fn compose(&self, o: &Se3) -> Se3 {
        Se3 {
            rotation: self.rotation * o.rotation,
            translation: self.translation + self.rotation * o.translation,
        }
    }
    pub fn inverse(&self) -> Se3 {
        let rt = self.rotation.transpose();
        Se3 {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }
    #[inline]
    pub fn act_point(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * x + self.translation
    }
    /// Motion in b to motion in a.
    #[inline]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let w = self.rotation * ang(m);
        join(&(self.rotation * lin(m) + self.translation.cross(&w)), &w)
    }
    /// Motion in a to motion in b.
    #[inline]
    pub fn act_inv_motion(&self, m: &Motion) -> Motion {
        let (v, w) = (lin(m), ang(m));
        let rt = self.rotation.transpose();
        join(&(rt * (v - self.translation.cross(&w))), &(rt * w))
    }
    /// Force in b to force in a.
    #[inline]
    pub fn act_force(&self, f: &Force) -> Force {
        let fl = self.rotation * lin(f);
        join(&fl, &(self.rotation * ang(f) + self.translation.cross(&fl)))
    }
    /// The 6×6 force transform `X*` (force in b to a); `X*^T` maps motions a to b.
    pub fn force_matrix(&self) -> Matrix6<f64> {
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rotation);
        x.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(skew(&self.translation) * self.rotation));
        x
    }
}

/// Rigid-body inertia: mass, centre of mass `lever` and rotational inertia at the COM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertia {
    pub mass: f64,
    pub lever: Vector3<f64>,
    pub inertia: Matrix3<f64>,
}

impl Inertia {
    pub fn zero() -> Self {
        Inertia {
            mass: 0.0,
            lever: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }
    /// Expressed in frame a when `self` is in b and `m = aMb`.
    pub fn transformed(&self, m: &Se3) -> Inertia {
        Inertia {
            mass: self.mass,
            lever: m.act_point(&self.lever),
            inertia: m.rotation * self.inertia * m.rotation.transpose(),
        }
    }
    /// Sum of two inertias in the same frame (fixed-joint merging), parallel-axis rule.
    pub fn add(&self, o: &Inertia) -> Inertia {
        let mass = self.mass + o.mass;
        if mass <= 0.0 {
            return Inertia {
                mass: 0.0,
                lever: Vector3::zeros(),
                inertia: self.inertia + o.inertia,
            };
        }
        let lever = (self.lever * self.mass + o.lever * o.mass) / mass;
        let shift = |i: &Inertia| {
            let s = skew(&(i.lever - lever));
            i.inertia - i.mass * s * s
        };
        Inertia {
            mass,
            lever,
            inertia: shift(self) + shift(o),
        }
    }
    /// `I * m`: the momentum of a body moving with spatial velocity m.
    #[inline]
    pub fn mul_motion(&self, m: &Motion) -> Force {
        let (v, w) = (lin(m), ang(m));
        let h = self.mass * (v - self.lever.cross(&w));
        join(&h, &(self.inertia * w + self.lever.cross(&h)))
    }
    /// The 6×6 spatial inertia matrix (linear rows first).
    pub fn matrix(&self) -> Matrix6<f64> {
        let s = skew(&self.lever);
        let mut y = Matrix6::zeros();
        y.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * self.mass));
        y.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-self.mass * s));
        y.fixed_view_mut::<3, 3>(3, 0).copy_from(&(self.mass * s));
        y.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(self.inertia - self.mass * s * s));
        y
    }
}
