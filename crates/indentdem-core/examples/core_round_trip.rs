//! How long a cache line takes to go from one thread to another and back [ns]: two
//! threads hand an atomic counter back and forth, 200 000 times per batch, 20 batches;
//! prints the median batch's time per round trip. On the 2-vCPU VM of issue 5 (session 23)
//! a first version of this loop gave 95–108 ns in some minutes and 401–496 ns in others
//! (this one about 90 ns in the first kind), and 2-thread runs of the step went at 19.8–21.0
//! and 14.2–15.5 million particle-steps/s with it, while one-thread runs and two one-thread
//! processes did not change: `benches/thread_scaling.sh` prints it for every round.
//!
//! Usage: `cargo run --release --example core_round_trip`

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

const PER_BATCH: u64 = 200_000;
const BATCHES: u64 = 20;

fn main() {
    let flag = Arc::new(AtomicU64::new(0));
    let other = Arc::clone(&flag);
    // The other thread answers each odd value with the next even one (plain spinning, no
    // pause hint: the figures above were taken so).
    let echo = std::thread::spawn(move || {
        for k in 0..PER_BATCH * BATCHES {
            while other.load(Ordering::Acquire) != 2 * k + 1 {}
            other.store(2 * k + 2, Ordering::Release);
        }
    });
    let mut ns: Vec<f64> = (0..BATCHES)
        .map(|b| {
            let t0 = Instant::now();
            for k in b * PER_BATCH..(b + 1) * PER_BATCH {
                flag.store(2 * k + 1, Ordering::Release);
                while flag.load(Ordering::Acquire) != 2 * k + 2 {}
            }
            t0.elapsed().as_secs_f64() / PER_BATCH as f64 * 1e9
        })
        .collect();
    echo.join().expect("the echo thread");
    ns.sort_by(f64::total_cmp);
    println!("{:.0}", ns[ns.len() / 2]);
}
