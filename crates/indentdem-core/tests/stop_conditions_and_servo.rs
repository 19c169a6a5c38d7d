//! Stop conditions and the piston servo (`stop` and `walls::servo` modules).
//!
//! `World::run_until` tests its conditions before every step: a condition that already
//! holds takes no step, the first met condition (in slice order) is reported, and with no
//! condition it takes exactly `max_steps` steps. `WallAtOrBelow` and `WallTouched` end a
//! run at the first step at which they hold (not one step late, not one early). A
//! `PistonServo` loads a small bed to its target mean force, unloads it and stops; the same
//! servo run cut into many short `run_until` calls with a checkpoint round trip in the
//! middle of loading ends at the same step with bitwise the same state. `user_state`
//! survives a checkpoint. Invalid conditions and servo parameters are refused with an
//! error that names the field, before any step is taken.

mod common;

use indentdem_core::generate::{seeded_rng, uniform};
use indentdem_core::materials::{paper_interaction, paper_wall_material, MaterialTable};
use indentdem_core::particles::ParticleInit;
use indentdem_core::stop::{RunOutcome, StopCondition};
use indentdem_core::walls::{PistonServo, ServoPhase, WallShape};
use indentdem_core::world::{WallId, World, WorldConfig};
use indentdem_core::{Error, Vec3};

/// Particle radius [m].
const R: f64 = 0.5e-3;
/// Time step [s] (about 0.1 of the critical step of the paper's stiffnesses).
const DT: f64 = 1e-7;
/// Neighbour-list skin [m].
const SKIN: f64 = 2e-6;

