//! The instability guard turns a blow-up into `Error::Instability`, never a panic or a
//! silent NaN: with a time step 50 times the critical step of `World::critical_time_step`,
//! a particle hitting the base or another particle makes `run` stop with an error that names the step (equal to `step_count()` after the error) and the
//! tag of the particle that blew up, and says that the time step is the likely cause. A
//! particle flying out of the domain box stops the run the same way, at the step its
//! centre leaves the box. A failure means the guard misses a blow-up, blames the wrong
//! particle or step, or the run panics.

mod common;

use common::free_spheres;
use indentdem_core::materials::paper_wall_material;
use indentdem_core::walls::WallShape;
use indentdem_core::world::World;
use indentdem_core::{Error, Vec3};

const R: f64 = common::FREE_RADIUS;

/// Unpack an instability, checking the error's own consistency with the world.
fn instability(result: indentdem_core::Result<()>, world: &World) -> (u64, u32, String) {
    match result {
        Err(e @ Error::Instability { .. }) => {
            let text = e.to_string();
            let Error::Instability { step, tag, what, .. } = e else { unreachable!() };
            assert_eq!(step, world.step_count(), "the error's step is the world's step count");
            assert!(
                text.contains(&format!("step {step}")) && text.contains(&format!("particle {tag}")),
                "message: {text}"
            );
            (step, tag, what + " / " + &text)
        }
        other => panic!("expected Error::Instability, got {other:?}"),
    }
}

/// Four particles (tags 0–3) far apart in mid-air, and movers (tags 4, 5) as given.
fn scene(movers: &[(Vec3, Vec3)]) -> World {
    let mut positions: Vec<Vec3> = (0..4).map(|k| Vec3::new(-8e-3 + 2e-3 * k as f64, 6e-3, 5e-3)).collect();
    let mut velocities = vec![Vec3::ZERO; 4];
    for &(x, v) in movers {
        positions.push(x);
        velocities.push(v);
    }
    free_spheres(positions, velocities, Vec3::new(0.0, 0.0, -9.81), Vec3::splat(10e-3))
}

#[test]
fn far_too_large_step_on_a_wall_contact_is_reported_with_step_and_particle() {
    let mut w = scene(&[(Vec3::new(0.0, 0.0, R + 10e-6), Vec3::new(0.0, 0.0, -0.1))]);
    w.add_wall("base", WallShape::Plane { point: Vec3::ZERO, normal: Vec3::Z }, paper_wall_material(), true).unwrap();
    let dt = 50.0 * w.critical_time_step();
    w.set_dt(dt).unwrap();
    let result = w.run(1000);
    let (step, tag, text) = instability(result, &w);
    // With ζ = 50 one bounce multiplies the speed by about 13 (0.1 → 1.3 m/s), below the
    // runaway threshold (half a radius per step); the particle then leaves the box.
    assert_eq!(tag, 4, "the particle on the base blew up: {text}");
    assert!((1..1000).contains(&step), "stopped at step {step}: {text}");
    assert!(text.contains("time step"), "the likely cause is named: {text}");
}

#[test]
fn far_too_large_step_on_a_particle_contact_is_reported_with_step_and_particle() {
    let gap = 10e-6;
    let mut w = scene(&[
        (Vec3::new(-R - gap / 2.0, 0.0, 0.0), Vec3::new(0.1, 0.0, 0.0)),
        (Vec3::new(R + gap / 2.0, 0.0, 0.0), Vec3::new(-0.1, 0.0, 0.0)),
    ]);
    let dt = 50.0 * w.critical_time_step();
    w.set_dt(dt).unwrap();
    let result = w.run(1000);
    let (step, tag, text) = instability(result, &w);
    assert!(tag == 4 || tag == 5, "one of the colliding pair blew up, not particle {tag}: {text}");
    assert!((1..20).contains(&step), "stopped at step {step}: {text}");
}

#[test]
fn particle_leaving_the_domain_box_is_reported_at_the_step_it_leaves() {
    let (x0, v, hi) = (9.9e-3, 3.0, Vec3::splat(10e-3));
    let positions = vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(2e-3, 0.0, 0.0), Vec3::new(x0, -3e-3, 0.0)];
    let velocities = vec![Vec3::ZERO, Vec3::ZERO, Vec3::new(v, 0.0, 0.0)];
    let mut w = free_spheres(positions, velocities, Vec3::ZERO, hi);
    // Replay the drift x ← x + Δt·v (no force acts) to find the step that leaves the box.
    let (mut x, mut leaving) = (x0, 0u64);
    while x <= hi.x {
        x += w.dt() * v;
        leaving += 1;
    }
    let result = w.run(10 * leaving);
    let (step, tag, text) = instability(result, &w);
    assert_eq!(tag, 2, "{text}");
    assert!(text.contains("left the domain"), "{text}");
    assert!(
        step == leaving || step + 1 == leaving,
        "step {step} reported, the centre left the box during step {leaving}: {text}"
    );
    let p = w.particles();
    assert!(p.x[w.slot_of(2).unwrap()].x > hi.x && p.x.iter().all(|x| x.is_finite()));
}
