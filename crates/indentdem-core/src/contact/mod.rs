//! The contact law: small pure functions of (parameters, kinematics, history).
//!
//! - [`pasha2014`]: elasto-plastic adhesive normal force (Pasha et al. 2014;
//!   paper Fig 1, Eqs 4–6) with its creation and deletion rules;
//! - [`damping`]: viscous dashpot set from the restitution coefficient;
//! - [`tangential`]: linear spring with history and the sliding limit (paper Eq 7);
//! - [`rolling`]: constant directional rolling torque;
//! - [`kinematics`]: the one place that computes normal, overlap and relative
//!   velocities of a contact;
//! - [`model`]: the composition of the four laws for one contact;
//! - [`batch`] (with [`lanes`]): the same composition for eight particle pairs at once,
//!   branch-free, for the vector units.

pub mod batch;
pub mod damping;
pub mod kinematics;
pub mod lanes;
pub mod model;
pub mod pasha2014;
pub mod rolling;
pub mod tangential;

pub use model::{evaluate, evaluate_with, ContactHistory, ContactOutput, PairConst};
pub use pasha2014::PashaNormal;
