//! Laparoscopic instruments: trocar kinematics, tip shapes, and their
//! contact with tissue.
//!
//! An instrument enters the body through a trocar port, which acts as a
//! fulcrum: its pose is *pivot + direction + insertion depth + roll (+ jaw
//! angle)*, so a handle moved one way moves the tip the other way
//! ([`TrocarPose::from_handle`]). Tip shapes are parry3d colliders; tissue
//! contact is a penalty force field resolved *inside* the implicit solve
//! (never by moving nodes after the fact): every tissue surface point — a
//! capsule node or a point inside a capsule triangle ([`SurfacePoint`]) —
//! found inside a tip shape by parry's point query is pulled back to the
//! shape's surface by a stiff spring, energy `k/2 |x − proj(x)|²`. Its
//! gradient is exact (`k (x − proj)`, the projection moves orthogonally to
//! first order on a convex shape) and its Hessian is the Gauss–Newton
//! `k n nᵀ`, spread over a triangle's nodes by the barycentric weights.

mod contact;
mod friction;
mod grasp;
mod role;
mod surface_point;
mod tip;
mod trocar;

#[cfg(test)]
mod tests;

pub(crate) use contact::{penalty_accumulate, penalty_energy};
pub use contact::{Contact, Reaction};
pub use friction::{Friction, Stick, TISSUE_FRICTION};
pub use grasp::{Grasp, GraspState, Grasper, Held};
pub use role::{InstrumentRole, PerInstrument, INSTRUMENTS};
pub(crate) use surface_point::dv;
pub use surface_point::{edge_points, node_points, surface_points, SurfacePoint, TRIANGLE_POINTS};
pub use tip::{instrument_set, Instrument, InstrumentSet, TipShape};
pub use trocar::TrocarPose;
