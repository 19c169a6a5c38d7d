//! [`World::tiled`]: copies of a world side by side, with every contact history, for
//! measuring how the cost per particle-step scales with the particle count on the very
//! same bed (`indentdem bench --sizes`).

use crate::error::{require_finite_vec, Error, Result};
use crate::math::Vec3;
use crate::particles::Particles;
use crate::walls::Wall;
use crate::world::{CarriedPair, World, WorldConfig};

impl World {
    /// A new world holding one copy of this world's particles and contacts per offset [m]
    /// (particle ids of copy k are shifted by k·N), on this world's plane walls (shared by
    /// all copies). Other walls are left out: an inner cylinder or a sphere is unbounded
    /// for the particles of the other copies, so each copy stands free (a cohesive bed
    /// holds its shape for the few thousand steps of a benchmark). The domain box grows
    /// to hold every copy; the copies do not touch if the offsets keep them apart.
    pub fn tiled(&self, offsets: &[Vec3]) -> Result<World> {
        if offsets.is_empty() {
            return Err(Error::invalid("offsets", 0, "give at least one offset"));
        }
        for (k, &o) in offsets.iter().enumerate() {
            require_finite_vec(&format!("offsets[{k}]"), o)?;
        }
        let n = self.particles.len();
        let n_total = n.checked_mul(offsets.len()).filter(|&t| t <= u32::MAX as usize);
        let Some(n_total) = n_total else {
            return Err(Error::invalid("offsets", offsets.len(), "too many particles in all (ids are 32-bit)"));
        };
        let p = &self.particles;
        let rep = |v: &Vec<Vec3>, shift: bool| -> Vec<Vec3> {
            offsets.iter().flat_map(|&o| v.iter().map(move |&x| if shift { x + o } else { x })).collect()
        };
        let rep_f = |v: &Vec<f64>| -> Vec<f64> { offsets.iter().flat_map(|_| v.iter().copied()).collect() };
        let particles = Particles {
            tag: (0..offsets.len()).flat_map(|k| p.tag.iter().map(move |&t| t + (k * n) as u32)).collect(),
            x: rep(&p.x, true),
            v: rep(&p.v, false),
            omega: rep(&p.omega, false),
            f: rep(&p.f, false),
            torque: rep(&p.torque, false),
            radius: rep_f(&p.radius),
            mass: rep_f(&p.mass),
            inv_mass: rep_f(&p.inv_mass),
            inv_inertia: rep_f(&p.inv_inertia),
            material: offsets.iter().flat_map(|_| p.material.iter().copied()).collect(),
        };
        debug_assert_eq!(particles.len(), n_total);
        let x_ref = rep(&self.x_ref, true);
        let pairs = self.carried_pair_contacts();
        let carried: Vec<CarriedPair> = (0..offsets.len())
            .flat_map(|k| pairs.iter().map(move |&(a, b, h)| (a + (k * n) as u32, b + (k * n) as u32, h)))
            .collect();
        let wall_contacts = self.carried_wall_contacts();
        let (mut walls, mut carried_walls): (Vec<Wall>, Vec<Vec<(u32, _)>>) = (Vec::new(), Vec::new());
        for (w, contacts) in self.walls.iter().zip(&wall_contacts) {
            if !matches!(w.shape, crate::walls::WallShape::Plane { .. }) {
                continue;
            }
            let mut c = w.clone();
            c.contacts.clear();
            walls.push(c);
            carried_walls.push(
                (0..offsets.len()).flat_map(|k| contacts.iter().map(move |&(t, h)| (t + (k * n) as u32, h))).collect(),
            );
        }
        let (lo, hi) = offsets
            .iter()
            .fold((Vec3::splat(f64::INFINITY), Vec3::splat(f64::NEG_INFINITY)), |(l, h), &o| (l.min(o), h.max(o)));
        let cfg = WorldConfig { domain_lo: self.cfg.domain_lo + lo, domain_hi: self.cfg.domain_hi + hi, ..self.cfg };
        let mut world = World::from_parts(
            cfg,
            self.materials.clone(),
            particles,
            walls,
            x_ref,
            self.time,
            self.step,
            self.rebuilds,
            self.rng.clone(),
            carried,
            carried_walls,
        )?;
        world.needs_rebuild = true;
        Ok(world)
    }
}
