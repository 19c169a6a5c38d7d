//! Contact histories (δ_max and the tangential spring, of particle pairs and of particle–
//! wall contacts) survive neighbour-list rebuilds and spatial re-sorting of the particle
//! slots. Set-up: an adhesive pair stuck together and sliding on each other while both fly
//! at 15 m/s, from a start position (searched for, so the test does not depend on how the
//! sort orders space) where re-sorting swaps the pair's slots, and a third particle sliding
//! on a rough base plane. One world is forced to rebuild and re-sort every step
//! (`translate_wall` of a disabled wall by zero sets the rebuild flag); its twin has a skin
//! so large it never rebuilds. Each particle has at most one particle contact, so the two
//! must agree exactly, every step. Also, read through `pair_list()` and `walls()` by
//! particle tags, the histories right before and right after a forced rebuild are the
//! same. A failure means a history was dropped, reset, attached to the wrong pair, or its
//! spring lost its sign when the slots of its two particles swapped. The last test checks
//! that `state_digest` hashes such equal states equally.
mod common;

use indentdem_core::materials::{paper_interaction, paper_wall_material, MaterialTable, WallMaterial};
use indentdem_core::particles::ParticleInit;
use indentdem_core::walls::WallShape;
use indentdem_core::world::{World, WorldConfig};
use indentdem_core::Vec3;

const R: f64 = 0.5e-3;
const MM: f64 = 1e-3;
/// Particle tags of the set-up.
const A: u32 = 0;
const B: u32 = 1;
const SLIDER: u32 = 2;
/// Wall ids.
const BASE: usize = 0;
const DUMMY: usize = 1;
const STEPS: usize = 1000;

/// The pair flies along `heading` at 15 m/s with its line of centres along `axis`; B
/// starts 50 nm behind A, catches up at 0.02 m/s and slides on it at 0.05 m/s. `start` is
/// A's initial position.
fn build(skin: f64, start: Vec3) -> World {
    let heading = Vec3::new(1.0, 0.3, 0.5).normalize();
    let axis = Vec3::new(1.0, -0.6, 0.8).normalize();
    let slide = axis.cross(Vec3::Z).normalize();
    let mass = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R * R * R;
    let init = ParticleInit {
        positions: vec![
            start,                                    // A
            start - axis * (2.0 * R + 50e-9),         // B, 50 nm behind A
            Vec3::new(8.0 * MM, 8.0 * MM, R + 50e-9), // 50 nm above the base
        ],
        radii: vec![R; 3],
        masses: vec![mass; 3],
        materials: vec![0; 3],
        velocities: vec![heading * 15.0, heading * 15.0 + axis * 0.02 + slide * 0.05, Vec3::new(0.1, 0.0, -0.02)],
        angular_velocities: vec![Vec3::new(0.0, 0.0, 50.0), Vec3::ZERO, Vec3::new(30.0, 0.0, 0.0)],
        ..Default::default()
    };
    let cfg = WorldConfig {
        domain_lo: Vec3::ZERO,
        domain_hi: Vec3::splat(10.0 * MM),
        gravity: Vec3::ZERO,
        dt: 1e-7,
        skin,
        sort_every: 1,
    };
    let materials = MaterialTable::new(1, &[(0, 0, paper_interaction())]).unwrap();
    let mut w = World::new(cfg, materials, &init, 1).unwrap();
    let rough = WallMaterial { mu: 0.3, ..paper_wall_material() };
    w.add_wall("base", WallShape::Plane { point: Vec3::ZERO, normal: Vec3::Z }, rough, true).unwrap();
    let far = WallShape::Plane { point: Vec3::splat(9.9 * MM), normal: -Vec3::X };
    w.add_wall("dummy", far, paper_wall_material(), false).unwrap();
    w
}

/// Whether A sits in a lower slot than B.
fn a_first(w: &World) -> bool {
    w.slot_of(A).unwrap() < w.slot_of(B).unwrap()
}

