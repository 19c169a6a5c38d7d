//! Stop conditions evaluated every step ([`World::run_until`]), and the wall drives.
//!
//! A protocol stage ends at an event (the bed is at rest, the piston has unloaded, the
//! indenter touches the bed or reaches a depth). Testing the event after every step, in
//! the engine, makes a stage end exactly there, whatever the chunks in which a caller
//! advances the run; all state the events depend on lives in the [`World`] and is
//! checkpointed.

use crate::error::{require_finite, require_positive, Error, Result};
use crate::math::Vec3;
use crate::walls::{PistonServo, ServoPhase, WallShape};
use crate::world::{WallId, World};

/// An event that ends [`World::run_until`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StopCondition {
    /// Kinetic energy per particle (translation + rotation) below `ke_per_particle` [J]
    /// and the largest particle speed below `max_speed` [m/s].
    AtRest {
        /// Threshold of the mean kinetic energy per particle [J].
        ke_per_particle: f64,
        /// Threshold of the largest speed [m/s].
        max_speed: f64,
    },
    /// The servo of this wall has finished ([`ServoPhase::Done`]).
    ServoDone(WallId),
    /// This wall has at least one contact record (its first touch).
    WallTouched(WallId),
    /// The z of this wall's reference point is at or below `z` [m].
    WallAtOrBelow {
        /// The wall.
        wall: WallId,
        /// Height [m].
        z: f64,
    },
}

/// How [`World::run_until`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunOutcome {
    /// Steps taken in this call.
    pub steps: u64,
    /// Index (in the slice passed) of the first condition met, or `None` when the step
    /// budget ran out first.
    pub stopped_by: Option<usize>,
}

impl StopCondition {
    /// Whether the condition reads the particles (the others read the walls only).
    pub fn reads_particles(&self) -> bool {
        matches!(self, StopCondition::AtRest { .. })
    }

    /// Whether [`StopCondition::AtRest`] holds for `n` particles whose largest speed is
    /// `max_speed_seen` [m/s] and whose kinetic energy is `kinetic_energy` [J] (as
    /// [`crate::particles::Particles::kinetic_energy`] sums it); false for the others.
    pub fn at_rest_given(&self, max_speed_seen: f64, kinetic_energy: f64, n: usize) -> bool {
        match *self {
            StopCondition::AtRest { ke_per_particle, max_speed } => {
                max_speed_seen < max_speed && kinetic_energy / (n.max(1) as f64) < ke_per_particle
            }
            _ => false,
        }
    }
}

impl World {
    /// Check that a condition refers to existing walls and has sensible thresholds.
    pub fn validate_stop(&self, c: &StopCondition) -> Result<()> {
        match *c {
            StopCondition::AtRest { ke_per_particle, max_speed } => {
                require_positive("at_rest.ke_per_particle", ke_per_particle, "J")?;
                require_positive("at_rest.max_speed", max_speed, "m/s")
            }
            StopCondition::ServoDone(w) => {
                if self.wall(w)?.servo.is_none() {
                    return Err(Error::invalid("servo_done.wall", w, "must be a wall with a servo drive"));
                }
                Ok(())
            }
            StopCondition::WallTouched(w) => self.wall(w).map(|_| ()),
            StopCondition::WallAtOrBelow { wall, z } => {
                self.wall(wall)?;
                require_finite("wall_at_or_below.z", z)
            }
        }
    }

    /// Whether a condition holds in the current state.
    pub fn stop_met(&self, c: &StopCondition) -> bool {
        match *c {
            StopCondition::AtRest { max_speed, .. } => {
                // Speeds first: while the bed moves, the first fast particle settles it, and
                // the full sums are needed only when every particle is slow.
                let p = &self.particles;
                p.v.iter().all(|v| v.length() < max_speed)
                    && c.at_rest_given(p.max_speed(), p.kinetic_energy(), p.len())
            }
            StopCondition::ServoDone(w) => self.walls[w].servo.as_ref().is_some_and(|s| s.phase == ServoPhase::Done),
            StopCondition::WallTouched(w) => self.walls[w].enabled && self.walls[w].load.contacts > 0,
            StopCondition::WallAtOrBelow { wall, z } => self.walls[wall].shape.reference_point().z <= z,
        }
    }

