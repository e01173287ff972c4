//! The per-tick reference of the whole-body QP (the MPC's COM command, swing-foot
//! targets, COP references, posture) and its check (DESIGN §9: a non-finite
//! reference is a typed error, never a panic).

use nalgebra::{DVector, Vector2, Vector3};
use poise_rbd::spatial::{Motion, Se3};
use poise_rbd::{Data, Model};

use super::config::ContactSet;
use super::controller::WholeBodyController;
use crate::error::WbcError;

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
    /// [`crate::WbcConfig::min_normal_force`] (the larger applies). Used only with
    /// [`crate::WbcConfig::per_foot_min_normal_force`].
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

pub(super) fn check_reference(model: &Model, r: &WbcReference) -> Result<(), WbcError> {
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