/// A start position from which re-sorting (at a rebuild every step) swaps the slots of A
/// and B while they are in contact, found by trying start positions rather than assuming
/// how the sort orders space.
fn start_that_swaps_the_pair() -> Vec3 {
    for k in 0..60 {
        let start = Vec3::new(2.0 * MM, 2.5 * MM, 2.0 * MM) + Vec3::new(0.37, 0.23, 0.29) * (k as f64 * 0.05 * MM);
        let mut w = build(2e-6, start);
        let mut first = None;
        for _ in 0..STEPS {
            force_rebuild(&mut w);
            w.step().unwrap();
            if common::pair_histories(&w).contains_key(&(A, B)) {
                match first {
                    None => first = Some(a_first(&w)),
                    Some(f) if f != a_first(&w) => return start,
                    _ => {}
                }
            }
        }
    }
    panic!("no start position makes re-sorting swap the slots of the pair: the test cannot exercise it");
}

fn force_rebuild(w: &mut World) {
    w.translate_wall(DUMMY, Vec3::ZERO).unwrap();
}

/// Every particle's state by tag (x, v, ω, f, τ) and the wall loads, as numbers compared
/// with `==` (so +0.0 equals −0.0, unlike the bits hashed by `state_digest`).
fn state(w: &World) -> Vec<f64> {
    let p = w.particles();
    let mut out = Vec::new();
    for tag in 0..p.len() as u32 {
        let s = w.slot_of(tag).unwrap();
        for v in [p.x[s], p.v[s], p.omega[s], p.f[s], p.torque[s]] {
            out.extend(v.to_array());
        }
    }
    for wall in w.walls() {
        out.extend(wall.load.force.to_array());
        out.extend(wall.load.torque.to_array());
    }
    out
}

fn overlap(w: &World, a: u32, b: u32) -> f64 {
    let p = w.particles();
    let (i, j) = (w.slot_of(a).unwrap(), w.slot_of(b).unwrap());
    p.radius[i] + p.radius[j] - p.x[i].distance(p.x[j])
}

#[test]
fn forced_rebuilds_and_resorting_every_step_change_nothing() {
    let start = start_that_swaps_the_pair();
    let mut twin = build(4.0 * MM, start); // moves 1.5 mm in 1000 steps, less than half the skin: no rebuild
    let mut forced = build(2e-6, start);
    let (twin_start, forced_start) = (twin.rebuild_count(), forced.rebuild_count());
    let mut order = a_first(&forced);
    let (mut swaps, mut pair_seen, mut wall_seen) = (0, false, false);
    for step in 1..=STEPS {
        force_rebuild(&mut forced);
        twin.step().unwrap();
        forced.step().unwrap();
        let (hp, hw) = (common::pair_histories(&forced), common::wall_histories(&forced));
        assert_eq!(hp, common::pair_histories(&twin), "step {step}: pair histories differ");
        assert_eq!(hw, common::wall_histories(&twin), "step {step}: wall histories differ");
        assert_eq!(state(&forced), state(&twin), "step {step}: particle states or wall loads differ");
        if a_first(&forced) != order {
            swaps += 1;
            order = a_first(&forced);
        }
        if let Some(h) = hp.get(&(A, B)) {
            pair_seen |= h.delta_max > overlap(&forced, A, B) && h.spring.length() > 0.0;
        }
        if let Some(h) = hw.get(&(BASE, SLIDER)) {
            wall_seen |= h.delta_max > 0.0 && h.spring.length() > 0.0;
        }
    }
    assert_eq!(forced.rebuild_count() - forced_start, STEPS as u64, "a rebuild every step");
    println!(
        "start {start:?}: twin rebuilt {} times, A and B swapped slots {swaps} times",
        twin.rebuild_count() - twin_start
    );
    assert!(twin.rebuild_count() - twin_start <= 1, "the twin must not rebuild during the run");
    assert!(pair_seen, "the pair never held an unloaded history with a spring");
    assert!(wall_seen, "the wall contact never held a history with a spring");
    assert!(common::pair_histories(&forced).contains_key(&(A, B)), "the adhesive pair stays together");
}

