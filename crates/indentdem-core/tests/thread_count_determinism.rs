//! Results do not depend on the number of threads: the same column of 2500 nearly
//! touching spheres (thousands of contacts forming and breaking, walls, a moving indenter,
//! neighbour-list rebuilds with spatial sorting) run with 1, 2 and 3 worker threads has a
//! bitwise identical `state_digest()` every 50 steps, for 400 steps. Enough particles and
//! pairs that rayon really splits the force, gather and rebuild loops. A failure means a
//! reduction whose order depends on the work split (an atomic add, a parallel sum, a
//! sort that is not total) slipped into the step.

mod common;

fn digests(threads: usize) -> (Vec<String>, u64, usize) {
    let mut world = common::column(2500, 11);
    world.set_threads(threads).unwrap();
    assert_eq!(world.threads(), threads);
    let start = world.rebuild_count();
    let mut out = Vec::new();
    let mut contacts = 0;
    for _ in 0..8 {
        world.run(50).unwrap();
        out.push(world.state_digest());
        contacts = contacts.max(world.contact_count());
    }
    (out, world.rebuild_count() - start, contacts)
}

#[test]
fn one_two_and_three_threads_give_the_same_state_digest() {
    let (one, rebuilds, contacts) = digests(1);
    println!("{rebuilds} rebuilds, up to {contacts} contacts");
    assert!(
        rebuilds >= 5 && contacts >= 500,
        "the run must rebuild and hold many contacts: {rebuilds} rebuilds, {contacts} contacts"
    );
    for threads in [2, 3] {
        let (other, _, _) = digests(threads);
        for (k, (a, b)) in one.iter().zip(&other).enumerate() {
            assert_eq!(a, b, "state after {} steps differs between 1 and {threads} threads", 50 * (k + 1));
        }
    }
}

/// The same with 4000 particles whose slots are never re-sorted, in the order of the
/// column's layers: a block then receives spills mostly from the blocks just below it, so
/// for the first 100 steps or so a step that runs ahead on 2 threads does most blocks'
/// integration pass right after their pair pass on the thread that ran it
/// (`World::finish_at_once_share` at least 0.75; it then falls as the contacts spread),
/// and the rest after every pair pass. The same digests on 1, 2 and 3 threads.
#[test]
fn the_integration_pass_done_at_once_on_several_threads_gives_the_same_bits() {
    let digests = |threads: usize| {
        let mut world = common::column_sorted_every(4000, 11, 0);
        world.set_threads(threads).unwrap();
        let (mut out, mut at_once) = (Vec::new(), 0);
        for _ in 0..8 {
            at_once += (world.finish_at_once_share(2) >= 0.75) as usize;
            world.run(50).unwrap();
            out.push(world.state_digest());
        }
        (out, at_once)
    };
    let (one, at_once) = digests(1);
    assert!(at_once >= 2, "the integration pass must be done at once on 2 threads for a while: {at_once} of 8 chunks");
    for threads in [2, 3] {
        assert_eq!(one, digests(threads).0, "1 and {threads} threads");
    }
}
