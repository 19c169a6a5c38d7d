//! Checkpoints: the complete state (particles, walls, contact histories, time, step,
//! random-generator state) in a versioned MessagePack format with field names, written
//! to a temporary file and renamed, so a crash never leaves a half-written checkpoint.
//! Continuing from a checkpoint gives bitwise the same trajectory as never stopping. The
//! contacts' forces of the last step are saved too (optional fields, so files written
//! before them still load, with those forces marked unknown), so the probes read the same
//! values before and after loading.
//!
//! Also the state digest: a SHA-256 of all particle state and contact histories in a
//! canonical (id) order, for reproducibility checks.

use crate::contact::ContactHistory;
use crate::error::{Error, Result};
use crate::materials::{Interaction, MaterialTable, WallMaterial};
use crate::math::Vec3;
use crate::particles::Particles;
use crate::walls::{PistonServo, Wall, WallLoad, WallShape};
use crate::world::{World, WorldConfig};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

/// The format name stored in every checkpoint.
pub const FORMAT: &str = "indentdem-checkpoint";
/// The current format version; files of another version are refused.
pub const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
struct Header {
    format: String,
    version: u32,
}

/// A wall contact's force [N], torque [N·m] and contact point [m] in the last step.
type ContactLoad = (Vec3, Vec3, Vec3);

/// Per wall, the saved [`ContactLoad`] of each contact by particle id (`None`: not saved).
type SavedWallLoads = Vec<Option<HashMap<u32, ContactLoad>>>;

#[derive(Serialize, Deserialize)]
struct WallState {
    name: String,
    shape: WallShape,
    shape_at_rebuild: WallShape,
    material: WallMaterial,
    velocity: Vec3,
    enabled: bool,
    travel: Vec3,
    load: WallLoad,
    contacts: Vec<(u32, ContactHistory)>,
    #[serde(default)]
    servo: Option<PistonServo>,
    /// (force [N], torque [N·m], contact point [m]) of each of `contacts` in the last step
    /// (absent from files written before they were saved).
    #[serde(default)]
    contact_loads: Vec<ContactLoad>,
}

#[derive(Serialize, Deserialize)]
struct Snapshot {
    format: String,
    version: u32,
    config: WorldConfig,
    n_materials: usize,
    interactions: Vec<(u32, u32, Interaction)>,
    particles: Particles,
    x_ref: Vec<Vec3>,
    walls: Vec<WallState>,
    contacts: Vec<(u32, u32, ContactHistory)>,
    /// Force of each of `contacts` on its first particle in the last step [N]; empty when
    /// unknown (after a failed step) and in files written before they were saved.
    #[serde(default)]
    contact_forces: Vec<Vec3>,
    time: f64,
    step: u64,
    rebuilds: u64,
    #[serde(default)]
    needs_rebuild: bool,
    rng: ChaCha8Rng,
    #[serde(default)]
    user_state: String,
}

fn ck_err(path: &Path, reason: impl ToString) -> Error {
    Error::Checkpoint { path: path.display().to_string(), reason: reason.to_string() }
}

impl World {
    /// Serialize the complete state to bytes.
    pub fn to_checkpoint_bytes(&self) -> Vec<u8> {
        let contacts = self.carried_pair_contacts();
        let pl = &self.pairs;
        let contact_forces = match pl.forces_unknown {
            true => Vec::new(),
            false => pl.pairs.iter().zip(&pl.force).filter(|(p, _)| p.active).map(|(_, &f)| f).collect(),
        };
        let carried_walls = self.carried_wall_contacts();
        let walls = self
            .walls
            .iter()
            .zip(carried_walls)
            .map(|(w, contacts)| WallState {
                name: w.name.clone(),
                shape: w.shape,
                shape_at_rebuild: w.shape_at_rebuild,
                material: w.material,
                velocity: w.velocity,
                enabled: w.enabled,
                travel: w.travel,
                load: w.load,
                contacts,
                servo: w.servo.clone(),
                contact_loads: w.contacts.iter().filter(|c| c.active).map(|c| (c.force, c.torque, c.point)).collect(),
            })
            .collect();
        let snap = Snapshot {
            format: FORMAT.to_string(),
            version: VERSION,
            config: self.cfg,
            n_materials: self.materials.len(),
            interactions: self.materials.entries(),
            particles: self.particles.clone(),
            x_ref: self.x_ref.clone(),
            walls,
            contacts,
            contact_forces,
            time: self.time,
            step: self.step,
            rebuilds: self.rebuilds,
            needs_rebuild: self.needs_rebuild,
            rng: self.rng.clone(),
            user_state: self.user_state.clone(),
        };
        rmp_serde::to_vec_named(&snap).expect("serializing plain data cannot fail")
    }

