//! [`World`]: all state of one simulation, and its time step.
//!
//! # Step order ([`World::step`])
//! 1. first half kick and drift of the particles (`integrate::kick_drift`), with the
//!    instability guard (non-finite state, particle outside the domain box);
//! 2. walls advance by their velocity;
//! 3. neighbour-list rebuild if any particle moved more than half the skin since the
//!    last build, or a wall did, or walls changed (with spatial sorting of the slots);
//!    contact histories are carried over by particle id;
//! 4. particle–wall contact forces, one pass per wall over its candidates;
//! 5. wall loads, summed serially in candidate order; servo drives read them and set
//!    their walls' velocities for the next step (`stop` module); so the conditions on
//!    walls are known before the particles' forces;
//! 6. particle–particle contact forces: one pass over the pair list through the batched
//!    law (`neighbor::pair_kernel`), by blocks of particles in parallel; each block sums
//!    its own contacts in pair order and spills the rest to later blocks (steps 4–6 read
//!    and write disjoint data, so their order changes no bit); each contact's force is
//!    also kept for the probes, except in a step that is sure to be followed by another in
//!    the same run (see [`World::run_until`]);
//! 7. finish and second half kick, in one pass per block: add the spills of earlier
//!    blocks (block order, pair order), then the wall contacts (wall order), and kick,
//!    with the guard (non-finite or runaway velocities).
//!
//! Inside [`World::run`] and [`World::run_until`], step 7 also does the next step's step 1
//! whenever that step is sure to follow (see [`World::run_until`]), writing it into a
//! second set of position and velocity arrays that are then swapped in: one pass over
//! the particles less per step, with the same bits, and a step that ends the run (or
//! fails) still leaves exactly its own state. Such a step also skips keeping each
//! contact's force for the probes (step 6), unless a condition on the particles may end
//! the run after it; so after a normal end of a run the forces are the last step's, and
//! after a failure in such a step they are marked unknown (`PairList::forces_unknown`).
//! Such a step does steps 6 and 7 block by block, each block's step 7 right after its
//! pair pass, on one thread, and on several wherever the blocks that send a block spills
//! are of the same thread's run (`World::pairs_then_finish`): the same operations in the
//! same order.
//!
//! Every reduction has a fixed order, so results are bitwise identical for any number
//! of threads.

use crate::contact::batch::LawConsts;
use crate::contact::{self, kinematics, ContactHistory, PairConst};
use crate::counters::{Lap, StageCounters};
use crate::error::{require_finite_vec, require_positive, Error, Result};
use crate::finish::{self, FinishConsts, Finished, NextBlock, ParticleData, Velocities};
use crate::integrate::{self, Found, Problem};
use crate::materials::{MaterialTable, WallMaterial};
use crate::math::Vec3;
use crate::neighbor::pair_kernel::{self, PairInputs};
use crate::neighbor::pairs::Spills;
use crate::neighbor::{CellGrid, Pair, PairKernel, PairList};
use crate::particles::{ParticleInit, Particles};
use crate::stop::StopCondition;
use crate::timestep;
use crate::walls::{Wall, WallContact, WallLoad, WallShape};
use rand_chacha::rand_core::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Global settings of a simulation (SI units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldConfig {
    /// Lower corner of the domain box [m]; a particle leaving the box stops the run.
    pub domain_lo: Vec3,
    /// Upper corner of the domain box [m].
    pub domain_hi: Vec3,
    /// Gravitational acceleration [m/s²] (SPEC: 9.81 along −z).
    pub gravity: Vec3,
    /// Time step Δt [s].
    pub dt: f64,
    /// Neighbour-list skin [m]: pairs closer than r_i + r_j + skin are listed.
    pub skin: f64,
    /// Spatially sort the particles every this many rebuilds (0 = never).
    pub sort_every: u32,
}

impl WorldConfig {
    /// Check every field.
    pub fn validate(&self) -> Result<()> {
        require_finite_vec("domain_lo", self.domain_lo)?;
        require_finite_vec("domain_hi", self.domain_hi)?;
        if !self.domain_hi.cmpgt(self.domain_lo).all() {
            return Err(Error::invalid(
                "domain_hi",
                format!("{:?}", self.domain_hi),
                format!("must be above domain_lo = {:?} in x, y and z", self.domain_lo),
            ));
        }
        require_finite_vec("gravity", self.gravity)?;
        require_positive("dt", self.dt, "s")?;
        require_positive("skin", self.skin, "m")
    }
}

/// Identifier of a wall (its index in the world).
pub type WallId = usize;

/// All state of one simulation. Only persistent state is checkpointed; the grid, the
/// thread pool and the counters are scratch.
pub struct World {
    pub(crate) cfg: WorldConfig,
    pub(crate) particles: Particles,
    pub(crate) materials: MaterialTable,
    pub(crate) walls: Vec<Wall>,
    pub(crate) pairs: PairList,
    /// Positions at the last neighbour-list build [m].
    pub(crate) x_ref: Vec<Vec3>,
    pub(crate) time: f64,
    pub(crate) step: u64,
    pub(crate) rebuilds: u64,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) needs_rebuild: bool,
    /// Opaque state of the protocol driving this world (e.g. JSON), saved in every
    /// checkpoint, so that the protocol's progress and the world are saved together.
    pub user_state: String,
    /// Whether walls may be added through particles (a world built with
    /// `ParticleInit::allow_overlap`, e.g. an imported bed).
    allow_overlap: bool,
    grid: CellGrid,
    wall_index: WallIndex,
    pub(crate) pool: Option<Arc<rayon::ThreadPool>>,
    /// Which compilation of the pair pass runs (all give the same bits).
    kernel: PairKernel,
    /// The particle–particle law's constants by parameter index, for the pair pass.
    laws: Vec<LawConsts>,
    /// Scratch of step 7 when it runs ahead (see [`World::run_until`]).
    ahead: Ahead,
    /// Per-stage timers.
    pub counters: StageCounters,
}

