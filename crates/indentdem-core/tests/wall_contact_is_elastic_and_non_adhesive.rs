//! Walls are elastic and non-adhesive (CONTACT-MODEL.md "Walls", SPEC §2.5): a particle
//! of the paper's adhesive material pressed by a plane, an inner cylinder or a sphere wall
//! feels no snap-in and never a tensile normal force; the force rises along the series
//! loading stiffness (1/k_p + 1/k_wall)⁻¹ from zero overlap, falls along the series
//! unloading stiffness (1/k_e + 1/k_wall)⁻¹, is zero once unloaded, and the record is
//! deleted when the gap opens. With damping (the paper's wall, e = 0.3) a bouncing
//! particle is still never pulled by the wall. In every step the load the wall reports is
//! minus the contact forces it exerts. A failure means walls got adhesion (f_ce or k_cp
//! not zeroed), the stiffnesses are not in series, the dashpot made the force tensile, or
//! the wall load is not the reaction of the particle forces.

use indentdem_core::materials::{paper_interaction, paper_wall_material, MaterialTable, WallMaterial};
use indentdem_core::particles::ParticleInit;
use indentdem_core::walls::WallShape;
use indentdem_core::world::{World, WorldConfig};
use indentdem_core::Vec3;

const R: f64 = 0.5e-3;
const K_WALL: f64 = 8e6;

fn world(positions: Vec<Vec3>, mass: f64, velocity: Vec3, gravity: Vec3) -> World {
    let n = positions.len();
    let init = ParticleInit {
        positions,
        radii: vec![R; n],
        masses: vec![mass; n],
        materials: vec![0; n],
        velocities: vec![velocity; n],
        ..Default::default()
    };
    let cfg = WorldConfig {
        domain_lo: Vec3::splat(-20e-3),
        domain_hi: Vec3::splat(20e-3),
        gravity,
        dt: 1e-7,
        skin: 2e-6,
        sort_every: 1,
    };
    let materials = MaterialTable::new(1, &[(0, 0, paper_interaction())]).unwrap();
    World::new(cfg, materials, &init, 5).unwrap()
}

/// One heavy particle (1 kg, so it stays put) and a wall of `shape` 0.2 µm from it,
/// driven at `speed` along `towards` (the direction that closes the gap).
struct Press {
    world: World,
    towards: Vec3,
}

fn press(shape: WallShape, particle: Vec3, towards: Vec3) -> Press {
    let mut world = world(vec![particle], 1.0, Vec3::ZERO, Vec3::ZERO);
    let elastic = WallMaterial { stiffness: K_WALL, restitution: 1.0, mu: 0.0, mu_r: 0.0 };
    world.add_wall("wall", shape, elastic, true).unwrap();
    Press { world, towards }
}

/// (overlap, normal force on the particle, force vector, wall load) after a step.
fn observe(w: &World) -> (f64, f64, Vec3, Vec3) {
    let (x, f) = (w.particles().x[0], w.particles().f[0]);
    let (dist, normal) = w.walls()[0].shape.distance(x);
    (R - dist, f.dot(normal), f, w.walls()[0].load.force)
}

