//! A checkpoint holds the complete state: running N steps, saving, loading the file and
//! running M more steps gives a `state_digest()` bitwise identical to an uninterrupted
//! run of N + M steps (for several N, so the save falls at different points between
//! neighbour-list rebuilds), also when a wall was just moved by `translate_wall` before
//! the save (as when the indenter is placed and the bed saved: the pending rebuild must be
//! saved too). Saving leaves no
//! temporary file behind. A corrupt, truncated, empty or missing file, a file of another
//! format version and a file of another format give `Error::Checkpoint` naming the file,
//! never a panic, and no single flipped byte makes loading panic. A failure means some
//! state (history, reference positions, wall travel, a pending rebuild, the random
//! generator) is not saved or not restored, or that bad input is not checked.

mod common;

use indentdem_core::world::World;
use indentdem_core::{Error, Vec3};
use std::path::Path;

const N_PARTICLES: usize = 400;
const SEED: u64 = 3;
const TOTAL: u64 = 300;

fn uninterrupted(steps: u64) -> World {
    let mut w = common::column(N_PARTICLES, SEED);
    w.run(steps).unwrap();
    w
}

fn save_and_load(world: &World, name: &str) -> World {
    let path = common::temp_path(name);
    world.save_checkpoint(&path).unwrap();
    let mut tmp = path.clone().into_os_string();
    tmp.push(".tmp");
    assert!(!Path::new(&tmp).exists(), "save_checkpoint left {tmp:?} behind");
    let loaded = World::load_checkpoint(&path);
    std::fs::remove_file(&path).unwrap();
    loaded.unwrap()
}

/// The last step's contact forces as bits, `None` when unknown: each pair's by particle ids
/// (lower id first, the force on it), sorted, and the bin stress over the whole column
/// (which adds the wall contacts' forces at their contact points).
type Bits = [u64; 3];
type ContactForces = (Vec<((u32, u32), Bits)>, Vec<u64>);
fn contact_forces(w: &World) -> Option<ContactForces> {
    let (tag, pl) = (&w.particles().tag, w.pair_list());
    let bits = |v: Vec3| v.to_array().map(f64::to_bits);
    let mut pairs = Vec::new();
    for k in (0..pl.pairs.len()).filter(|&k| pl.pairs[k].active) {
        let (a, b, f) = (tag[pl.pairs[k].i as usize], tag[pl.pairs[k].j as usize], pl.force_on_i(k)?);
        pairs.push(if a < b { ((a, b), bits(f)) } else { ((b, a), bits(-f)) });
    }
    pairs.sort();
    let stress = w.bin_stress(Vec3::ZERO, Vec3::splat(1.0)).ok()?;
    Some((pairs, stress.sigma.iter().flatten().map(|s| s.to_bits()).collect()))
}

fn assert_checkpoint_error(result: indentdem_core::Result<World>, path: &Path, what: &str) -> String {
    match result {
        Err(Error::Checkpoint { path: p, reason }) => {
            assert_eq!(p, path.display().to_string(), "{what}: the error names the file");
            reason
        }
        Err(other) => panic!("{what}: expected Error::Checkpoint, got {other:?}"),
        Ok(_) => panic!("{what}: loaded without an error"),
    }
}

fn load_bytes(bytes: &[u8], name: &str) -> (indentdem_core::Result<World>, std::path::PathBuf) {
    let path = common::temp_path(name);
    std::fs::write(&path, bytes).unwrap();
    let r = World::load_checkpoint(&path);
    std::fs::remove_file(&path).unwrap();
    (r, path)
}

#[test]
fn resumed_run_is_bitwise_the_uninterrupted_run() {
    let reference = uninterrupted(TOTAL);
    let mut touching = false;
    for n in [1, 37, 150, 299] {
        let mut first = common::column(N_PARTICLES, SEED);
        first.run(n).unwrap();
        let digest_at_save = first.state_digest();
        let mut resumed = save_and_load(&first, "resume.ckpt");
        assert_eq!(resumed.state_digest(), digest_at_save, "loading changes the state (N = {n})");
        assert_eq!((resumed.step_count(), resumed.time()), (first.step_count(), first.time()));
        // The probes read the same contact forces before the next step.
        let forces = contact_forces(&first).expect("known after a run");
        touching |= forces.0.len() > 20 && first.wall_contact_count() > 0;
        assert_eq!(contact_forces(&resumed), Some(forces), "contact forces after loading (N = {n})");
        resumed.run(TOTAL - n).unwrap();
        first.run(TOTAL - n).unwrap();
        assert_eq!(first.state_digest(), reference.state_digest(), "saving perturbs the run (N = {n})");
        assert_eq!(
            resumed.state_digest(),
            reference.state_digest(),
            "resumed after N = {n} differs from the uninterrupted run"
        );
    }
    assert!(reference.contact_count() > 50, "the run must carry contact histories");
    assert!(touching, "some save must fall while pairs and walls are in contact");
}

