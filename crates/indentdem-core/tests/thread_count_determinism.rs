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
