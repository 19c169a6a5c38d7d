//! The fast path of `World::step` (cell grid, Verlet list with a skin, rayon, spatial
//! sorting, histories carried across rebuilds) computes the same physics as the O(N²)
//! serial oracle `reference::ReferenceSim`: for a column of a few hundred nearly touching
//! spheres in a die with a moving sphere indenter, gravity on, many contacts forming and
//! breaking, every step the force on and the position of each particle (by id) agree to
//! round-off (1e-9 of the largest force, 1e-12 of a radius), so do the wall loads, the
//! δ_max of every contact and the number of particle and wall contacts. A failure means
//! the fast path misses a contact (skin or rebuild trigger too lax), loses or mixes up
//! a history at a rebuild or re-sort, or sums forces on the wrong particle.

mod common;

use indentdem_core::reference::ReferenceSim;

#[test]
fn world_step_matches_the_brute_force_oracle_every_step() {
    let mut world = common::column(400, 7);
    let mut oracle = ReferenceSim::from_world(&world);
    let rebuilds_at_start = world.rebuild_count();
    let (mut order, mut reorders) = (world.particles().tag.clone(), 0);
    let (mut max_contacts, mut max_wall_contacts, mut created) = (0, 0, 0usize);
    let mut previous = common::pair_histories(&world);
    let (mut worst_f, mut worst_x) = (0.0f64, 0.0f64);
    let mut walls_touched = [false; 3];
    for step in 1..=400 {
        world.step().unwrap();
        oracle.step();
        let p = world.particles();
        if p.tag != order {
            reorders += 1;
            order = p.tag.clone();
        }
        let (f, x) = (p.in_tag_order(&p.f), p.in_tag_order(&p.x));
        let f_scale = oracle.particles.f.iter().map(|f| f.length()).fold(1e-6, f64::max);
        for id in 0..f.len() {
            let df = (f[id] - oracle.particles.f[id]).length() / f_scale;
            let dx = (x[id] - oracle.particles.x[id]).length() / common::R_MAX;
            worst_f = worst_f.max(df);
            worst_x = worst_x.max(dx);
            assert!(df <= 1e-9, "step {step}, particle {id}: force {:?} vs oracle {:?}", f[id], oracle.particles.f[id]);
            assert!(
                dx <= 1e-12,
                "step {step}, particle {id}: position {:?} vs oracle {:?}",
                x[id],
                oracle.particles.x[id]
            );
        }
        for (w, wall) in world.walls().iter().enumerate() {
            let d = (wall.load.force - oracle.wall_forces[w]).length();
            assert!(
                d <= 1e-9 * f_scale,
                "step {step}: load on wall {} {:?} vs oracle {:?}",
                wall.name,
                wall.load.force,
                oracle.wall_forces[w]
            );
        }
        let hist = common::pair_histories(&world);
        assert_eq!(world.contact_count(), oracle.contacts.len(), "step {step}: particle contacts");
        assert_eq!(world.wall_contact_count(), oracle.wall_contacts.len(), "step {step}: wall contacts");
        assert!(hist.keys().eq(oracle.contacts.keys()), "step {step}: not the same pairs in contact");
        for (key, h) in &hist {
            let o = oracle.contacts[key];
            assert!(
                (h.delta_max - o.delta_max).abs() <= 1e-9 * o.delta_max.abs() + 1e-18,
                "step {step}, pair {key:?}: δ_max"
            );
            assert!(
                (h.spring - o.spring).length() <= 1e-9 * o.spring.length() + 1e-18,
                "step {step}, pair {key:?}: spring"
            );
        }
        let walls = common::wall_histories(&world);
        assert!(walls.keys().eq(oracle.wall_contacts.keys()), "step {step}: not the same wall contacts");
        created += hist.keys().filter(|k| !previous.contains_key(k)).count();
        max_contacts = max_contacts.max(hist.len());
        max_wall_contacts = max_wall_contacts.max(walls.len());
        for &(w, _) in walls.keys() {
            walls_touched[w] = true;
        }
        previous = hist;
    }
    let rebuilds = world.rebuild_count() - rebuilds_at_start;
    println!(
        "rebuilds {rebuilds} ({reorders} changed the slot order), contacts created {created}, most at once {max_contacts} (+{max_wall_contacts} with walls), \
         worst force error {worst_f:.2e}, worst position error {worst_x:.2e}"
    );
    assert!(rebuilds >= 5, "only {rebuilds} rebuilds: the test does not exercise carrying histories");
    assert!(reorders >= 1, "spatial sorting never changed the slot order");
    assert!(created >= 100 && max_contacts >= 50, "too few contacts: {created} created, {max_contacts} at once");
    assert!(max_wall_contacts >= 10, "too few wall contacts: {max_wall_contacts}");
    assert_eq!(walls_touched, [true; 3], "every wall (base, die, indenter) is touched at some step");
}
