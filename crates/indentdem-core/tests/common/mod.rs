//! Shared set-up of the whole-world tests: a column of nearly touching spheres in a die
//! (base plane, inner cylinder, a sphere indenter coming down), two particle materials,
//! random velocities and spins, gravity on, a small skin and spatial sorting at every
//! rebuild, so that contacts form and break and the lists are rebuilt and re-sorted
//! within a few hundred steps.
#![allow(dead_code)]

use indentdem_core::contact::ContactHistory;
use indentdem_core::generate::{seeded_rng, uniform};
use indentdem_core::materials::{paper_interaction, paper_wall_material, Interaction, MaterialTable, WallMaterial};
use indentdem_core::particles::ParticleInit;
use indentdem_core::walls::WallShape;
use indentdem_core::world::{World, WorldConfig};
use indentdem_core::Vec3;
use std::collections::BTreeMap;

/// Time step of the whole-world tests [s] (about 0.25 of the critical step).
pub const DT: f64 = 1e-7;
/// Neighbour-list skin [m]: half of it is crossed every few tens of steps.
pub const SKIN: f64 = 2e-6;
/// Largest particle radius [m].
pub const R_MAX: f64 = 0.5e-3;

/// Wall ids of [`column`].
pub const BASE: usize = 0;
pub const DIE: usize = 1;
pub const INDENTER: usize = 2;

/// Two materials: the paper's, a stiffer, stickier one, and a mixed interaction.
pub fn materials() -> MaterialTable {
    let a = paper_interaction();
    let b = Interaction {
        k_e: 2e6,
        k_p: 2e5,
        k_cp: 2e4,
        surface_energy: 3.0,
        restitution: 0.7,
        k_t: 1.5e6,
        mu_r: 0.05,
        ..a
    };
    let ab = Interaction { k_e: 1.5e6, k_p: 1.5e5, surface_energy: 1.0, mu: 0.3, ..a };
    MaterialTable::new(2, &[(0, 0, a), (0, 1, ab), (1, 1, b)]).expect("valid materials")
}

/// `n` spheres (radii 0.495–0.5 mm, density 2500 kg/m³, random material) on a jittered
/// cubic lattice with gaps of 1–12 µm (1–7 µm to the walls), in a die sized for about
/// `n / 9` per layer, moving at 0.05–0.3 m/s in random directions and spinning at up to
/// 200 rad/s.
pub fn column(n: usize, seed: u64) -> World {
    column_sorted_every(n, seed, 1)
}

/// [`column`] with the slots re-sorted at every `sort_every`-th list build (0: never, so
/// that they stay in the order of the layers they were placed in).
pub fn column_sorted_every(n: usize, seed: u64, sort_every: u32) -> World {
    let mut rng = seeded_rng(seed);
    let mut u = move || uniform(&mut rng);
    let spacing = 2.0 * R_MAX + 2e-6;
    let nominal = spacing * (n as f64 / 9.0 / std::f64::consts::PI).sqrt();
    let m = (nominal / spacing).ceil() as i64;
    let mut sites = Vec::new();
    for iy in -m..=m {
        for ix in -m..=m {
            let (x, y) = (ix as f64 * spacing, iy as f64 * spacing);
            if (x * x + y * y).sqrt() <= nominal {
                sites.push((x, y));
            }
        }
    }
    let die_radius = sites.iter().map(|&(x, y)| (x * x + y * y).sqrt()).fold(0.0, f64::max) + R_MAX + 2e-6;
    let mut init = ParticleInit::default();
    'fill: for layer in 0.. {
        let z = R_MAX + 2e-6 + layer as f64 * spacing;
        for &(x, y) in &sites {
            if init.positions.len() == n {
                break 'fill;
            }
            let mut jitter = || (2.0 * u() - 1.0) * 0.5e-6;
            init.positions.push(Vec3::new(x + jitter(), y + jitter(), z + jitter()));
            let r = R_MAX - 5e-6 * u();
            init.radii.push(r);
            init.masses.push(2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r);
            init.materials.push((u() < 0.5) as u32);
            let dir = Vec3::new(2.0 * u() - 1.0, 2.0 * u() - 1.0, 2.0 * u() - 1.0).normalize_or(Vec3::X);
            init.velocities.push(dir * (0.05 + 0.25 * u()));
            init.angular_velocities.push(Vec3::new(2.0 * u() - 1.0, 2.0 * u() - 1.0, 2.0 * u() - 1.0) * 115.0);
        }
    }
    // The indenter starts 2 µm above the highest particle, nearly on its axis.
    let highest = init.positions.iter().cloned().fold(Vec3::ZERO, |a, b| if b.z > a.z { b } else { a });
    let indenter_radius = 2e-3;
    let indenter = highest + Vec3::new(20e-6, -10e-6, R_MAX + indenter_radius + 2e-6);
    let margin = Vec3::splat(1e-3);
    let cfg = WorldConfig {
        domain_lo: Vec3::new(-die_radius, -die_radius, 0.0) - margin,
        domain_hi: Vec3::new(die_radius, die_radius, indenter.z + indenter_radius) + margin,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        dt: DT,
        skin: SKIN,
        sort_every,
    };
    let mut world = World::new(cfg, materials(), &init, seed).expect("valid column");
    let wall = paper_wall_material();
    let rough = WallMaterial { mu: 0.2, mu_r: 0.01, ..wall };
    world.add_wall("base", WallShape::Plane { point: Vec3::ZERO, normal: Vec3::Z }, wall, true).unwrap();
    world.add_wall("die", WallShape::CylinderInside { center: Vec3::ZERO, radius: die_radius }, rough, true).unwrap();
    let indenter_id = world
        .add_wall(
            "indenter",
            WallShape::Sphere { center: indenter, radius: indenter_radius },
            WallMaterial { mu: 0.1, ..wall },
            true,
        )
        .unwrap();
    world.set_wall_velocity(indenter_id, Vec3::new(0.0, 0.0, -0.2)).unwrap();
    world
}