#[test]
fn random_generator_state_is_restored() {
    use rand_chacha::rand_core::Rng;
    let mut world = uninterrupted(20);
    let _ = world.rng().next_u64();
    let mut loaded = save_and_load(&world, "rng.ckpt");
    let draws: Vec<u64> = (0..4).map(|_| world.rng().next_u64()).collect();
    let again: Vec<u64> = (0..4).map(|_| loaded.rng().next_u64()).collect();
    assert_eq!(draws, again);
}

#[test]
fn resumed_run_is_bitwise_the_uninterrupted_run_after_a_wall_move() {
    // A still column (no velocities, no gravity: no particle ever triggers a rebuild), the
    // indenter lifted 100 µm and run (the lists are rebuilt with it up there), then put 0.3 µm
    // above the bed (as when it is placed for indentation) and the state saved at once. The
    // pending rebuild must survive the checkpoint, or the resumed run has no indenter contact
    // candidates until the indenter has travelled half the skin, and it goes into the bed.
    let prepare = || {
        let mut w = common::column(N_PARTICLES, SEED);
        w.set_velocities(&vec![Vec3::ZERO; N_PARTICLES], &vec![Vec3::ZERO; N_PARTICLES]).unwrap();
        w.set_gravity(Vec3::ZERO).unwrap();
        w.translate_wall(common::INDENTER, Vec3::new(0.0, 0.0, 100e-6)).unwrap();
        w.run(10).unwrap();
        let p = w.particles();
        let shape = w.wall(common::INDENTER).unwrap().shape;
        let gap = (0..p.len()).map(|s| shape.distance(p.x[s]).0 - p.radius[s]).fold(f64::INFINITY, f64::min);
        w.translate_wall(common::INDENTER, Vec3::new(0.0, 0.0, 0.3e-6 - gap)).unwrap();
        w
    };
    let mut reference = prepare();
    let mut resumed = save_and_load(&prepare(), "wall-move.ckpt");
    let touching = |w: &World| w.wall(common::INDENTER).unwrap().load.contacts;
    for step in 1..=100 {
        reference.step().unwrap();
        resumed.step().unwrap();
        assert_eq!(
            resumed.state_digest(),
            reference.state_digest(),
            "step {step} after a wall move and a save: resumed run differs (indenter contacts {} vs {})",
            touching(&resumed),
            touching(&reference)
        );
    }
    assert!(touching(&reference) > 0, "the indenter must reach the bed in this test");
}

#[test]
fn truncated_corrupt_empty_or_missing_files_give_checkpoint_errors() {
    let bytes = uninterrupted(10).to_checkpoint_bytes();
    for len in [0, 1, 7, 100, bytes.len() / 2, bytes.len() - 1] {
        let (r, path) = load_bytes(&bytes[..len], "truncated.ckpt");
        assert_checkpoint_error(r, &path, &format!("file truncated to {len} of {} bytes", bytes.len()));
    }
    let garbage: Vec<u8> = (0..5000u32).map(|k| (k.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
    let (r, path) = load_bytes(&garbage, "garbage.ckpt");
    assert_checkpoint_error(r, &path, "random bytes");
    let (r, path) = load_bytes(b"{\"format\": \"indentdem-checkpoint\", \"version\": 1}", "json.ckpt");
    assert_checkpoint_error(r, &path, "a JSON file");
    let missing = common::temp_path("does-not-exist.ckpt");
    assert_checkpoint_error(World::load_checkpoint(&missing), &missing, "a missing file");
}

/// Replace the first occurrence of `what` in `bytes` by `with` (same length).
fn patched(bytes: &[u8], what: &[u8], with: &[u8]) -> Vec<u8> {
    let at = bytes.windows(what.len()).position(|w| w == what).expect("pattern present");
    let mut out = bytes.to_vec();
    out[at..at + with.len()].copy_from_slice(with);
    out
}

#[test]
fn other_version_or_format_gives_a_checkpoint_error() {
    let bytes = uninterrupted(10).to_checkpoint_bytes();
    // MessagePack with field names: the key "version" (fixstr of 7) then the value 1 (fixint).
    let v2 = patched(&bytes, b"\xa7version\x01", b"\xa7version\x02");
    let (r, path) = load_bytes(&v2, "v2.ckpt");
    let reason = assert_checkpoint_error(r, &path, "format version 2");
    assert!(reason.contains("version 2"), "the reason names the version: {reason}");
    let other = patched(&bytes, b"indentdem-checkpoint", b"indentdem-checkpoinX");
    let (r, path) = load_bytes(&other, "format.ckpt");
    assert_checkpoint_error(r, &path, "another format name");
}

#[test]
fn no_single_flipped_byte_makes_loading_panic() {
    let bytes = uninterrupted(10).to_checkpoint_bytes();
    let (mut ok, mut err) = (0, 0);
    for k in 0..400 {
        let at = k * (bytes.len() - 1) / 399;
        let mut b = bytes.clone();
        b[at] ^= 0xff;
        let r = std::panic::catch_unwind(|| World::from_checkpoint_bytes(&b).map(|w| w.particles().len()));
        match r {
            Ok(Ok(_)) => ok += 1,
            Ok(Err(_)) => err += 1,
            Err(_) => panic!("loading panicked with byte {at} of {} flipped", bytes.len()),
        }
    }
    println!("{ok} flipped files loaded, {err} refused");
}