/// What carries contact history across a rebuild: `(tag of i, tag of j, history seen from i)`.
pub(crate) type CarriedPair = (u32, u32, ContactHistory);

impl World {
    /// Build a world: validates everything, rejects overlapping particles, sorts and
    /// builds the neighbour list. `seed` seeds the world's random generator.
    pub fn new(cfg: WorldConfig, materials: MaterialTable, init: &ParticleInit, seed: u64) -> Result<Self> {
        cfg.validate()?;
        let particles = Particles::from_init(init, materials.len())?;
        for (s, &x) in particles.x.iter().enumerate() {
            if x.cmplt(cfg.domain_lo).any() || x.cmpgt(cfg.domain_hi).any() {
                return Err(Error::invalid(
                    format!("positions[{}]", particles.tag[s]),
                    format!("{x:?}"),
                    format!("must lie inside the domain box {:?} .. {:?}", cfg.domain_lo, cfg.domain_hi),
                ));
            }
        }
        let n = particles.len();
        let laws = law_table(&materials);
        let mut world = World {
            cfg,
            particles,
            materials,
            walls: Vec::new(),
            pairs: PairList::default(),
            x_ref: Vec::new(),
            time: 0.0,
            step: 0,
            rebuilds: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
            needs_rebuild: true,
            user_state: String::new(),
            allow_overlap: init.allow_overlap,
            grid: CellGrid::default(),
            wall_index: WallIndex::default(),
            pool: None,
            kernel: PairKernel::best(),
            laws,
            ahead: Ahead::default(),
            counters: StageCounters::default(),
        };
        world.make_grid();
        world.rebuild(true, Vec::new(), Vec::new());
        if !init.allow_overlap {
            world.check_no_overlap()?;
        }
        debug_assert_eq!(world.x_ref.len(), n);
        Ok(world)
    }

