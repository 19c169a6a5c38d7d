//! `World::run` and `World::run_until` fuse each step's last pass with the next step's
//! first half kick and drift (one pass over the particles less per step). That must not
//! change a bit: the same state, the same stopping step and condition, and on a blow-up the
//! same error and the same state as single `World::step` calls with the conditions tested
//! before each. A failure means the fused pass computes something else, ends a run at
//! another step, or leaves the world between two halves of a step.

mod common;

use common::{column, INDENTER};
use indentdem_core::stop::{RunOutcome, StopCondition};
use indentdem_core::world::World;
use indentdem_core::{Error, Vec3};

/// The reference: single steps, each preceded by the test of the conditions.
fn single_steps(w: &mut World, max_steps: u64, stops: &[StopCondition]) -> indentdem_core::Result<RunOutcome> {
    for steps in 0..=max_steps {
        if let Some(k) = stops.iter().position(|c| w.stop_met(c)) {
            return Ok(RunOutcome { steps, stopped_by: Some(k) });
        }
        if steps == max_steps {
            break;
        }
        w.step()?;
    }
    Ok(RunOutcome { steps: max_steps, stopped_by: None })
}

/// Everything a caller can see of the state, but the contacts' forces.
fn fingerprint(w: &World) -> (String, u64, u64, Vec<Vec3>, Vec<Vec3>, f64) {
    let p = w.particles();
    (w.state_digest(), w.step_count(), w.rebuild_count(), p.f.clone(), p.torque.clone(), p.kinetic_energy())
}

/// The force of every particle–particle contact on its first particle in the last step
/// (`None` where it is unknown), and the bin stress over the whole column.
fn contact_forces(w: &World) -> (Vec<Option<Vec3>>, Option<[[f64; 3]; 3]>) {
    let pl = w.pair_list();
    let forces = (0..pl.pairs.len()).filter(|&k| pl.pairs[k].active).map(|k| pl.force_on_i(k)).collect();
    let stress = w.bin_stress(Vec3::ZERO, Vec3::splat(1.0)).ok().map(|s| s.sigma);
    (forces, stress)
}

#[test]
fn run_gives_the_bits_of_single_steps_through_rebuilds_and_wall_contacts() {
    // One thread runs steps 6 and 7 block by block, two in two passes.
    for threads in [1, 2] {
        run_and_single_steps_agree(threads);
    }
}

fn run_and_single_steps_agree(threads: usize) {
    let (mut fused, mut single) = (column(300, 5), column(300, 5));
    fused.set_threads(threads).unwrap();
    fused.run(400).unwrap();
    single_steps(&mut single, 400, &[]).unwrap();
    assert!(single.rebuild_count() > 3 && single.wall_contact_count() > 0, "the run exercises rebuilds and walls");
    assert_eq!(fingerprint(&fused), fingerprint(&single), "{threads} threads");
    // The run's steps but the last skip keeping the contact forces; the last keeps them.
    let forces = contact_forces(&fused);
    assert!(
        forces.0.len() > 20 && forces.0.iter().all(Option::is_some) && forces.1.is_some(),
        "{} contacts, stress {:?}",
        forces.0.len(),
        forces.1
    );
    assert_eq!(forces, contact_forces(&single));
}

#[test]
fn run_until_stops_at_the_same_step_for_every_kind_of_condition() {
    // Speeds start at 0.05–0.3 m/s: "at rest" below 0.25 m/s holds after a while.
    let at_rest = StopCondition::AtRest { ke_per_particle: 1.0, max_speed: 0.25 };
    let touched = StopCondition::WallTouched(INDENTER);
    let mut cases = Vec::new();
    for stops in [vec![at_rest], vec![touched], vec![touched, at_rest], vec![at_rest, touched]] {
        let (mut fused, mut single) = (column(300, 11), column(300, 11));
        fused.set_threads(1 + cases.len() % 2).unwrap(); // 1 and 2 threads by turns
                                                         // In chunks, as the Python driver calls it, so some chunks end mid-stage.
        let mut taken = 0;
        let fused_out = loop {
            let out = fused.run_until(37, &stops).unwrap();
            taken += out.steps;
            if out.stopped_by.is_some() {
                break RunOutcome { steps: taken, stopped_by: out.stopped_by };
            }
        };
        let single_out = single_steps(&mut single, 100_000, &stops).unwrap();
        assert_eq!(fused_out, single_out, "conditions {stops:?}");
        assert!(single_out.steps > 40, "the stop is not trivial ({single_out:?})");
        assert_eq!(fingerprint(&fused), fingerprint(&single), "conditions {stops:?}");
        let forces = contact_forces(&fused);
        assert!(forces.0.iter().all(Option::is_some) && forces.1.is_some(), "conditions {stops:?}");
        assert_eq!(forces, contact_forces(&single), "conditions {stops:?}");
        cases.push(single_out);
    }
    assert_ne!(cases[0].steps, cases[1].steps, "the two conditions hold at different steps");
}

/// Two particles closing in at 0.1 m/s with a time step 50 times the critical one (the
/// second half kick's guard), or one flying out of the box (the drift's guard).
fn blow_up(leave_the_box: bool) -> World {
    let r = common::FREE_RADIUS;
    let mut positions: Vec<Vec3> = (0..4).map(|k| Vec3::new(-8e-3 + 2e-3 * k as f64, 6e-3, 5e-3)).collect();
    let mut velocities = vec![Vec3::ZERO; 4];
    if leave_the_box {
        positions.push(Vec3::new(9.9e-3, -3e-3, 0.0));
        velocities.push(Vec3::new(3.0, 0.0, 0.0));
    } else {
        positions.extend([Vec3::new(-r - 5e-6, 0.0, 0.0), Vec3::new(r + 5e-6, 0.0, 0.0)]);
        velocities.extend([Vec3::new(0.1, 0.0, 0.0), Vec3::new(-0.1, 0.0, 0.0)]);
    }
    let mut w = common::free_spheres(positions, velocities, Vec3::new(0.0, 0.0, -9.81), Vec3::splat(10e-3));
    if !leave_the_box {
        w.set_dt(50.0 * w.critical_time_step()).unwrap();
    }
    w
}

#[test]
fn a_blow_up_gives_the_same_error_and_state_as_single_steps() {
    for (leave_the_box, threads) in [(false, 1), (false, 2), (true, 1), (true, 2)] {
        let (mut fused, mut single) = (blow_up(leave_the_box), blow_up(leave_the_box));
        fused.set_threads(threads).unwrap();
        let (a, b) = (fused.run(5000), single_steps(&mut single, 5000, &[]));
        let (Err(a @ Error::Instability { .. }), Err(b @ Error::Instability { .. })) = (a, b) else {
            panic!("both must blow up");
        };
        assert_eq!(a.to_string(), b.to_string());
        assert_eq!(a.to_string().contains("left the domain"), leave_the_box, "{a}");
        assert_eq!(fingerprint(&fused), fingerprint(&single), "{a}");
        // The failed step was to be followed by another, so it did not keep the contact
        // forces: they are reported unknown, not stale.
        let (known, unknown) = (contact_forces(&single), contact_forces(&fused));
        assert!(known.1.is_some() && unknown.1.is_none(), "{a}");
        assert!(!unknown.0.is_empty() || leave_the_box, "the colliding pair is in contact");
        assert!(unknown.0.iter().all(Option::is_none) && known.0.iter().all(Option::is_some), "{a}");
        let err = fused.bin_stress(Vec3::ZERO, Vec3::splat(1.0)).unwrap_err().to_string();
        assert!(err.contains("contact forces of step") && err.contains("unknown"), "{err}");
    }
}