fn mass(r: f64) -> f64 {
    2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

fn one_material() -> MaterialTable {
    MaterialTable::new(1, &[(0, 0, paper_interaction())]).expect("valid materials")
}

/// One particle at rest, 1 µm above a base plane (wall 0), gravity off: nothing moves
/// unless a wall pushes it.
fn one_particle_world() -> World {
    let init = ParticleInit {
        positions: vec![Vec3::new(0.0, 0.0, R + 1e-6)],
        radii: vec![R],
        masses: vec![mass(R)],
        materials: vec![0],
        ..Default::default()
    };
    let cfg = WorldConfig {
        domain_lo: Vec3::new(-6e-3, -6e-3, -1e-3),
        domain_hi: Vec3::new(6e-3, 6e-3, 10e-3),
        gravity: Vec3::ZERO,
        dt: DT,
        skin: SKIN,
        sort_every: 1,
    };
    let mut w = World::new(cfg, one_material(), &init, 1).expect("valid world");
    w.add_wall("base", WallShape::Plane { point: Vec3::ZERO, normal: Vec3::Z }, paper_wall_material(), true).unwrap();
    w
}

/// Gap between a wall and the particle of [`one_particle_world`] [m] (negative: overlap).
fn gap_to(w: &World, id: WallId) -> f64 {
    let p = w.particles();
    w.wall(id).unwrap().shape.distance(p.x[0]).0 - p.radius[0]
}

/// Servo of the bed tests: slow enough that the mean force overshoots its target little.
const SERVO_SPEED: f64 = 0.02;
const TARGET_FORCE: f64 = 0.2;
const WINDOW: u32 = 100;
const SERVO_MAX_STEPS: u64 = 200_000;

/// 21 equal spheres (three layers of a centred hexagon of 7, 2 µm gaps, jittered by up to
/// 0.3 µm) at rest in a die on a base, gravity off, with a plane piston (normal −z) 2 µm
/// above the top, driven by a [`PistonServo`]. Returns the world and the piston's id.
fn servo_bed() -> (World, WallId) {
    let gap = 2e-6;
    let s = 2.0 * R + gap;
    let mut sites = vec![(0.0, 0.0)];
    for k in 0..6 {
        let a = k as f64 * std::f64::consts::FRAC_PI_3;
        sites.push((s * a.cos(), s * a.sin()));
    }
    let mut rng = seeded_rng(11);
    let mut init = ParticleInit::default();
    for layer in 0..3 {
        let z = R + gap + layer as f64 * s;
        for &(x, y) in &sites {
            let mut j = || (2.0 * uniform(&mut rng) - 1.0) * 0.3e-6;
            init.positions.push(Vec3::new(x + j(), y + j(), z + j()));
            init.radii.push(R);
            init.masses.push(mass(R));
            init.materials.push(0);
        }
    }
    let top = init.positions.iter().map(|x| x.z).fold(f64::NEG_INFINITY, f64::max) + R;
    let die_radius = s + R + gap;
    let margin = 1e-3;
    let cfg = WorldConfig {
        domain_lo: Vec3::new(-die_radius - margin, -die_radius - margin, -margin),
        domain_hi: Vec3::new(die_radius + margin, die_radius + margin, top + 3e-3),
        gravity: Vec3::ZERO,
        dt: DT,
        skin: SKIN,
        sort_every: 1,
    };
    let mut w = World::new(cfg, one_material(), &init, 5).expect("valid bed");
    let wall = paper_wall_material();
    w.add_wall("base", WallShape::Plane { point: Vec3::ZERO, normal: Vec3::Z }, wall, true).unwrap();
    w.add_wall("die", WallShape::CylinderInside { center: Vec3::ZERO, radius: die_radius }, wall, true).unwrap();
    let piston = w
        .add_wall("piston", WallShape::Plane { point: Vec3::new(0.0, 0.0, top + gap), normal: -Vec3::Z }, wall, true)
        .unwrap();
    w.set_wall_servo(piston, PistonServo::new(SERVO_SPEED, TARGET_FORCE, WINDOW).unwrap()).unwrap();
    (w, piston)
}

fn servo_of(w: &World, id: WallId) -> &PistonServo {
    w.wall(id).unwrap().servo.as_ref().expect("the wall has a servo")
}

fn piston_z(w: &World, id: WallId) -> f64 {
    w.wall(id).unwrap().shape.reference_point().z
}

fn assert_invalid(r: indentdem_core::Result<impl std::fmt::Debug>, field: &str) {
    match r {
        Err(e @ Error::InvalidParameter { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains(field), "the message must name '{field}': {msg}");
        }
        Err(other) => panic!("expected an invalid-parameter error naming '{field}', got {other:?}"),
        Ok(v) => panic!("expected an error naming '{field}', got Ok({v:?})"),
    }
}

#[test]
fn run_until_takes_no_step_when_a_condition_already_holds() {
    let mut w = one_particle_world();
    let far_below = StopCondition::WallAtOrBelow { wall: 0, z: -1.0 };
    let at_rest = StopCondition::AtRest { ke_per_particle: 1e-30, max_speed: 1e-12 };
    let touched = StopCondition::WallTouched(0);
    let digest = w.state_digest();
    // The particle is at rest (and the base untouched): AtRest holds before any step.
    let out = w.run_until(1000, &[far_below, touched, at_rest, at_rest]).unwrap();
    assert_eq!(out, RunOutcome { steps: 0, stopped_by: Some(2) }, "the first met condition, at once");
    assert_eq!(w.step_count(), 0);
    assert_eq!(w.state_digest(), digest, "no step may be taken");
    let out = w.run_until(0, &[far_below]).unwrap();
    assert_eq!(out, RunOutcome { steps: 0, stopped_by: None }, "max_steps = 0 takes no step");

    // No condition: exactly max_steps steps.
    let out = w.run_until(37, &[]).unwrap();
    assert_eq!(out, RunOutcome { steps: 37, stopped_by: None });
    assert_eq!(w.step_count(), 37);
    let out = w.run_until(5, &[far_below, touched]).unwrap();
    assert_eq!(out, RunOutcome { steps: 5, stopped_by: None }, "conditions that never hold");
    assert_eq!(w.step_count(), 42);
    assert!((w.time() - 42.0 * DT).abs() < 1e-12 * DT * 42.0);
}

#[test]
fn wall_at_or_below_stops_at_the_first_step_at_or_below_the_height() {
    let build = || {
        let mut w = one_particle_world();
        // A sphere far from the particle (3.5 mm away sideways), coming down at 0.1 m/s.
        let shape = WallShape::Sphere { center: Vec3::new(3.5e-3, 0.0, 5e-3), radius: 1e-3 };
        let id = w.add_wall("indenter", shape, paper_wall_material(), true).unwrap();
        w.set_wall_velocity(id, Vec3::new(0.0, 0.0, -0.1)).unwrap();
        (w, id)
    };
    let speed = 0.1;
    // Half-way between two steps (1e-8 m per step): 12_346 steps.
    let target = 5e-3 - 12_345.5 * speed * DT;
    let stop = [StopCondition::WallAtOrBelow { wall: 1, z: target }];
    let (mut w, id) = build();
    assert_eq!(id, 1);
    let out = w.run_until(1_000_000, &stop).unwrap();
    let z = piston_z(&w, id);
    assert_eq!(out, RunOutcome { steps: 12_346, stopped_by: Some(0) });
    assert!(z <= target, "stopped above the height: z = {z:e}, target {target:e}");
    assert!(z + speed * DT > target, "not the first step at or below: z = {z:e}, target {target:e}");

    // The same in chunks of 1000 steps: the same step, bitwise the same state.
    let (mut chunked, _) = build();
    let mut total = 0;
    loop {
        let out = chunked.run_until(1000, &stop).unwrap();
        total += out.steps;
        if out.stopped_by.is_some() {
            break;
        }
        assert_eq!(out.steps, 1000);
    }
    assert_eq!(total, 12_346);
    assert_eq!(chunked.state_digest(), w.state_digest());
    // Once there, it stays met: no further step.
    assert_eq!(chunked.run_until(10, &stop).unwrap(), RunOutcome { steps: 0, stopped_by: Some(0) });
}

#[test]
fn wall_touched_fires_on_the_first_contact() {
    let mut w = one_particle_world();
    // A 2 mm indenter, slightly off axis, 2.345 µm above the particle (more than the skin,
    // so the particle is not yet one of its contact candidates), coming down at 0.1 m/s.
    let top = w.particles().x[0] + Vec3::new(0.0, 0.0, R);
    let center = top + Vec3::new(20e-6, -10e-6, 2e-3 + 2.345e-6);
    let id = w.add_wall("indenter", WallShape::Sphere { center, radius: 2e-3 }, paper_wall_material(), true).unwrap();
    w.set_wall_velocity(id, Vec3::new(0.0, 0.0, -0.1)).unwrap();
    assert!(gap_to(&w, id) > SKIN);
    let before = w.to_checkpoint_bytes();
    let stop = [StopCondition::WallTouched(id)];

    let out = w.run_until(100_000, &stop).unwrap();
    assert_eq!(out.stopped_by, Some(0));
    let k = out.steps;
    assert!(k > 200 && k < 260, "about 235 steps to close the gap, took {k}");
    assert!(w.wall(id).unwrap().load.contacts > 0);
    assert!(gap_to(&w, id) <= 0.0, "touching at the stop");
    assert_eq!(w.wall(0).unwrap().load.contacts, 0, "the base is not touched");

    // Replay from the checkpoint: one step earlier there was no contact.
    let mut replay = World::from_checkpoint_bytes(&before).unwrap();
    let out = replay.run_until(k - 1, &stop).unwrap();
    assert_eq!(out, RunOutcome { steps: k - 1, stopped_by: None });
    assert_eq!(replay.wall(id).unwrap().load.contacts, 0, "a contact one step before the stop");
    assert!(gap_to(&replay, id) > 0.0);
    replay.step().unwrap();
    assert!(replay.wall(id).unwrap().load.contacts > 0);
    assert_eq!(replay.state_digest(), w.state_digest());
}

#[test]
fn piston_servo_loads_to_the_target_then_unloads_and_stops() {
    let (mut w, piston) = servo_bed();
    let z0 = piston_z(&w, piston);
    assert_eq!(w.wall(piston).unwrap().velocity, Vec3::new(0.0, 0.0, -SERVO_SPEED), "moves in from the start");
    let out = w.run_until(SERVO_MAX_STEPS, &[StopCondition::ServoDone(piston)]).unwrap();
    assert_eq!(out.stopped_by, Some(0), "the servo did not finish in {SERVO_MAX_STEPS} steps");
    let s = servo_of(&w, piston).clone();
    let wall = w.wall(piston).unwrap();
    println!(
        "servo done after {} steps: peak mean force {:.6} N (target {TARGET_FORCE} N), travel at peak {:.4e} m, \
         final travel {:.4e} m",
        out.steps, s.peak_mean_force, s.travel_at_peak, s.travel
    );
    assert_eq!(s.phase, ServoPhase::Done);
    assert!(s.peak_mean_force >= TARGET_FORCE, "peak {} below the target", s.peak_mean_force);
    assert!(s.peak_mean_force <= 1.03 * TARGET_FORCE, "peak {} overshoots the target by > 3 %", s.peak_mean_force);
    assert_eq!(wall.velocity, Vec3::ZERO, "the piston must stop");
    assert_eq!(s.mean_force, 0.0);
    assert_eq!(wall.normal_force(), 0.0, "no load at the end");
    // It moved into the bed (past the 2 µm gaps, 8 µm in all) and back out.
    assert!(s.travel_at_peak > 8e-6, "travel at peak {:e}", s.travel_at_peak);
    // Unloading ends only after a whole window without load: at least WINDOW steps back.
    let back = s.travel_at_peak - s.travel;
    assert!(back >= 0.999 * WINDOW as f64 * SERVO_SPEED * DT, "moved back only {back:e} m");
    let z = piston_z(&w, piston);
    assert!((z0 - z - s.travel).abs() < 1e-12, "travel {:e} vs displacement {:e}", s.travel, z0 - z);
    assert!(z > z0 - s.travel_at_peak);
    // ServoDone stopped the run at the first step at which the servo was done.
    let (mut twin, _) = servo_bed();
    twin.run(out.steps - 1).unwrap();
    assert_eq!(servo_of(&twin, piston).phase, ServoPhase::Unloading, "ServoDone stopped late");
    twin.step().unwrap();
    assert_eq!(twin.state_digest(), w.state_digest());
    // Done is final: the piston stays where it is.
    w.run(200).unwrap();
    assert_eq!(piston_z(&w, piston), z);
    assert_eq!(servo_of(&w, piston).phase, ServoPhase::Done);
}

#[test]
fn stopping_and_checkpointing_mid_servo_continues_bitwise() {
    let stop = [StopCondition::ServoDone(2)];
    let (mut one, piston) = servo_bed();
    assert_eq!(piston, 2);
    let out = one.run_until(SERVO_MAX_STEPS, &stop).unwrap();
    assert_eq!(out.stopped_by, Some(0));

    let (mut chunked, _) = servo_bed();
    let (mut round_trips, mut total) = (0, 0);
    loop {
        let out = chunked.run_until(97, &stop).unwrap();
        total += out.steps;
        if out.stopped_by.is_some() {
            break;
        }
        assert!(total < SERVO_MAX_STEPS);
        let s = servo_of(&chunked, piston);
        // One round trip in the middle of loading (the bed pushes back), one while unloading.
        let due = match round_trips {
            0 => s.phase == ServoPhase::Loading && s.mean_force > 0.3 * TARGET_FORCE,
            1 => s.phase == ServoPhase::Unloading,
            _ => false,
        };
        if due {
            let digest = chunked.state_digest();
            chunked = World::from_checkpoint_bytes(&chunked.to_checkpoint_bytes()).unwrap();
            assert_eq!(chunked.state_digest(), digest);
            round_trips += 1;
        }
    }
    assert_eq!(round_trips, 2, "the checkpoints must fall in loading and in unloading");
    assert_eq!(total, out.steps);
    assert_eq!(chunked.step_count(), one.step_count(), "ServoDone at another step");
    assert_eq!(chunked.state_digest(), one.state_digest());
    let (a, b) = (servo_of(&one, piston), servo_of(&chunked, piston));
    assert_eq!(a.peak_mean_force.to_bits(), b.peak_mean_force.to_bits());
    assert_eq!(a.travel_at_peak.to_bits(), b.travel_at_peak.to_bits());
    assert_eq!(a.travel.to_bits(), b.travel.to_bits());
    assert_eq!(a, b);
}

#[test]
fn user_state_survives_a_checkpoint() {
    let mut w = one_particle_world();
    assert_eq!(w.user_state, "", "a new world has no user state");
    let state = r#"{"stage": "indent", "depth_um": 12.5, "note": "naïve – ünïcode ✓"}"#;
    w.user_state = state.to_string();
    w.run(3).unwrap();
    let loaded = World::from_checkpoint_bytes(&w.to_checkpoint_bytes()).unwrap();
    assert_eq!(loaded.user_state, state);
    assert_eq!(loaded.state_digest(), w.state_digest());

    let path = common::temp_path("user-state.ckpt");
    w.save_checkpoint(&path).unwrap();
    let from_file = World::load_checkpoint(&path);
    std::fs::remove_file(&path).unwrap();
    assert_eq!(from_file.unwrap().user_state, state);

    w.user_state.clear();
    assert_eq!(World::from_checkpoint_bytes(&w.to_checkpoint_bytes()).unwrap().user_state, "");
}

#[test]
fn invalid_conditions_and_servo_parameters_are_refused_naming_the_field() {
    let mut w = one_particle_world();
    let ind = w
        .add_wall(
            "indenter",
            WallShape::Sphere { center: Vec3::new(0.0, 0.0, 5e-3), radius: 1e-3 },
            paper_wall_material(),
            true,
        )
        .unwrap();
    let at_rest = StopCondition::AtRest { ke_per_particle: 1.0, max_speed: 1.0 };

    // ServoDone on a wall without a servo (even after a condition that already holds).
    assert_invalid(w.run_until(10, &[at_rest, StopCondition::ServoDone(0)]), "servo_done.wall");
    // A wall that does not exist.
    for c in
        [StopCondition::ServoDone(7), StopCondition::WallTouched(7), StopCondition::WallAtOrBelow { wall: 7, z: 0.0 }]
    {
        match w.run_until(10, &[c]) {
            Err(e @ Error::NoSuchWall(7)) => assert!(e.to_string().contains("wall"), "{e}"),
            other => panic!("{c:?}: expected NoSuchWall(7), got {other:?}"),
        }
    }
    // Non-positive or non-finite thresholds.
    for ke in [0.0, -1e-9, f64::NAN, f64::INFINITY] {
        let c = StopCondition::AtRest { ke_per_particle: ke, max_speed: 1.0 };
        assert_invalid(w.run_until(10, &[c]), "at_rest.ke_per_particle");
    }
    for v in [0.0, -1.0, f64::NAN] {
        let c = StopCondition::AtRest { ke_per_particle: 1.0, max_speed: v };
        assert_invalid(w.run_until(10, &[c]), "at_rest.max_speed");
    }
    assert_invalid(w.run_until(10, &[StopCondition::WallAtOrBelow { wall: 0, z: f64::NAN }]), "wall_at_or_below.z");
    assert_eq!(w.step_count(), 0, "a refused run_until takes no step");

    // A servo drives plane walls only.
    let servo = PistonServo::new(0.01, 1.0, 10).unwrap();
    assert_invalid(w.set_wall_servo(ind, servo.clone()), "servo");
    assert!(w.wall(ind).unwrap().servo.is_none());
    assert_eq!(w.wall(ind).unwrap().velocity, Vec3::ZERO, "a refused servo leaves the velocity alone");
    match w.set_wall_servo(9, servo.clone()) {
        Err(Error::NoSuchWall(9)) => {}
        other => panic!("expected NoSuchWall(9), got {other:?}"),
    }
    // Servo parameters.
    for speed in [0.0, -0.01, f64::NAN, f64::INFINITY] {
        assert_invalid(PistonServo::new(speed, 1.0, 10), "servo.speed");
    }
    for force in [0.0, -1.0, f64::NAN] {
        assert_invalid(PistonServo::new(0.01, force, 10), "servo.target_force");
    }
    assert_invalid(PistonServo::new(0.01, 1.0, 0), "servo.window");
    // The base plane does take a servo, and ServoDone on it is then valid.
    w.set_wall_servo(0, servo).unwrap();
    assert_eq!(w.run_until(0, &[StopCondition::ServoDone(0)]).unwrap(), RunOutcome { steps: 0, stopped_by: None });
}