    /// Assemble a world from checkpointed parts (used by [`crate::checkpoint`]).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn from_parts(
        cfg: WorldConfig,
        materials: MaterialTable,
        particles: Particles,
        walls: Vec<Wall>,
        x_ref: Vec<Vec3>,
        time: f64,
        step: u64,
        rebuilds: u64,
        rng: ChaCha8Rng,
        carried: Vec<CarriedPair>,
        carried_walls: Vec<Vec<(u32, ContactHistory)>>,
    ) -> Result<Self> {
        cfg.validate()?;
        let laws = law_table(&materials);
        let mut world = World {
            cfg,
            particles,
            materials,
            walls,
            pairs: PairList::default(),
            x_ref,
            time,
            step,
            rebuilds,
            rng,
            needs_rebuild: false,
            user_state: String::new(),
            allow_overlap: false,
            grid: CellGrid::default(),
            wall_index: WallIndex::default(),
            pool: None,
            kernel: PairKernel::best(),
            laws,
            ahead: Ahead::default(),
            counters: StageCounters::default(),
        };
        world.make_grid();
        // Rebuild from the reference positions of the last build, without sorting: the
        // same lists as the uninterrupted run had, so its trajectory continues bitwise.
        world.build_lists(carried, carried_walls);
        Ok(world)
    }

    fn make_grid(&mut self) {
        let r_max = self.particles.radius.iter().cloned().fold(0.0, f64::max);
        let n = self.particles.len();
        self.grid = CellGrid::new(self.cfg.domain_lo, self.cfg.domain_hi, 2.0 * r_max + self.cfg.skin, 4 * n + 4096);
    }

    // ----- accessors -------------------------------------------------------------------

    /// Global settings.
    pub fn config(&self) -> &WorldConfig {
        &self.cfg
    }
    /// Particle store (slot order).
    pub fn particles(&self) -> &Particles {
        &self.particles
    }
    /// Material table.
    pub fn materials(&self) -> &MaterialTable {
        &self.materials
    }
    /// All walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }
    /// The pair list with contact histories.
    pub fn pair_list(&self) -> &PairList {
        &self.pairs
    }
    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }
    /// Neighbour-list builds so far.
    pub fn rebuild_count(&self) -> u64 {
        self.rebuilds
    }
    /// Time step [s].
    pub fn dt(&self) -> f64 {
        self.cfg.dt
    }
    /// The world's random generator (seeded, checkpointed).
    pub fn rng(&mut self) -> &mut ChaCha8Rng {
        &mut self.rng
    }

    /// Change the time step [s].
    pub fn set_dt(&mut self, dt: f64) -> Result<()> {
        require_positive("dt", dt, "s")?;
        self.cfg.dt = dt;
        Ok(())
    }

    /// Rebuild the neighbour list (and re-sort, if due) at the next step.
    pub fn request_rebuild(&mut self) {
        self.needs_rebuild = true;
    }

    /// Change gravity [m/s²].
    pub fn set_gravity(&mut self, g: Vec3) -> Result<()> {
        require_finite_vec("gravity", g)?;
        self.cfg.gravity = g;
        Ok(())
    }

    /// Use `threads` worker threads (0 = all cores). Results do not depend on it.
    pub fn set_threads(&mut self, threads: usize) -> Result<()> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| Error::invalid("threads", threads, format!("could not start the thread pool: {e}")))?;
        self.pool = Some(Arc::new(pool));
        Ok(())
    }

    /// Whether the live state is a whole step's (not the next step's after its drift).
    pub(crate) fn ahead_is_idle(&self) -> bool {
        self.ahead.drifted.is_none()
    }

    /// Number of worker threads used by [`World::run`].
    pub fn threads(&self) -> usize {
        match &self.pool {
            Some(p) => p.current_num_threads(),
            None => rayon::current_num_threads(),
        }
    }

    /// The compilation of the particle–particle pass in use.
    pub fn pair_kernel(&self) -> PairKernel {
        self.kernel
    }

    /// Use another compilation of the particle–particle pass; errors if this CPU cannot
    /// run it. Results do not depend on it.
    pub fn set_pair_kernel(&mut self, kernel: PairKernel) -> Result<()> {
        if !kernel.available() {
            return Err(Error::invalid("pair kernel", kernel.name(), "is not supported by this CPU"));
        }
        self.kernel = kernel;
        Ok(())
    }

    /// Critical time step sqrt(m*/k*) [s] of the paper's Eq 12 for this world: the smallest
    /// particle mass and the largest stiffness of all interactions and enabled walls.
    pub fn critical_time_step(&self) -> f64 {
        let m_min = self.particles.mass.iter().cloned().fold(f64::INFINITY, f64::min);
        let k_max = self.walls.iter().map(|w| w.material.stiffness).fold(self.materials.max_stiffness(), f64::max);
        timestep::critical_time_step(m_min, k_max)
    }

    /// Slot of the particle with id `tag`.
    pub fn slot_of(&self, tag: u32) -> Option<usize> {
        self.particles.tag.iter().position(|&t| t == tag)
    }

    /// Number of particle–particle contact records.
    pub fn contact_count(&self) -> usize {
        self.pairs.active_count()
    }

    /// Number of particle–wall contact records of enabled walls.
    pub fn wall_contact_count(&self) -> usize {
        self.walls.iter().filter(|w| w.enabled).map(|w| w.contacts.iter().filter(|c| c.active).count()).sum()
    }

    /// Contact records of each particle (with particles and enabled walls), in id order.
    pub fn contacts_per_particle(&self) -> Vec<u32> {
        let p = &self.particles;
        let mut by_slot = vec![0u32; p.len()];
        for pair in self.pairs.pairs.iter().filter(|c| c.active) {
            by_slot[pair.i as usize] += 1;
            by_slot[pair.j as usize] += 1;
        }
        for w in self.walls.iter().filter(|w| w.enabled) {
            for c in w.contacts.iter().filter(|c| c.active) {
                by_slot[c.slot as usize] += 1;
            }
        }
        p.in_tag_order(&by_slot)
    }

    /// Set velocities [m/s] and optionally angular velocities [rad/s], rows in id order.
    pub fn set_velocities(&mut self, v: &[Vec3], w: &[Vec3]) -> Result<()> {
        let n = self.particles.len();
        if v.len() != n || !(w.is_empty() || w.len() == n) {
            return Err(Error::invalid("velocities (length)", v.len(), format!("must have {n} rows")));
        }
        for (k, &x) in v.iter().chain(w).enumerate() {
            require_finite_vec(&format!("velocities[{}]", k % n), x)?;
        }
        let slot_of = self.particles.slot_of_tag();
        for (t, &s) in slot_of.iter().enumerate() {
            self.particles.v[s as usize] = v[t];
            if !w.is_empty() {
                self.particles.omega[s as usize] = w[t];
            }
        }
        Ok(())
    }

    // ----- walls ------------------------------------------------------------------------

    /// Add a wall; returns its id. Errors if the geometry or material is invalid or a
    /// particle penetrates it.
    pub fn add_wall(&mut self, name: &str, shape: WallShape, material: WallMaterial, enabled: bool) -> Result<WallId> {
        let what = format!("wall '{name}'");
        let shape = shape.validated(&what)?;
        material.validate(&what)?;
        let params = (0..self.materials.len() as u32)
            .map(|m| material.params_against(self.materials.interaction(m, m)))
            .collect();
        let wall = Wall {
            name: name.to_string(),
            shape,
            material,
            velocity: Vec3::ZERO,
            enabled: false,
            servo: None,
            load: WallLoad::default(),
            params,
            shape_at_rebuild: shape,
            travel: Vec3::ZERO,
            contacts: Vec::new(),
        };
        self.walls.push(wall);
        let id = self.walls.len() - 1;
        if enabled {
            if let Err(e) = self.set_wall_enabled(id, true) {
                self.walls.pop();
                return Err(e);
            }
        }
        Ok(id)
    }

    fn wall_mut(&mut self, id: WallId) -> Result<&mut Wall> {
        self.walls.get_mut(id).ok_or(Error::NoSuchWall(id))
    }

    /// A wall by id.
    pub fn wall(&self, id: WallId) -> Result<&Wall> {
        self.walls.get(id).ok_or(Error::NoSuchWall(id))
    }

    /// Set a wall's velocity [m/s] (from the next step on).
    pub fn set_wall_velocity(&mut self, id: WallId, v: Vec3) -> Result<()> {
        require_finite_vec("wall velocity", v)?;
        self.wall_mut(id)?.velocity = v;
        Ok(())
    }

    /// Move a wall by `dx` [m] at once (e.g. to place the indenter).
    pub fn translate_wall(&mut self, id: WallId, dx: Vec3) -> Result<()> {
        require_finite_vec("wall displacement", dx)?;
        let wall = self.wall(id)?;
        let mut moved = wall.shape;
        moved.translate(dx);
        if wall.enabled {
            self.check_clear(&wall.name, &moved)?; // refuse before changing anything
        }
        self.wall_mut(id)?.shape = moved;
        self.needs_rebuild = true;
        Ok(())
    }

    /// Switch a wall on or off. Switching off deletes its contact records; switching on
    /// checks that no particle penetrates it.
    pub fn set_wall_enabled(&mut self, id: WallId, enabled: bool) -> Result<()> {
        if enabled && !self.wall(id)?.enabled {
            self.check_wall_clear(id)?;
        }
        let w = self.wall_mut(id)?;
        w.enabled = enabled;
        if !enabled {
            w.contacts.clear();
            w.load = WallLoad::default();
        }
        self.needs_rebuild = true;
        Ok(())
    }

    fn check_wall_clear(&self, id: WallId) -> Result<()> {
        let w = &self.walls[id];
        self.check_clear(&w.name, &w.shape)
    }

    /// Error if a particle penetrates a wall of shape `shape` (unless overlaps are allowed).
    fn check_clear(&self, name: &str, shape: &WallShape) -> Result<()> {
        if self.allow_overlap {
            return Ok(());
        }
        let p = &self.particles;
        for s in 0..p.len() {
            let (d, _) = shape.distance(p.x[s]);
            if p.radius[s] - d > 0.0 {
                return Err(Error::ParticleInsideWall {
                    tag: p.tag[s],
                    wall: name.to_string(),
                    overlap: p.radius[s] - d,
                });
            }
        }
        Ok(())
    }

    // ----- time stepping ----------------------------------------------------------------

    /// Take `steps` steps (in this world's thread pool). Stops at the first error.
    pub fn run(&mut self, steps: u64) -> Result<()> {
        self.run_until(steps, &[]).map(|_| ())
    }

    /// One velocity-Verlet step, in the order documented at the top of this module, on the
    /// world's threads (as `run`).
    pub fn step(&mut self) -> Result<()> {
        self.run(1)
    }

    /// One step. `more`: the caller takes another step unless a condition of `stops` holds
    /// after this one; then, when no condition on the walls holds, the last pass also does
    /// the next step's first half kick and drift (step 1 of the next step, "ahead"), which
    /// saves a pass over the particles and gives the same bits. Returns the first condition
    /// of `stops` that holds after the step.
    pub(crate) fn step_then(&mut self, more: bool, stops: &[StopCondition]) -> Result<Option<usize>> {
        let mut lap = Lap::start();
        let (dt, g) = (self.cfg.dt, self.cfg.gravity);
        // 1. first half kick + drift, with the guard, unless the last step did it ahead.
        // The largest squared displacement since the last build, of all particles and of each
        // block's (one value for all when the drift was not done ahead).
        let (max_d2, d2_blocks) = match self.ahead.drifted.take() {
            Some(d2_blocks) => (d2_blocks.iter().copied().fold(0.0, f64::max), d2_blocks),
            None => {
                let (max_d2, bad) = integrate::kick_drift(
                    &mut self.particles,
                    &self.x_ref,
                    dt,
                    g,
                    self.cfg.domain_lo,
                    self.cfg.domain_hi,
                );
                self.check(bad)?;
                (max_d2, vec![max_d2])
            }
        };
        // 2. walls advance.
        let half_skin = 0.5 * self.cfg.skin;
        let mut wall_moved = false;
        for w in &mut self.walls {
            let dx = w.velocity * dt;
            w.shape.translate(dx);
            w.travel += dx;
            wall_moved |= w.enabled && w.travel.length_squared() > half_skin * half_skin;
        }
        self.counters.integrate_ns += lap.lap();
        // 3. neighbour list (after a build, no particle has moved since).
        let mut d2_blocks = d2_blocks;
        if self.needs_rebuild || wall_moved || max_d2 > half_skin * half_skin {
            self.rebuild_carrying();
            d2_blocks = vec![0.0];
            self.counters.neighbor_ns += lap.lap();
        }
        // 4. particle–wall contacts.
        self.compute_walls();
        // 5. wall loads and servos (they read the walls only, so the conditions on walls
        //    are known before the particles' forces).
        self.sum_wall_loads();
        self.update_servos();
        self.counters.walls_ns += lap.lap();
        // Whether the next step is sure to follow (then this one runs ahead), and whether a
        // condition on the particles may still end the run after this step.
        let ahead = more && !stops.iter().any(|c| !c.reads_particles() && self.stop_met(c));
        let rest = ahead && stops.iter().any(StopCondition::reads_particles);
        // 6. particle–particle contacts; their forces are kept when this step may end the run.
        // 7. finish and second half kick, with the guard; ahead when the next step is sure.
        // When ahead, 7 follows 6 block by block where it can (`pairs_then_finish`).
        let record = !ahead || rest;
        let (done, done_blocks) = if ahead {
            // Step 7's share of the wall time: its time on all threads over their number.
            let (done, done_blocks, finish_ns) = self.pairs_then_finish(record, &d2_blocks, rest);
            let finish_ns = finish_ns / self.threads().max(1) as u64;
            self.counters.pairs_ns += lap.lap().saturating_sub(finish_ns);
            self.counters.gather_ns += finish_ns;
            (done, done_blocks)
        } else {
            self.compute_pairs(record, &d2_blocks);
            self.counters.pairs_ns += lap.lap();
            (self.finish(), Vec::new()) // the last step of a run: no next drift to track
        };
        self.time += dt;
        self.step += 1;
        self.counters.steps += 1;
        if !ahead {
            self.counters.gather_ns += lap.lap();
            self.check(done.kick)?;
            return Ok(stops.iter().position(|c| self.stop_met(c)));
        }
        let n = self.particles.len();
        let at_rest = stops.iter().position(|c| c.at_rest_given(done.max_speed, done.kinetic_energy, n));
        if done.kick.is_some() || at_rest.is_some() {
            // This step is the last (or failed): its own state, as if not run ahead.
            self.second_half_kick();
            self.counters.gather_ns += lap.lap();
            self.check(done.kick)?;
            return Ok(at_rest);
        }
        let (p, a) = (&mut self.particles, &mut self.ahead);
        std::mem::swap(&mut p.x, &mut a.x);
        std::mem::swap(&mut p.v, &mut a.v);
        std::mem::swap(&mut p.omega, &mut a.omega);
        self.counters.gather_ns += lap.lap();
        // The next step's guard after its drift (the state is what that step leaves then).
        self.check(done.drift)?;
        self.ahead.drifted = Some(done_blocks);
        Ok(None)
    }

    fn check(&self, bad: Found) -> Result<()> {
        let Some((slot, problem)) = bad else {
            return Ok(());
        };
        let s = slot as usize;
        let p = &self.particles;
        let dt_crit = self.critical_time_step();
        let dt_hint = format!(
            "the time step may be too large for the contact stiffness (dt = {:.4e} s, sqrt(m*/k*) = {:.4e} s, \
             dt/sqrt(m*/k*) = zeta = {:.3}; keep zeta <= 1)",
            self.cfg.dt,
            dt_crit,
            self.cfg.dt / dt_crit
        );
        let (what, cause) = match problem {
            Problem::NonFinite => (
                format!("has a non-finite state (x = {:?}, v = {:?}, omega = {:?})", p.x[s], p.v[s], p.omega[s]),
                dt_hint,
            ),
            Problem::LeftDomain => (
                format!(
                    "left the domain box {:?} .. {:?} at x = {:?} with v = {:?}",
                    self.cfg.domain_lo, self.cfg.domain_hi, p.x[s], p.v[s]
                ),
                format!("it escaped through a gap in the walls, or {dt_hint}"),
            ),
            Problem::Runaway => (
                format!(
                    "moves {:.3e} m in one step, more than half of its radius (r = {:.3e} m; v = {:?})",
                    p.v[s].length() * self.cfg.dt,
                    p.radius[s],
                    p.v[s]
                ),
                dt_hint,
            ),
        };
        Err(Error::Instability { step: self.step, tag: p.tag[s], what, cause })
    }

    // ----- neighbour lists --------------------------------------------------------------

    fn rebuild_carrying(&mut self) {
        let carried = self.carried_pair_contacts();
        let carried_walls = self.carried_wall_contacts();
        let sort = self.cfg.sort_every > 0 && self.rebuilds % self.cfg.sort_every as u64 == 0;
        self.rebuild(sort, carried, carried_walls);
    }

    /// Active particle contacts as `(tag of i, tag of j, history seen from i)`, in list order.
    pub(crate) fn carried_pair_contacts(&self) -> Vec<CarriedPair> {
        let tag = &self.particles.tag;
        self.pairs.contacts().map(|(_, p, &h)| (tag[p.i as usize], tag[p.j as usize], h)).collect()
    }

    /// Active particle contacts keyed by (lower id, higher id), the spring seen from the lower
    /// id, sorted by key: a form that does not depend on the slot order.
    pub(crate) fn canonical_pair_contacts(&self) -> Vec<((u32, u32), ContactHistory)> {
        let mut out: Vec<((u32, u32), ContactHistory)> = self
            .carried_pair_contacts()
            .into_iter()
            .map(|(a, b, mut h)| {
                if a > b {
                    h.spring = -h.spring;
                }
                ((a.min(b), a.max(b)), h)
            })
            .collect();
        out.sort_unstable_by_key(|&(key, _)| key);
        out
    }

    /// Active wall contacts as `(tag, history)` per wall.
    pub(crate) fn carried_wall_contacts(&self) -> Vec<Vec<(u32, ContactHistory)>> {
        let tag = &self.particles.tag;
        self.walls
            .iter()
            .map(|w| w.contacts.iter().filter(|c| c.active).map(|c| (tag[c.slot as usize], c.hist)).collect())
            .collect()
    }

    fn rebuild(&mut self, sort: bool, carried: Vec<CarriedPair>, carried_walls: Vec<Vec<(u32, ContactHistory)>>) {
        if sort {
            let grid = &self.grid;
            let p = &self.particles;
            let mut keys: Vec<(u64, u32)> = (0..p.len()).map(|s| (grid.morton_key(p.x[s]), s as u32)).collect();
            // Keys are unique per particle once the tag breaks ties: deterministic order.
            keys.par_sort_unstable_by_key(|&(cell, s)| (cell, p.tag[s as usize]));
            let perm: Vec<u32> = keys.iter().map(|&(_, s)| s).collect();
            self.particles.permute(&perm);
        }
        self.x_ref = self.particles.x.clone();
        for w in &mut self.walls {
            w.shape_at_rebuild = w.shape;
            w.travel = Vec3::ZERO;
        }
        self.build_lists(carried, carried_walls);
        self.rebuilds += 1;
        self.counters.rebuilds += 1;
        self.needs_rebuild = false;
    }

    /// Build the pair list and wall candidates from `x_ref` and each wall's
    /// `shape_at_rebuild`, merging the carried contact histories (matched by tag).
    fn build_lists(&mut self, carried: Vec<CarriedPair>, carried_walls: Vec<Vec<(u32, ContactHistory)>>) {
        let n = self.particles.len();
        // The histories to keep are in `carried`: free the old list before building the new.
        self.pairs = PairList::default();
        let slot_of = self.particles.slot_of_tag();
        // Carried pairs in slot terms, oriented i < j (the spring is seen from i).
        let mut kept: Vec<(u32, u32, ContactHistory)> = carried
            .into_iter()
            .map(|(ta, tb, mut h)| {
                let (si, sj) = (slot_of[ta as usize], slot_of[tb as usize]);
                if si < sj {
                    (si, sj, h)
                } else {
                    h.spring = -h.spring;
                    (sj, si, h)
                }
            })
            .collect();
        kept.sort_unstable_by_key(|&(i, j, _)| (i, j));
        let mut kept_start = vec![0u32; n + 1];
        for &(i, _, _) in &kept {
            kept_start[i as usize + 1] += 1;
        }
        for i in 0..n {
            kept_start[i + 1] += kept_start[i];
        }

        self.grid.build(&self.x_ref);
        let (grid, x, radius, skin) = (&self.grid, &self.x_ref, &self.particles.radius, self.cfg.skin);
        let (p, mats) = (&self.particles, &self.materials);
        // Neighbours j > i within the cutoff of each particle, sorted; then the rows (those
        // merged with the carried contacts) are written straight into one allocation.
        let near: Vec<Vec<u32>> = (0..n)
            .into_par_iter()
            .with_min_len(256)
            .map(|i| {
                let mut near: Vec<u32> = Vec::new();
                grid.for_each_near(x[i], |j| {
                    if j as usize > i {
                        let cut = radius[i] + radius[j as usize] + skin;
                        if x[i].distance_squared(x[j as usize]) < cut * cut {
                            near.push(j);
                        }
                    }
                });
                near.sort_unstable();
                near
            })
            .collect();
        let kept_of = |i: usize| &kept[kept_start[i] as usize..kept_start[i + 1] as usize];
        let lengths: Vec<u32> = (0..n)
            .into_par_iter()
            .with_min_len(1024)
            .map(|i| {
                let mut len = 0;
                merge_row(&near[i], kept_of(i), |_, _| len += 1);
                len
            })
            .collect();
        self.pairs = PairList::with_row_lengths(&lengths);
        drop(lengths);
        self.pairs.fill_rows(|i, row, row_hist| {
            let mut m = 0;
            merge_row(&near[i], kept_of(i), |j, hist| {
                let params = mats.pair_index(p.material[i], p.material[j as usize]);
                let params = u16::try_from(params).expect("MaterialTable holds at most 256 materials");
                let s = j as usize;
                let gap_bound = crate::neighbor::pairs::gap_bound(x[i].distance(x[s]), radius[i], radius[s]);
                let active = hist.is_some();
                row[m] = Pair { i: i as u32, j, gap_bound, params, active, pad: 0 };
                row_hist[m] = hist.unwrap_or_default();
                m += 1;
            });
            debug_assert_eq!(m, row.len());
        });
        drop(near);
        self.pairs.set_constants(&p.radius, &p.mass, &p.inv_inertia, mats.all_params());
        self.pairs.index_targets();

        // Wall candidates: particles within the skin of the wall, plus carried contacts.
        for (w, carried) in self.walls.iter_mut().zip(carried_walls.into_iter().chain(std::iter::repeat_with(Vec::new)))
        {
            if !w.enabled {
                w.contacts.clear();
                continue;
            }
            let shape = w.shape_at_rebuild;
            let wall_params = &w.params;
            let mut slots: Vec<u32> = (0..n as u32)
                .into_par_iter()
                .with_min_len(1024)
                .filter(|&s| shape.distance(x[s as usize]).0 - radius[s as usize] < skin)
                .collect();
            let mut hist: Vec<(u32, ContactHistory)> =
                carried.into_iter().map(|(t, h)| (slot_of[t as usize], h)).collect();
            slots.extend(hist.iter().map(|&(s, _)| s));
            slots.sort_unstable();
            slots.dedup();
            hist.sort_unstable_by_key(|&(s, _)| s);
            let mut hi = hist.into_iter().peekable();
            w.contacts = slots
                .into_iter()
                .map(|slot| {
                    let s = slot as usize;
                    let params = &wall_params[p.material[s] as usize];
                    let konst = PairConst::new(params, p.radius[s], p.mass[s], p.radius[s] * p.inv_inertia[s]);
                    let mut c = WallContact { slot, konst, ..Default::default() };
                    if hi.peek().is_some_and(|&(s, _)| s == slot) {
                        c.active = true;
                        c.hist = hi.next().expect("peeked").1;
                    }
                    c
                })
                .collect();
        }
        self.wall_index = WallIndex::build(n, &self.walls);
    }

    fn check_no_overlap(&self) -> Result<()> {
        let p = &self.particles;
        for pr in &self.pairs.pairs {
            let (i, j) = (pr.i as usize, pr.j as usize);
            let dist = p.x[i].distance(p.x[j]);
            let sum = p.radius[i] + p.radius[j];
            if dist < sum {
                let (a, b) = (p.tag[i].min(p.tag[j]), p.tag[i].max(p.tag[j]));
                return Err(Error::OverlapAtStart {
                    tag_a: a,
                    tag_b: b,
                    overlap: sum - dist,
                    radius_sum: sum,
                    distance: dist,
                });
            }
        }
        Ok(())
    }

    // ----- forces -----------------------------------------------------------------------

    /// Step 6; `record`: keep each contact's force in the list (for the probes). `d2_blocks`:
    /// the largest squared displacement of a particle since the list was built [m²], per
    /// block or one for all (see [`PairList::block_reach`]).
    fn compute_pairs(&mut self, record: bool, d2_blocks: &[f64]) {
        let p = &mut self.particles;
        let inputs =
            PairInputs { x: &p.x, v: &p.v, omega: &p.omega, radius: &p.radius, laws: &self.laws, dt: self.cfg.dt };
        let prefetch = p.len() >= pair_kernel::PREFETCH_FROM;
        let (pairs, kernel) = (&mut self.pairs, self.kernel);
        pair_kernel::evaluate_pairs(pairs, &inputs, &mut p.f, &mut p.torque, kernel, record, prefetch, d2_blocks);
    }

    fn compute_walls(&mut self) {
        let p = &self.particles;
        let dt = self.cfg.dt;
        for w in &mut self.walls {
            if !w.enabled {
                continue;
            }
            let (shape, v_wall, params) = (w.shape, w.velocity, &w.params);
            w.contacts.par_iter_mut().with_min_len(256).for_each(|c| {
                let s = c.slot as usize;
                let (dist, normal) = shape.distance(p.x[s]);
                let r = p.radius[s];
                if !c.active {
                    if dist > r {
                        return;
                    }
                    c.active = true;
                    c.hist = ContactHistory::default();
                }
                let k = kinematics::particle_wall(p.x[s], r, p.v[s], p.omega[s], dist, normal, v_wall);
                let out = contact::evaluate_with(&params[p.material[s] as usize], &k, &c.konst, dt, &mut c.hist);
                if !out.alive {
                    c.active = false;
                    c.hist = ContactHistory::default();
                    return;
                }
                c.force = out.force;
                c.torque = k.branch_i.cross(out.tangential) - out.roll_axis * (out.roll * r);
                c.point = k.branch_j;
            });
        }
    }

    /// Step 7 of a step that does not run ahead: per block, add the spills of earlier
    /// blocks and the wall contacts (in wall order) to the sums of its own contacts (the
    /// fixed order of `neighbor::pairs`), and do the second half kick with the guard. (A
    /// step that runs ahead does its step 7 in [`World::pairs_then_finish`].)
    fn finish(&mut self) -> Finished {
        let n = self.particles.len();
        let (pl, walls, wi, x_ref) = (&self.pairs, &self.walls, &self.wall_index, &self.x_ref);
        let block = pl.block;
        debug_assert_eq!(block, crate::neighbor::pairs::block_size(n), "the energy's blocks are the list's");
        let c = self.finish_consts(false);
        let kernel = self.kernel;
        let p = &mut self.particles;
        let data = ParticleData {
            x: &p.x,
            x_ref,
            mass: &p.mass,
            inv_mass: &p.inv_mass,
            inv_inertia: &p.inv_inertia,
            radius: &p.radius,
        };
        let vel = p.v.chunks_mut(block).zip(p.omega.chunks_mut(block)).map(|(v, w)| Velocities::Kick { v, w });
        let jobs: Vec<_> = p.f.chunks_mut(block).zip(p.torque.chunks_mut(block)).zip(vel).enumerate().collect();
        // The blocks' runs are the pair pass's (the same weights), so that a thread
        // finishes the blocks whose sums it has just made (`parallel`).
        let list_blocks = pl.blocks();
        let spills: Vec<&Spills> = pl.spills.iter().collect();
        let blocks = crate::parallel::map_blocks(
            jobs,
            |(k, _)| list_blocks[*k].2,
            |(k, ((f, t), vel))| finish_block(k, block, f, t, vel, &spills[..k], walls, wi, &data, &c, kernel),
        );
        // In block order, so the energy has the bits of Particles::kinetic_energy.
        blocks.into_iter().fold(Finished::default(), Finished::then)
    }

    /// Steps 6 and 7 of a step that runs ahead: each block's pair pass and right after it
    /// the block's step 7, while its sums and its particles' state are still in the cache,
    /// where every block that sends it spills has had its pass on the same thread (always
    /// on one thread; on several, only where such blocks hold at least three quarters of
    /// the pairs: `parallel::AT_ONCE_FROM`); else the block's step 7 once every pair pass is
    /// done (see [`pair_kernel::evaluate_pairs_then`]). The same operations in the same order as
    /// [`World::compute_pairs`] then [`World::finish`], so the same bits. Also returns each
    /// block's [`Finished::max_d2`] and the time of the blocks' step 7 [ns], summed over
    /// the threads.
    ///
    /// Measured in one process alternating this with the two passes every 10–20 steps
    /// (AVX2, AMD EPYC, one thread): the step 0.940x as long on a 319 000-particle bed (10
    /// runs, 0.916–0.997), where the separate pass 7 found the blocks' data out of the
    /// caches, and the same on the 29 000 bed (1.001, 16 runs, 0.972–1.024).
    fn pairs_then_finish(&mut self, record: bool, d2_blocks: &[f64], rest: bool) -> (Finished, Vec<f64>, u64) {
        let n = self.particles.len();
        self.ahead.resize(n);
        let c = self.finish_consts(rest);
        let (kernel, walls, wi, x_ref) = (self.kernel, &self.walls, &self.wall_index, &self.x_ref);
        let p = &mut self.particles;
        let inputs =
            PairInputs { x: &p.x, v: &p.v, omega: &p.omega, radius: &p.radius, laws: &self.laws, dt: self.cfg.dt };
        let data = ParticleData {
            x: &p.x,
            x_ref,
            mass: &p.mass,
            inv_mass: &p.inv_mass,
            inv_inertia: &p.inv_inertia,
            radius: &p.radius,
        };
        let prefetch = n >= pair_kernel::PREFETCH_FROM;
        let block = self.pairs.block;
        let a = &mut self.ahead;
        let next: Vec<NextBlock> =
            a.x.chunks_mut(block)
                .zip(a.v.chunks_mut(block))
                .zip(a.omega.chunks_mut(block))
                .map(|((x, v), w)| NextBlock { x, v, w })
                .collect();
        let (v, omega) = (&p.v, &p.omega);
        let blocks = pair_kernel::evaluate_pairs_then(
            &mut self.pairs,
            &inputs,
            &mut p.f,
            &mut p.torque,
            kernel,
            record,
            prefetch,
            d2_blocks,
            next,
            |k, f, t, next, earlier| {
                let mut lap = Lap::start();
                let slots = k * block..k * block + f.len();
                let vel = Velocities::Ahead { v: &v[slots.clone()], w: &omega[slots], next };
                let done = finish_block(k, block, f, t, vel, earlier, walls, wi, &data, &c, kernel);
                (done, lap.lap())
            },
        );
        let finish_ns = blocks.iter().map(|b| b.1).sum();
        let d2 = blocks.iter().map(|b| b.0.max_d2).collect();
        (blocks.into_iter().map(|b| b.0).fold(Finished::default(), Finished::then), d2, finish_ns)
    }

    /// The share of the pair pass's work (by pairs) whose step 7 a step run ahead on
    /// `threads` threads can do right after the block's pair pass, in the cache (see
    /// [`World::pairs_then_finish`]): 1 on one thread. Below 0.75 (`AT_ONCE_FROM` of the
    /// module `parallel`) such a step does every block's step 7 after all pair passes.
    pub fn finish_at_once_share(&self, threads: usize) -> f64 {
        let weights: Vec<usize> = self.pairs.blocks().iter().map(|b| b.2).collect();
        crate::parallel::at_once_share(&weights, &self.pairs.lowest_sources(), threads)
    }

    /// Step 7's constants; `rest`: also measure what [`StopCondition::AtRest`] reads.
    fn finish_consts(&self, rest: bool) -> FinishConsts {
        FinishConsts { dt: self.cfg.dt, g: self.cfg.gravity, lo: self.cfg.domain_lo, hi: self.cfg.domain_hi, rest }
    }

    /// The second half kick alone, from the finished sums (after a pass that ran ahead).
    fn second_half_kick(&mut self) {
        let (half, g) = (0.5 * self.cfg.dt, self.cfg.gravity);
        let p = &mut self.particles;
        let (f, t, inv_m, inv_i) = (&p.f, &p.torque, &p.inv_mass, &p.inv_inertia);
        p.v.par_iter_mut().zip(p.omega.par_iter_mut()).enumerate().with_min_len(1024).for_each(|(s, (v, w))| {
            let (dv, dw) = integrate::half_kick(f[s], t[s], inv_m[s], inv_i[s], half, g);
            *v += dv;
            *w += dw;
        });
    }

    /// Total force and torque on each wall, summed serially in candidate order.
    fn sum_wall_loads(&mut self) {
        for w in &mut self.walls {
            let mut load = WallLoad::default();
            if w.enabled {
                let reference = w.shape.reference_point();
                for c in w.contacts.iter().filter(|c| c.active) {
                    load.force -= c.force;
                    load.torque += (c.point - reference).cross(-c.force);
                    load.contacts += 1;
                }
            }
            w.load = load;
        }
    }
}