    /// Write a checkpoint atomically: to `path.tmp`, flushed to disk, then renamed over
    /// `path` (the previous checkpoint stays intact until the new one is complete).
    pub fn save_checkpoint(&self, path: &Path) -> Result<()> {
        let bytes = self.to_checkpoint_bytes();
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = std::path::PathBuf::from(tmp);
        let write = || -> std::io::Result<()> {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(&bytes)?;
            f.sync_all()?;
            std::fs::rename(&tmp, path)
        };
        write().map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            ck_err(path, format!("could not write: {e}"))
        })
    }

    /// Read a checkpoint written by [`World::save_checkpoint`].
    pub fn load_checkpoint(path: &Path) -> Result<World> {
        let bytes = std::fs::read(path).map_err(|e| ck_err(path, format!("could not read: {e}")))?;
        World::from_checkpoint_bytes(&bytes).map_err(|e| match e {
            Error::Checkpoint { reason, .. } => ck_err(path, reason),
            other => other,
        })
    }

    /// Rebuild a world from checkpoint bytes.
    pub fn from_checkpoint_bytes(bytes: &[u8]) -> Result<World> {
        let p = Path::new("<bytes>");
        let header: Header = rmp_serde::from_slice(bytes)
            .map_err(|e| ck_err(p, format!("not an indentdem checkpoint (corrupt or truncated): {e}")))?;
        if header.format != FORMAT {
            return Err(ck_err(p, format!("format is '{}', expected '{FORMAT}'", header.format)));
        }
        if header.version != VERSION {
            return Err(ck_err(
                p,
                format!("format version {} is not supported (this build reads version {VERSION})", header.version),
            ));
        }
        let s: Snapshot =
            rmp_serde::from_slice(bytes).map_err(|e| ck_err(p, format!("corrupt or truncated checkpoint: {e}")))?;
        let n = s.particles.len();
        let lens = [
            s.particles.tag.len(),
            s.particles.v.len(),
            s.particles.omega.len(),
            s.particles.f.len(),
            s.particles.torque.len(),
            s.particles.radius.len(),
            s.particles.mass.len(),
            s.particles.inv_mass.len(),
            s.particles.inv_inertia.len(),
            s.particles.material.len(),
            s.x_ref.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err(ck_err(p, "inconsistent particle arrays"));
        }
        let mut seen = vec![false; n];
        for &t in &s.particles.tag {
            if t as usize >= n || std::mem::replace(&mut seen[t as usize], true) {
                return Err(ck_err(p, "particle ids are not a permutation of 0..N"));
            }
        }
        if s.particles.material.iter().any(|&m| m as usize >= s.n_materials) {
            return Err(ck_err(p, "particle material id out of range"));
        }
        let in_range = |t: u32| (t as usize) < n;
        if !s.contacts.iter().all(|&(a, b, _)| in_range(a) && in_range(b) && a != b)
            || !s.walls.iter().all(|w| w.contacts.iter().all(|&(t, _)| in_range(t)))
        {
            return Err(ck_err(p, "contact refers to a particle that does not exist"));
        }
        let s_needs_rebuild = s.needs_rebuild;
        let user_state = s.user_state;
        // The last step's contact forces, by the tags of the contact (first particle first).
        let pair_forces: Option<HashMap<(u32, u32), Vec3>> = (s.contact_forces.len() == s.contacts.len())
            .then(|| s.contacts.iter().zip(&s.contact_forces).map(|(&(a, b, _), &f)| ((a, b), f)).collect());
        let mut wall_loads: SavedWallLoads = Vec::new();
        let materials = MaterialTable::new(s.n_materials, &s.interactions)?;
        let mut carried_walls = Vec::new();
        let walls = s
            .walls
            .into_iter()
            .map(|w| {
                wall_loads.push(
                    (w.contact_loads.len() == w.contacts.len())
                        .then(|| w.contacts.iter().zip(&w.contact_loads).map(|(&(t, _), &l)| (t, l)).collect()),
                );
                carried_walls.push(w.contacts);
                let params = (0..materials.len() as u32)
                    .map(|m| w.material.params_against(materials.interaction(m, m)))
                    .collect();
                Wall {
                    name: w.name,
                    shape: w.shape,
                    material: w.material,
                    velocity: w.velocity,
                    enabled: w.enabled,
                    servo: w.servo,
                    load: w.load,
                    params,
                    shape_at_rebuild: w.shape_at_rebuild,
                    travel: w.travel,
                    contacts: Vec::new(),
                }
            })
            .collect();
        let mut world = World::from_parts(
            s.config,
            materials,
            s.particles,
            walls,
            s.x_ref,
            s.time,
            s.step,
            s.rebuilds,
            s.rng,
            s.contacts,
            carried_walls,
        )?;
        world.restore_contact_forces(pair_forces, wall_loads);
        // A rebuild that was due when the checkpoint was written is still due.
        world.needs_rebuild = s_needs_rebuild;
        world.user_state = user_state;
        Ok(world)
    }

    /// Put the saved forces of the last step back on the rebuilt contacts (matched by the
    /// particles' ids; a pair saved the other way round gets the opposite force). Without
    /// them (an older file, or forces unknown when saved), the forces are marked unknown.
    fn restore_contact_forces(&mut self, pairs: Option<HashMap<(u32, u32), Vec3>>, walls: SavedWallLoads) {
        let tag = &self.particles.tag;
        let pl = &mut self.pairs;
        let mut known = pairs.is_some() && walls.iter().all(Option::is_some);
        if let Some(saved) = &pairs {
            for (p, f) in pl.pairs.iter().zip(pl.force.iter_mut()).filter(|(p, _)| p.active) {
                let (a, b) = (tag[p.i as usize], tag[p.j as usize]);
                match (saved.get(&(a, b)), saved.get(&(b, a))) {
                    (Some(&s), _) => *f = s,
                    (None, Some(&s)) => *f = -s,
                    (None, None) => known = false,
                }
            }
        }
        for (w, saved) in self.walls.iter_mut().zip(&walls) {
            let Some(saved) = saved else { continue };
            for c in w.contacts.iter_mut().filter(|c| c.active) {
                match saved.get(&tag[c.slot as usize]) {
                    Some(&(f, t, x)) => (c.force, c.torque, c.point) = (f, t, x),
                    None => known = false,
                }
            }
        }
        pl.forces_unknown = !known;
    }

    /// SHA-256 (hex) of all particle state (id order: position, velocity, angular velocity,
    /// force, torque, radius, mass, material), all contact histories (canonical order, the
    /// spring seen from the lower id), wall positions and loads, time and step.
    pub fn state_digest(&self) -> String {
        let mut h = Sha256::new();
        // `+ 0.0` maps −0.0 to +0.0, so equal numbers always hash equally.
        let mut put = |x: f64| h.update((x + 0.0).to_bits().to_le_bytes());
        let p = &self.particles;
        let slot_of = p.slot_of_tag();
        put(self.time);
        put(self.step as f64);
        for &s in &slot_of {
            let s = s as usize;
            for v in [p.x[s], p.v[s], p.omega[s], p.f[s], p.torque[s]] {
                put(v.x);
                put(v.y);
                put(v.z);
            }
            put(p.radius[s]);
            put(p.mass[s]);
            put(p.material[s] as f64);
        }
        let contacts = self.canonical_pair_contacts();
        put(contacts.len() as f64);
        for ((a, b), hist) in contacts {
            put(a as f64);
            put(b as f64);
            put(hist.delta_max);
            put(hist.spring.x);
            put(hist.spring.y);
            put(hist.spring.z);
        }
        for (wi, w) in self.walls.iter().enumerate() {
            let r = w.shape.reference_point();
            for x in [wi as f64, r.x, r.y, r.z, w.load.force.x, w.load.force.y, w.load.force.z] {
                put(x);
            }
            let mut wc: Vec<(u32, ContactHistory)> =
                w.contacts.iter().filter(|c| c.active).map(|c| (p.tag[c.slot as usize], c.hist)).collect();
            wc.sort_unstable_by_key(|&(t, _)| t);
            for (t, hist) in wc {
                for x in [t as f64, hist.delta_max, hist.spring.x, hist.spring.y, hist.spring.z] {
                    put(x);
                }
            }
        }
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }
}
