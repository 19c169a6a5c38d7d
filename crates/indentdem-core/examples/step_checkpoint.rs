//! Step a checkpointed world N times and print the time per stage: the profiling
//! harness for the step kernel (e.g. under `valgrind --tool=callgrind`).
//!
//! Usage: `cargo run --release --example step_checkpoint -- FILE [STEPS] [THREADS] [DT]`
//!
//! Environment: `RESORT=1` rebuilds and re-sorts the lists in an untimed first step;
//! `PAIR_KERNEL=avx512|avx2|portable` picks the compilation of the pair pass.

use indentdem_core::world::World;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("usage: step_checkpoint FILE [STEPS] [THREADS] [DT]");
    let steps: u64 = args.get(2).map_or(100, |s| s.parse().expect("STEPS"));
    let threads: usize = args.get(3).map_or(1, |s| s.parse().expect("THREADS"));
    let mut world = World::load_checkpoint(std::path::Path::new(path)).expect("checkpoint");
    if let Some(dt) = args.get(4) {
        world.set_dt(dt.parse().expect("DT")).expect("dt");
    }
    world.set_threads(threads).expect("threads");
    if let Ok(name) = std::env::var("PAIR_KERNEL") {
        let kernel =
            indentdem_core::neighbor::PairKernel::from_name(&name).expect("PAIR_KERNEL: avx512, avx2 or portable");
        world.set_pair_kernel(kernel).expect("a kernel this CPU runs");
    }
    if std::env::var_os("RESORT").is_some() {
        world.request_rebuild();
        world.run(1).expect("run");
        world.counters = Default::default();
    }
    let t0 = Instant::now();
    world.run(steps).expect("run");
    let wall = t0.elapsed().as_secs_f64();
    let n = world.particles().len() as f64;
    let pl = world.pair_list();
    let spilled: usize = pl.spills.iter().map(|s| s.len()).sum();
    let touching = pl.force.iter().filter(|f| **f != indentdem_core::Vec3::ZERO).count();
    println!(
        "{} pairs, {} with a contact record, {} with a force; {} spilled to a later block ({:.1} % of those with a force)",
        pl.pairs.len(),
        world.contact_count(),
        touching,
        spilled,
        100.0 * spilled as f64 / touching.max(1) as f64
    );
    let c = world.counters;
    println!(
        "{} particles, {steps} steps, {threads} threads: {:.3} s, {:.3e} particle-steps/s; \
         integrate {:.3} neighbor {:.3} pairs {:.3} walls {:.3} gather {:.3} s; rebuilds {}; digest {}",
        n,
        wall,
        n * steps as f64 / wall,
        c.integrate_ns as f64 * 1e-9,
        c.neighbor_ns as f64 * 1e-9,
        c.pairs_ns as f64 * 1e-9,
        c.walls_ns as f64 * 1e-9,
        c.gather_ns as f64 * 1e-9,
        c.rebuilds,
        world.state_digest()
    );
}