/// Step 7 for block `k` (`block` slots from `k · block`; `f`, `t` its sums of its own
/// contacts): add the spills of the earlier blocks (`earlier`, in block order) and the wall
/// contacts (in wall order), then finish its particles.
#[allow(clippy::too_many_arguments)]
fn finish_block(
    k: usize,
    block: usize,
    f: &mut [Vec3],
    t: &mut [Vec3],
    vel: Velocities,
    earlier: &[&Spills],
    walls: &[Wall],
    wi: &WallIndex,
    data: &ParticleData,
    c: &FinishConsts,
    kernel: PairKernel,
) -> Finished {
    let first = k * block;
    for s in earlier.iter().flat_map(|e| e.to_block(k)) {
        let local = s.slot as usize - first;
        f[local] += s.f;
        t[local] += s.t;
    }
    for &(slot, wall, idx) in wi.of_slots(first, first + f.len()) {
        let wc = &walls[wall as usize].contacts[idx as usize];
        if wc.active {
            f[slot as usize - first] += wc.force;
            t[slot as usize - first] += wc.torque;
        }
    }
    finish::finish_block(kernel, &mut finish::Block { first, f, t, vel }, data, c)
}

/// The next step's drifted state, written by step 7 when it runs ahead, then swapped in.
#[derive(Clone, Debug, Default)]
pub(crate) struct Ahead {
    x: Vec<Vec3>,
    v: Vec<Vec3>,
    omega: Vec<Vec3>,
    /// `Some(largest squared displacement since the last build [m²] of each block of the
    /// pair list)` while the live state is already the next step's after its first half
    /// kick and drift.
    drifted: Option<Vec<f64>>,
}

