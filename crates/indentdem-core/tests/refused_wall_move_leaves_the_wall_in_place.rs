//! A wall move that `translate_wall` refuses (because the wall would penetrate a
//! particle) changes nothing: the call returns `Error::ParticleInsideWall`, the wall is
//! where it was, and the run continues as if the call had not been made. A failure means
//! an error left the world half-changed: the wall moved into the particle while the
//! caller was told the move was refused (and without the neighbour-list rebuild a move
//! needs).

use indentdem_core::materials::{paper_interaction, paper_wall_material, MaterialTable};
use indentdem_core::particles::ParticleInit;
use indentdem_core::walls::WallShape;
use indentdem_core::world::{World, WorldConfig};
use indentdem_core::{Error, Vec3};

fn world() -> World {
    let r = 0.5e-3;
    let init = ParticleInit {
        positions: vec![Vec3::new(0.0, 0.0, r + 1e-6)],
        radii: vec![r],
        masses: vec![1.3e-6],
        materials: vec![0],
        ..Default::default()
    };
    let cfg = WorldConfig {
        domain_lo: Vec3::splat(-5e-3),
        domain_hi: Vec3::splat(5e-3),
        gravity: Vec3::new(0.0, 0.0, -9.81),
        dt: 1e-7,
        skin: 2e-6,
        sort_every: 1,
    };
    let mut w = World::new(cfg, MaterialTable::new(1, &[(0, 0, paper_interaction())]).unwrap(), &init, 1).unwrap();
    w.add_wall("base", WallShape::Plane { point: Vec3::ZERO, normal: Vec3::Z }, paper_wall_material(), true).unwrap();
    w
}

#[test]
fn refused_translate_wall_leaves_the_wall_where_it_was() {
    let mut w = world();
    let mut untouched = world();
    let before = w.wall(0).unwrap().shape;
    // Lifting the base by 10 µm would push it 9 µm into the particle.
    match w.translate_wall(0, Vec3::new(0.0, 0.0, 10e-6)) {
        Err(Error::ParticleInsideWall { tag: 0, .. }) => {}
        other => panic!("expected ParticleInsideWall for particle 0, got {other:?}"),
    }
    assert_eq!(w.wall(0).unwrap().shape, before, "the refused move still moved the wall");
    w.run(200).unwrap();
    untouched.run(200).unwrap();
    assert_eq!(w.state_digest(), untouched.state_digest(), "a refused move changed the run");
}