#[test]
fn pressed_particle_follows_the_series_stiffnesses_and_is_never_pulled() {
    let k_pw = 1.0 / (1.0 / 1e5 + 1.0 / K_WALL);
    let k_ew = 1.0 / (1.0 / 1e6 + 1.0 / K_WALL);
    let gap = 0.2e-6;
    let cases = [
        (
            "plane",
            press(WallShape::Plane { point: Vec3::new(0.0, 0.0, -R - gap), normal: Vec3::Z }, Vec3::ZERO, Vec3::Z),
        ),
        (
            "cylinder",
            press(
                WallShape::CylinderInside { center: Vec3::ZERO, radius: 5e-3 },
                Vec3::new(5e-3 - R - gap, 0.0, 0.0),
                -Vec3::X,
            ),
        ),
        (
            "sphere",
            press(
                WallShape::Sphere { center: Vec3::new(0.0, 0.0, 3e-3), radius: 2e-3 },
                Vec3::new(0.0, 0.0, 3e-3 - 2e-3 - R - gap),
                -Vec3::Z,
            ),
        ),
    ];
    for (name, mut c) in cases {
        let speed = 0.01; // 1 nm per step
        let mut samples = Vec::new();
        for (steps, dir) in [(1200, 1.0), (1600, -1.0)] {
            c.world.set_wall_velocity(0, c.towards * (speed * dir)).unwrap();
            for _ in 0..steps {
                c.world.step().unwrap();
                let (delta, f_n, f, load) = observe(&c.world);
                assert_eq!(load, -f, "{name}: the wall load is minus the particle's contact force");
                assert!(f_n >= 0.0, "{name}: tensile wall force {f_n:e} N at overlap {delta:e} m");
                if delta < 0.0 {
                    assert_eq!(f, Vec3::ZERO, "{name}: force across a gap of {:e} m", -delta);
                }
                samples.push((delta, f_n, dir));
            }
        }
        let delta_max = samples.iter().map(|s| s.0).fold(f64::MIN, f64::max);
        assert!(delta_max > 0.9e-6, "{name}: pressed to only {delta_max:e} m");
        let (mut loading, mut unloading) = (0, 0);
        for pair in samples.windows(2) {
            let ((d0, f0, dir0), (d1, f1, dir1)) = (pair[0], pair[1]);
            if dir0 > 0.0 && dir1 > 0.0 && d0 > 0.0 {
                // Loading from zero overlap: no snap-in, f = k_p,w·δ.
                assert!(
                    (f1 - k_pw * d1).abs() <= 1e-9 * k_pw * d1,
                    "{name}: loading f = {f1:e} at δ = {d1:e}, k_p,w·δ = {:e}",
                    k_pw * d1
                );
                loading += 1;
            } else if dir0 < 0.0 && f1 > 0.0 && d1 < d0 {
                let slope = (f0 - f1) / (d0 - d1);
                assert!(
                    (slope - k_ew).abs() <= 1e-6 * k_ew,
                    "{name}: unloading slope {slope:e} N/m, series k_e,w = {k_ew:e}"
                );
                unloading += 1;
            }
        }
        assert!(loading > 500 && unloading > 50, "{name}: {loading} loading and {unloading} unloading samples");
        let first_touch = samples.iter().find(|s| s.0 >= 0.0).unwrap();
        assert!(
            first_touch.1 >= 0.0 && first_touch.1 <= k_pw * first_touch.0 * (1.0 + 1e-9),
            "{name}: snap-in at first touch"
        );
        assert_eq!(c.world.wall_contact_count(), 0, "{name}: the record is deleted once the gap opens");
        assert!(samples.last().unwrap().0 < 0.0);
    }
}

#[test]
fn bouncing_particles_are_never_pulled_by_a_damped_wall() {
    // Five paper particles falling at 0.3–0.5 m/s on the paper's base (e = 0.3), arriving
    // at different times; each touches only the base.
    let mass = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R * R * R;
    let positions = (0..5).map(|k| Vec3::new(k as f64 * 3e-3, 0.0, R + (1.0 + k as f64) * 1e-6)).collect();
    let mut w = world(positions, mass, Vec3::new(0.0, 0.0, -0.3), Vec3::new(0.0, 0.0, -9.81));
    let base = w
        .add_wall("base", WallShape::Plane { point: Vec3::ZERO, normal: Vec3::Z }, paper_wall_material(), true)
        .unwrap();
    let (mut touching_steps, mut max_load) = (0, 0.0f64);
    for step in 0..2000 {
        w.step().unwrap();
        let p = w.particles();
        let mut sum = Vec3::ZERO;
        for s in 0..p.len() {
            assert!(p.f[s].z >= 0.0, "step {step}: particle {} pulled by the base, f = {:?}", p.tag[s], p.f[s]);
            sum += p.f[s];
        }
        let load = w.wall(base).unwrap().load;
        assert!(
            (load.force + sum).length() <= 1e-12 * sum.length(),
            "step {step}: load {:?} vs −Σf {:?}",
            load.force,
            -sum
        );
        touching_steps += (load.contacts > 0) as u32;
        max_load = max_load.max(-load.force.z);
    }
    let p = w.particles();
    assert!(
        touching_steps > 50 && max_load > 1e-3,
        "the particles must hit the base ({touching_steps} steps, {max_load:e} N)"
    );
    for s in 0..p.len() {
        assert!(p.v[s].z > 0.0, "particle {} stuck to the non-adhesive base (v = {:?})", p.tag[s], p.v[s]);
    }
}