impl Ahead {
    fn resize(&mut self, n: usize) {
        for a in [&mut self.x, &mut self.v, &mut self.omega] {
            a.resize(n, Vec3::ZERO);
        }
    }
}

/// Every wall contact candidate as `(slot, wall, index)`, by slot and, for a slot, in
/// wall order.
#[derive(Clone, Debug, Default)]
pub(crate) struct WallIndex {
    /// `start[s]..start[s + 1]`: the entries of slot s.
    start: Vec<u32>,
    entries: Vec<(u32, u32, u32)>,
}

impl WallIndex {
    fn build(n: usize, walls: &[Wall]) -> Self {
        let mut start = vec![0u32; n + 1];
        for w in walls {
            for c in &w.contacts {
                start[c.slot as usize + 1] += 1;
            }
        }
        for s in 0..n {
            start[s + 1] += start[s];
        }
        let mut fill = start.clone();
        let mut entries = vec![(0u32, 0u32, 0u32); start[n] as usize];
        for (wall, w) in walls.iter().enumerate() {
            for (idx, c) in w.contacts.iter().enumerate() {
                let s = c.slot as usize;
                entries[fill[s] as usize] = (c.slot, wall as u32, idx as u32);
                fill[s] += 1;
            }
        }
        WallIndex { start, entries }
    }

    /// The entries of slots `lo..hi`.
    fn of_slots(&self, lo: usize, hi: usize) -> &[(u32, u32, u32)] {
        &self.entries[self.start[lo] as usize..self.start[hi] as usize]
    }
}

/// The batched law's constants for every parameter set of `mats` (by pair index).
fn law_table(mats: &MaterialTable) -> Vec<LawConsts> {
    mats.all_params().iter().map(|p| LawConsts::new(p).expect("particle-particle parameters are tensile")).collect()
}

/// Merge the grid neighbours `near` (sorted) of a particle with its carried contacts
/// `kept` (sorted by j): calls `each(j, carried history)` for every partner, ascending.
fn merge_row(near: &[u32], kept: &[(u32, u32, ContactHistory)], mut each: impl FnMut(u32, Option<ContactHistory>)) {
    let (mut a, mut b) = (0, 0);
    while a < near.len() || b < kept.len() {
        let ja = near.get(a).copied().unwrap_or(u32::MAX);
        let jb = kept.get(b).map_or(u32::MAX, |k| k.1);
        if jb <= ja {
            each(jb, Some(kept[b].2));
            b += 1;
            if ja == jb {
                a += 1;
            }
        } else {
            each(ja, None);
            a += 1;
        }
    }
}