    /// Step until one of `stops` holds (tested before every step, so a condition that
    /// already holds takes no step) or `max_steps` steps are taken.
    ///
    /// Every step but the last that `max_steps` allows does, in its last pass, the next
    /// step's first half kick and drift too, unless a condition on the walls holds after it
    /// (one pass over the particles less per step). The bits are those of single
    /// [`World::step`]s, and the world is always left at the end of a whole step. Such a
    /// step, if no condition on the particles is given, does not keep the contacts' forces
    /// for the probes either: they are the last step's whenever the run ends without an
    /// error (see [`crate::neighbor::PairList::forces_unknown`]).
    pub fn run_until(&mut self, max_steps: u64, stops: &[StopCondition]) -> Result<RunOutcome> {
        for c in stops {
            self.validate_stop(c)?;
        }
        self.on_own_pool(|w| {
            if let Some(k) = stops.iter().position(|c| w.stop_met(c)) {
                return Ok(RunOutcome { steps: 0, stopped_by: Some(k) });
            }
            let mut steps = 0;
            while steps < max_steps {
                let met = w.step_then(steps + 1 < max_steps, stops)?;
                steps += 1;
                if met.is_some() {
                    return Ok(RunOutcome { steps, stopped_by: met });
                }
            }
            Ok(RunOutcome { steps, stopped_by: None })
        })
    }

    /// Take `steps` steps (as [`World::run`], with the same bits) and add to `sum`, in step
    /// order, the force on `wall` after each [N]: `sum` / `steps` is its mean over them.
    /// A caller that goes on in chunks passes the same `sum` again, so the order of the
    /// additions is that of one call.
    pub fn run_adding_wall_force(&mut self, steps: u64, wall: WallId, sum: &mut Vec3) -> Result<()> {
        self.wall(wall)?;
        self.on_own_pool(|w| {
            for k in 0..steps {
                w.step_then(k + 1 < steps, &[])?;
                *sum += w.walls[wall].load.force;
            }
            Ok(())
        })
    }

    /// `go` on the world's own thread pool (the global one when it has none); every run of
    /// steps goes through here, and ends at the end of a whole step.
    fn on_own_pool<R: Send>(&mut self, go: impl FnOnce(&mut World) -> R + Send) -> R {
        let out = match self.pool.clone() {
            Some(pool) => pool.install(|| go(self)),
            None => go(self),
        };
        debug_assert!(self.ahead_is_idle(), "a run ended between the two halves of a step");
        out
    }

    /// Drive a plane wall with a [`PistonServo`] (it sets the wall's velocity from now on).
    pub fn set_wall_servo(&mut self, id: WallId, servo: PistonServo) -> Result<()> {
        let w = self.wall(id)?;
        let WallShape::Plane { normal, .. } = w.shape else {
            return Err(Error::invalid(
                format!("servo of wall '{}'", w.name),
                "a non-plane wall",
                "a servo drives plane walls only",
            ));
        };
        let v = normal * servo.normal_speed();
        let w = &mut self.walls[id];
        w.velocity = v;
        w.servo = Some(servo);
        Ok(())
    }

    /// Remove a wall's servo (the wall keeps its last velocity).
    pub fn clear_wall_servo(&mut self, id: WallId) -> Result<Option<PistonServo>> {
        self.wall(id)?;
        Ok(self.walls[id].servo.take())
    }

    /// End of a step: feed each servo its wall's compressive force and set the velocity of
    /// the next step.
    pub(crate) fn update_servos(&mut self) {
        let dt = self.cfg.dt;
        for w in &mut self.walls {
            let force = w.normal_force();
            let WallShape::Plane { normal, .. } = w.shape else { continue };
            if let Some(servo) = &mut w.servo {
                let moved = w.velocity.dot(normal) * dt;
                servo.update(force, moved);
                w.velocity = normal * servo.normal_speed();
            }
        }
    }
}
