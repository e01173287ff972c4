//! `Data`: every buffer the algorithms write, sized once by `Data::new(&model)`
//! (Pinocchio `multibody/data.hpp`; DESIGN §9: nothing allocates per call). One per
//! thread; the algorithms take `(&Model, &mut Data, ...)`.

use nalgebra::{DMatrix, DVector, Matrix6, Vector3};

use crate::spatial::{Force, Motion, Se3};
use crate::Model;

#[derive(Debug, Clone)]
pub struct Data {
    /// Joint placements in the parent joint frame, `liMi = placement * M_J(q)`.
    pub li_m_i: Vec<Se3>,
    /// Joint placements in the world.
    pub o_m_i: Vec<Se3>,
    /// Frame placements in the world (`update_frame_placements`).
    pub o_m_f: Vec<Se3>,
    /// Joint spatial velocities, local frame.
    pub v: Vec<Motion>,
    /// Joint spatial accelerations, local frame, without gravity.
    pub a: Vec<Motion>,
    /// Joint spatial accelerations including the gravity offset (RNEA, ABA).
    pub a_gf: Vec<Motion>,
    /// Joint forces (RNEA), local frame.
    pub f: Vec<Force>,
    /// RNEA output.
    pub tau: DVector<f64>,
    /// Nonlinear effects h(q, v) = C(q, v) v + g(q).
    pub nle: DVector<f64>,
    /// Generalised gravity g(q).
    pub g: DVector<f64>,
    /// Joint-space inertia matrix (CRBA), full symmetric.
    pub mass_matrix: DMatrix<f64>,
    /// ABA output.
    pub ddq: DVector<f64>,
    /// Joint Jacobians in the world (6 × nv), `compute_joint_jacobians`.
    pub jacobian: DMatrix<f64>,
    /// Centre of mass (world).
    pub com: Vector3<f64>,
    /// COM Jacobian (3 × nv).
    pub jacobian_com: DMatrix<f64>,
    /// Centroidal momentum matrix Ag (6 × nv): `Ag v` is the momentum about the COM, world axes.
    pub centroidal_map: DMatrix<f64>,
    // Work buffers.
    pub(crate) ycrb: Vec<Matrix6<f64>>,
    pub(crate) pa: Vec<Force>,
    pub(crate) c: Vec<Motion>,
    pub(crate) u_vec: Vec<Motion>,
    pub(crate) d_inv: Vec<f64>,
    pub(crate) u_scalar: Vec<Force>,
    pub(crate) subtree_mass: Vec<f64>,
    pub(crate) subtree_com: Vec<Vector3<f64>>,
}

impl Data {
    /// Allocate every buffer for `model`.
    pub fn new(model: &Model) -> Data {
        let nj = model.njoints();
        let nv = model.nv;
        Data {
            li_m_i: vec![Se3::identity(); nj],
            o_m_i: vec![Se3::identity(); nj],
            o_m_f: vec![Se3::identity(); model.frames.len()],
            v: vec![Motion::zeros(); nj],
            a: vec![Motion::zeros(); nj],
            a_gf: vec![Motion::zeros(); nj],
            f: vec![Force::zeros(); nj],
            tau: DVector::zeros(nv),
            nle: DVector::zeros(nv),
            g: DVector::zeros(nv),
            mass_matrix: DMatrix::zeros(nv, nv),
            ddq: DVector::zeros(nv),
            jacobian: DMatrix::zeros(6, nv),
            com: Vector3::zeros(),
            jacobian_com: DMatrix::zeros(3, nv),
            centroidal_map: DMatrix::zeros(6, nv),
            ycrb: vec![Matrix6::zeros(); nj],
            pa: vec![Force::zeros(); nj],
            c: vec![Motion::zeros(); nj],
            u_vec: vec![Motion::zeros(); nj],
            d_inv: vec![0.0; nj],
            u_scalar: vec![Force::zeros(); nj],
            subtree_mass: vec![0.0; nj],
            subtree_com: vec![Vector3::zeros(); nj],
        }
    }
}