#[test]
fn history_read_by_tags_is_the_same_before_and_after_a_forced_rebuild() {
    let mut w = build(2e-6, start_that_swaps_the_pair());
    let mut checked = (0, 0);
    for _ in 0..40 {
        w.run(10).unwrap();
        let (pairs, walls) = (common::pair_histories(&w), common::wall_histories(&w));
        let rebuilds = w.rebuild_count();
        // A step of 1e-30 s moves nothing (far below one ulp of the positions), so the
        // step's own update leaves δ_max as it is and the spring the same to round-off.
        w.set_dt(1e-30).unwrap();
        force_rebuild(&mut w);
        w.step().unwrap();
        w.set_dt(1e-7).unwrap();
        assert_eq!(w.rebuild_count(), rebuilds + 1);
        let (pairs_after, walls_after) = (common::pair_histories(&w), common::wall_histories(&w));
        assert!(pairs_after.keys().eq(pairs.keys()) && walls_after.keys().eq(walls.keys()), "contacts lost or gained");
        for (key, h) in pairs
            .iter()
            .map(|(k, h)| (format!("pair {k:?}"), (h, pairs_after[k])))
            .chain(walls.iter().map(|(k, h)| (format!("wall contact {k:?}"), (h, walls_after[k]))))
        {
            let (before, after) = h;
            assert_eq!(after.delta_max, before.delta_max, "{key}: δ_max changed at a rebuild");
            assert!(
                (after.spring - before.spring).length() <= 1e-9 * before.spring.length(),
                "{key}: spring {:?} → {:?}",
                before.spring,
                after.spring
            );
        }
        if let Some(h) = pairs.get(&(A, B)) {
            if h.delta_max > overlap(&w, A, B) && h.spring.length() > 0.0 {
                checked.0 += 1;
            }
        }
        if walls.get(&(BASE, SLIDER)).is_some_and(|h| h.spring.length() > 0.0) {
            checked.1 += 1;
        }
    }
    assert!(checked.0 >= 10 && checked.1 >= 1, "histories worth checking: {checked:?} (pair, wall)");
}

/// Two particles sliding in the x–y plane (line of centres along (3, −4, 0)/5, every z
/// component of the state exactly zero), in a domain box shifted by `shift`, which changes
/// nothing but how the box is cut into cells and so how the slots are sorted.
fn flat_pair(shift: f64) -> World {
    let mass = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R * R * R;
    let (axis, slide) = (Vec3::new(0.6, -0.8, 0.0), Vec3::new(0.8, 0.6, 0.0));
    let a = Vec3::new(5.0 * MM, 5.0 * MM, 5.0 * MM);
    let init = ParticleInit {
        positions: vec![a, a - axis * (2.0 * R + 50e-9)],
        velocities: vec![Vec3::ZERO, axis * 0.02 + slide * 0.05],
        radii: vec![R; 2],
        masses: vec![mass; 2],
        materials: vec![0; 2],
        ..Default::default()
    };
    let cfg = WorldConfig {
        domain_lo: Vec3::splat(-shift),
        domain_hi: Vec3::splat(10.0 * MM),
        gravity: Vec3::ZERO,
        dt: 1e-7,
        skin: 2e-6,
        sort_every: 1,
    };
    World::new(cfg, MaterialTable::new(1, &[(0, 0, paper_interaction())]).unwrap(), &init, 1).unwrap()
}

/// The digest claims a canonical form (id order, springs seen from the lower id), so two
/// worlds equal in every number must hash equal, whatever their slot order. Here the
/// spring's z component is zero; negating +0.0 to express it from the lower id gives −0.0,
/// whose bits differ.
#[test]
fn state_digest_does_not_depend_on_the_slot_order() {
    let mut one = flat_pair(0.0);
    let mut other = (1..40)
        .map(|k| flat_pair(k as f64 * 0.1 * MM))
        .find(|w| a_first(w) != a_first(&one))
        .expect("some shift of the domain box sorts the two particles the other way");
    for step in 1..=100 {
        one.step().unwrap();
        other.step().unwrap();
        assert_eq!(state(&one), state(&other), "step {step}: the slot order changed the physics");
        assert_eq!(common::pair_histories(&one), common::pair_histories(&other));
        assert_eq!(one.state_digest(), other.state_digest(), "step {step}: equal states, different digests");
    }
    assert!(common::pair_histories(&one).contains_key(&(A, B)), "the pair must be in contact");
}