/// Radius of the spheres of [`free_spheres`] [m].
pub const FREE_RADIUS: f64 = 0.5e-3;

/// Spheres of radius [`FREE_RADIUS`] (density 2500 kg/m³, the paper's interaction, no
/// walls) at `positions` [m] moving at `velocities` [m/s], in the domain box from −10 mm
/// to `hi` [m], with Δt = 1e-7 s and a 2 µm skin.
pub fn free_spheres(positions: Vec<Vec3>, velocities: Vec<Vec3>, gravity: Vec3, hi: Vec3) -> World {
    let n = positions.len();
    let r = FREE_RADIUS;
    let mass = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let init = ParticleInit {
        positions,
        velocities,
        radii: vec![r; n],
        masses: vec![mass; n],
        materials: vec![0; n],
        ..Default::default()
    };
    let cfg =
        WorldConfig { domain_lo: Vec3::splat(-10e-3), domain_hi: hi, gravity, dt: 1e-7, skin: 2e-6, sort_every: 1 };
    let materials = MaterialTable::new(1, &[(0, 0, paper_interaction())]).unwrap();
    World::new(cfg, materials, &init, 9).unwrap()
}

/// Particle–particle contact histories keyed by (lower tag, higher tag), spring seen from
/// the lower tag.
pub fn pair_histories(world: &World) -> BTreeMap<(u32, u32), ContactHistory> {
    let tag = &world.particles().tag;
    world
        .pair_list()
        .contacts()
        .map(|(_, p, &h)| {
            let (a, b) = (tag[p.i as usize], tag[p.j as usize]);
            let mut h = h;
            if a > b {
                h.spring = -h.spring;
            }
            ((a.min(b), a.max(b)), h)
        })
        .collect()
}

/// Particle–wall contact histories keyed by (wall id, tag).
pub fn wall_histories(world: &World) -> BTreeMap<(usize, u32), ContactHistory> {
    let tag = &world.particles().tag;
    let mut out = BTreeMap::new();
    for (w, wall) in world.walls().iter().enumerate() {
        for c in wall.contacts().iter().filter(|c| c.active) {
            out.insert((w, tag[c.slot as usize]), c.hist);
        }
    }
    out
}

/// A unique path in the temporary directory.
pub fn temp_path(name: &str) -> std::path::PathBuf {
    use std::sync::atomic::{AtomicU32, Ordering};
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    std::env::temp_dir().join(format!("indentdem-test-{}-{nanos}-{k}-{name}", std::process::id()))
}
