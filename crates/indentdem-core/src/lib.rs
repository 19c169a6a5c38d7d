//! # indentdem-core
//!
//! A discrete element method (DEM) engine for cohesive spheres, written for the
//! virtual ball-indentation tester of the paper by Pasha, Hare, Hassanpour and
//! Ghadiri (2015), "Numerical analysis of strain rate sensitivity in ball
//! indentation on cohesive powder beds".
//!
//! Pure Rust: this crate never imports PyO3. Units are SI everywhere
//! (m, kg, s, N, Pa). The physics is documented in `docs/theory/` of the
//! repository and in each module; the step order is in [`world::World::step`].
//!
//! Modules:
//! - [`contact`]: the contact law (Pasha 2014 normal force, dashpot,
//!   tangential spring, rolling torque) as small pure functions;
//! - [`materials`]: interaction parameters, resolved once per pair of materials;
//! - [`particles`]: the structure-of-arrays particle store;
//! - [`walls`]: analytic walls (plane, inner cylinder, sphere) and their loads;
//! - [`neighbor`]: cell grid and the half pair list with per-contact history (its
//!   blocks go to the threads in the same runs every pass, `parallel`);
//! - [`world`]: the state of one simulation and its time step (its last pass over the
//!   particles, eight at a time, is in `finish`);
//! - [`stop`]: stop conditions tested every step, and the piston servo's update;
//! - [`tile`]: copies of a world side by side, for scaling measurements;
//! - [`checkpoint`]: versioned snapshots and the state digest;
//! - [`generate`]: seeded non-overlapping placement of particles;
//! - [`reference`]: a slow O(N²) force oracle for tests.

pub mod checkpoint;
pub mod contact;
pub mod counters;
pub mod error;
mod finish;
pub mod generate;
pub mod integrate;
pub mod materials;
pub mod math;
pub mod neighbor;
mod parallel;
pub mod particles;
pub mod probe;
pub mod reference;
pub mod stop;
pub mod tile;
pub mod timestep;
pub mod walls;
pub mod world;

pub use error::{Error, Result};
pub use math::{Real, Vec3};
