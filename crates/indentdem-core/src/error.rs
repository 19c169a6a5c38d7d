//! Errors as values. Library code never panics on user input: every invalid
//! parameter, bad state or numerical blow-up becomes an [`Error`] that names
//! what is wrong, where, and what is allowed.

use crate::math::Vec3;

/// Everything that can go wrong in the core.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A parameter is outside its allowed range.
    #[error("invalid {name} = {value}: {allowed}")]
    InvalidParameter {
        /// Name of the parameter, e.g. `interaction[0,0].k_p`.
        name: String,
        /// The rejected value, as given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// Two particles overlap when the simulation is built.
    #[error(
        "particles {tag_a} and {tag_b} overlap at build time by {overlap:.4e} m \
         (radii sum {radius_sum:.6e} m, centre distance {distance:.6e} m); \
         initial positions must not overlap"
    )]
    OverlapAtStart {
        /// Id of the first particle.
        tag_a: u32,
        /// Id of the second particle.
        tag_b: u32,
        /// Overlap [m].
        overlap: f64,
        /// Sum of the radii [m].
        radius_sum: f64,
        /// Distance of the centres [m].
        distance: f64,
    },
    /// A particle penetrates a wall when the wall is added or enabled.
    #[error(
        "particle {tag} penetrates wall '{wall}' by {overlap:.4e} m when the wall is added or \
         enabled; place walls clear of the particles"
    )]
    ParticleInsideWall {
        /// Id of the particle.
        tag: u32,
        /// Name of the wall.
        wall: String,
        /// Overlap [m].
        overlap: f64,
    },
    /// The state became unphysical during a run.
    #[error("instability at step {step}: particle {tag} {what}; likely cause: {cause}")]
    Instability {
        /// Step at which it was detected.
        step: u64,
        /// Id of the offending particle.
        tag: u32,
        /// What was found (non-finite velocity, left the domain at …).
        what: String,
        /// The likely cause and remedy.
        cause: String,
    },
    /// The contact forces of the last step are unknown: a step that was to be followed by
    /// another in the same run does not record them, and this one ended the run by an error;
    /// or the world was loaded from a checkpoint written before they were saved.
    #[error(
        "the contact forces of step {step} are unknown: that step ended its run with an error before \
         they were recorded, or the world was loaded from a checkpoint of an older version that lacks \
         them; contact forces and the bin stress are available again after the next successful step"
    )]
    ForcesNotRecorded {
        /// The step whose forces are missing.
        step: u64,
    },
    /// A reference to a wall that does not exist.
    #[error("no wall with id {0}")]
    NoSuchWall(usize),
    /// A checkpoint could not be written or read.
    #[error("checkpoint {path}: {reason}")]
    Checkpoint {
        /// File path.
        path: String,
        /// What went wrong.
        reason: String,
    },
}

/// Result with the core [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(name: impl Into<String>, value: impl ToString, allowed: impl Into<String>) -> Self {
        Error::InvalidParameter { name: name.into(), value: value.to_string(), allowed: allowed.into() }
    }
}

fn with_unit(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// Check that `value` is finite and strictly positive.
pub fn require_positive(name: &str, value: f64, unit: &str) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(name, value, format!("must be a finite number > 0{}", with_unit(unit))))
    }
}

/// Check that `value` is finite and not negative.
pub fn require_non_negative(name: &str, value: f64, unit: &str) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(name, value, format!("must be a finite number >= 0{}", with_unit(unit))))
    }
}

/// Check that `value` is finite.
pub fn require_finite(name: &str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(name, value, "must be a finite number"))
    }
}

/// Check that all components of a vector are finite.
pub fn require_finite_vec(name: &str, v: Vec3) -> Result<()> {
    if crate::math::is_finite(v) {
        Ok(())
    } else {
        Err(Error::invalid(name, format!("{v:?}"), "all components must be finite"))
    }
}
