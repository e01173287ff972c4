//! # poise-wbc (placeholder)
//!
//! Will hold the URDF → multibody `Model`, the rigid-body algorithms over a
//! `Model`/`Data` split (RNEA, CRBA, ABA, Jacobians, COM) and the whole-body
//! inverse-dynamics QP of DESIGN §7. Nothing is implemented yet, and nothing here
//! pretends to be: the crate exists so the workspace layout of DESIGN §1 is fixed.
