//! The bin stress of SPEC §4 (paper Eq 9), σ_ij = −(1/V) Σ_p Σ_c (x^c − x^p)_i F^c_j, on
//! stacks at rest where the contact forces are known from statics: a sphere on the base
//! carries its weight, the lower of two stacked spheres carries both weights from below
//! and the upper one's from above. Compression must come out positive, the off-diagonal
//! terms zero, and particles outside the bin must not count. A wrong sign, a wrong branch
//! vector, a missing wall contact or a missing 1/V would break it.

use indentdem_core::materials::{paper_interaction, paper_wall_material, MaterialTable};
use indentdem_core::particles::ParticleInit;
use indentdem_core::walls::WallShape;
use indentdem_core::world::{World, WorldConfig};
use indentdem_core::Vec3;

const R: f64 = 0.5e-3;
const G: f64 = 9.81;

fn stack(n: usize) -> World {
    let cfg = WorldConfig {
        domain_lo: Vec3::new(-0.01, -0.01, -0.001),
        domain_hi: Vec3::new(0.01, 0.01, 0.02),
        gravity: Vec3::new(0.0, 0.0, -G),
        dt: 1e-7,
        skin: 1e-4,
        sort_every: 1,
    };
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R * R * R;
    // A stack on the axis, plus one sphere far to the side that must not count.
    let mut positions: Vec<Vec3> = (0..n).map(|k| Vec3::new(0.0, 0.0, R + 1e-9 + 2.0 * R * k as f64)).collect();
    positions.push(Vec3::new(5e-3, 0.0, R + 1e-9));
    let count = positions.len();
    let init = ParticleInit {
        positions,
        radii: vec![R; count],
        masses: vec![m; count],
        materials: vec![0; count],
        ..Default::default()
    };
    let table = MaterialTable::new(1, &[(0, 0, paper_interaction())]).unwrap();
    let mut world = World::new(cfg, table, &init, 1).unwrap();
    let plane = WallShape::Plane { point: Vec3::ZERO, normal: Vec3::Z };
    world.add_wall("base", plane, paper_wall_material(), true).unwrap();
    world.run(40_000).unwrap(); // 4 ms: at rest
    let vmax = world.particles().max_speed();
    assert!(vmax < 1e-7, "not at rest: v_max = {vmax:e} m/s");
    world
}

fn mass() -> f64 {
    2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R * R * R
}

#[test]
fn a_sphere_on_the_base_is_compressed_by_its_weight() {
    let world = stack(1);
    let size = Vec3::new(2e-3, 2e-3, 2e-3);
    let s = world.bin_stress(Vec3::new(0.0, 0.0, R), size).unwrap();
    assert_eq!(s.n_particles, 1);
    let v = size.x * size.y * size.z;
    // One contact, with the base, force m·g upwards at r below the centre (δ ≪ r).
    let expected = R * mass() * G / v;
    assert!((s.sigma[2][2] - expected).abs() < 1e-5 * expected, "σ_zz = {} Pa, expected {expected} Pa", s.sigma[2][2]);
    for (i, j) in [(0, 0), (1, 1), (0, 1), (0, 2), (1, 2), (2, 0), (2, 1)] {
        assert!(s.sigma[i][j].abs() < 1e-9 * expected, "σ_{i}{j} = {}", s.sigma[i][j]);
    }
}

#[test]
fn the_lower_of_two_stacked_spheres_carries_both_weights() {
    let world = stack(2);
    let size = Vec3::new(2e-3, 2e-3, 1.5e-3);
    let s = world.bin_stress(Vec3::new(0.0, 0.0, R), size).unwrap(); // holds the lower sphere only
    assert_eq!(s.n_particles, 1);
    let v = size.x * size.y * size.z;
    // From below: 2·m·g at r below the centre; from above: −m·g at r above it (the net
    // force of the cohesive contact, whatever its branch). Both compress: 3·r·m·g / V.
    let expected = 3.0 * R * mass() * G / v;
    assert!((s.sigma[2][2] - expected).abs() < 1e-4 * expected, "σ_zz = {} Pa, expected {expected} Pa", s.sigma[2][2]);
    // A bin around both: each contributes; the shared contact counts once per side.
    let both = world.bin_stress(Vec3::new(0.0, 0.0, 2.0 * R), Vec3::new(2e-3, 2e-3, 4e-3)).unwrap();
    assert_eq!(both.n_particles, 2);
    let expected_both = (3.0 + 1.0) * R * mass() * G / (2e-3 * 2e-3 * 4e-3);
    assert!((both.sigma[2][2] - expected_both).abs() < 1e-4 * expected_both);
    // A bin with no particle has no stress.
    let empty = world.bin_stress(Vec3::new(0.0, 0.0, 8e-3), size).unwrap();
    assert_eq!(empty.n_particles, 0);
    assert_eq!(empty.sigma, [[0.0; 3]; 3]);
}
