//! A slow, obvious oracle: the same contact law and integrator with an O(N²) serial
//! loop over all pairs and all walls, histories in ordered maps keyed by particle id,
//! particles never reordered. The fast path (cell grid, Verlet list, rayon, spatial
//! sorting) must match it to round-off.

use crate::contact::{self, kinematics, ContactHistory, PairConst};
use crate::materials::{ContactParams, MaterialTable};
use crate::math::Vec3;
use crate::particles::Particles;
use crate::walls::WallShape;
use crate::world::{World, WorldConfig};
use std::collections::BTreeMap;

struct RefWall {
    shape: WallShape,
    velocity: Vec3,
    params: Vec<ContactParams>,
    enabled: bool,
}

/// The brute-force simulation.
pub struct ReferenceSim {
    cfg: WorldConfig,
    /// Particles in id order.
    pub particles: Particles,
    materials: MaterialTable,
    walls: Vec<RefWall>,
    /// Particle contacts by (lower id, higher id), spring seen from the lower id.
    pub contacts: BTreeMap<(u32, u32), ContactHistory>,
    /// Wall contacts by (wall, id).
    pub wall_contacts: BTreeMap<(usize, u32), ContactHistory>,
    /// Force on each wall in the last step [N].
    pub wall_forces: Vec<Vec3>,
}

impl ReferenceSim {
    /// Copy the complete state of `world`.
    pub fn from_world(world: &World) -> Self {
        let slot_of = world.particles.slot_of_tag();
        let mut particles = world.particles.clone();
        particles.permute(&slot_of);
        let tag = &world.particles.tag;
        let contacts: BTreeMap<(u32, u32), ContactHistory> = world.canonical_pair_contacts().into_iter().collect();
        let mut wall_contacts = BTreeMap::new();
        for (wi, w) in world.walls.iter().enumerate() {
            for c in w.contacts.iter().filter(|c| c.active) {
                wall_contacts.insert((wi, tag[c.slot as usize]), c.hist);
            }
        }
        let walls = world
            .walls
            .iter()
            .map(|w| RefWall { shape: w.shape, velocity: w.velocity, params: w.params.clone(), enabled: w.enabled })
            .collect();
        ReferenceSim {
            cfg: world.cfg,
            particles,
            materials: world.materials.clone(),
            walls,
            contacts,
            wall_contacts,
            wall_forces: vec![Vec3::ZERO; world.walls.len()],
        }
    }

    /// One velocity-Verlet step, serial, all pairs.
    pub fn step(&mut self) {
        let (dt, g) = (self.cfg.dt, self.cfg.gravity);
        let p = &mut self.particles;
        let n = p.len();
        for s in 0..n {
            p.v[s] += 0.5 * dt * (p.f[s] * p.inv_mass[s] + g);
            p.omega[s] += 0.5 * dt * p.torque[s] * p.inv_inertia[s];
            p.x[s] += dt * p.v[s];
        }
        for w in &mut self.walls {
            w.shape.translate(w.velocity * dt);
        }
        let mut f = vec![Vec3::ZERO; n];
        let mut t = vec![Vec3::ZERO; n];
        for i in 0..n {
            for j in i + 1..n {
                let key = (i as u32, j as u32);
                let (ri, rj) = (p.radius[i], p.radius[j]);
                let exists = self.contacts.contains_key(&key);
                if !exists && p.x[i].distance(p.x[j]) > ri + rj {
                    continue;
                }
                let h = self.contacts.entry(key).or_default();
                let k = kinematics::particle_pair(p.x[i], p.x[j], ri, rj, p.v[i], p.v[j], p.omega[i], p.omega[j]);
                let params = self.materials.pair(p.material[i], p.material[j]);
                let (m, inv_inertia) = ((p.mass[i], p.mass[j]), (p.inv_inertia[i], p.inv_inertia[j]));
                let konst = PairConst::of_pair(params, (ri, rj), m, inv_inertia);
                let out = contact::evaluate_with(params, &k, &konst, dt, h);
                if !out.alive {
                    self.contacts.remove(&key);
                    continue;
                }
                f[i] += out.force;
                f[j] -= out.force;
                t[i] += k.branch_i.cross(out.tangential) - out.roll_axis * (out.roll * ri);
                t[j] += k.branch_j.cross(-out.tangential) + out.roll_axis * (out.roll * rj);
            }
        }
        for (wi, w) in self.walls.iter().enumerate() {
            self.wall_forces[wi] = Vec3::ZERO;
            if !w.enabled {
                continue;
            }
            for s in 0..n {
                let key = (wi, s as u32);
                let (dist, normal) = w.shape.distance(p.x[s]);
                let r = p.radius[s];
                let exists = self.wall_contacts.contains_key(&key);
                if !exists && dist > r {
                    continue;
                }
                let h = self.wall_contacts.entry(key).or_default();
                let k = kinematics::particle_wall(p.x[s], r, p.v[s], p.omega[s], dist, normal, w.velocity);
                let params = &w.params[p.material[s] as usize];
                let out = contact::evaluate(params, &k, r, p.mass[s], r * p.inv_inertia[s], dt, h);
                if !out.alive {
                    self.wall_contacts.remove(&key);
                    continue;
                }
                f[s] += out.force;
                t[s] += k.branch_i.cross(out.tangential) - out.roll_axis * (out.roll * r);
                self.wall_forces[wi] -= out.force;
            }
        }
        p.f = f;
        p.torque = t;
        for s in 0..n {
            p.v[s] += 0.5 * dt * (p.f[s] * p.inv_mass[s] + g);
            p.omega[s] += 0.5 * dt * p.torque[s] * p.inv_inertia[s];
        }
    }
}
