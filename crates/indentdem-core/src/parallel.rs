//! How the blocks of a pass are handed to the threads: each thread takes the next block
//! not yet taken, the costliest first, until none is left.
//!
//! A pass over the blocks of the force reduction (see [`crate::neighbor::pairs`]) has few
//! units: 15 blocks of about 0.3 ms each for 29 000 particles on one thread. Split by
//! rayon's recursive halving, one of two threads ended each pair pass about 0.7 of a block
//! earlier than the other and waited (busy 2.42 and 2.20 ms of a 2.47 ms pass), and a
//! step ran 1.50–1.78× faster on 2 threads than on 1; taking blocks one by one, costliest
//! first, it ran 1.72–2.06× faster in the same sitting. Which thread does a block never
//! changes a result: each block's sums have a fixed order.

use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// `work` on every item, the items taken one at a time by each of the pool's threads in
/// decreasing `cost` (ties in item order); returns the results in item order. On one
/// thread, simply in item order.
pub fn map_blocks<T: Send, R: Send>(items: Vec<T>, cost: impl Fn(&T) -> usize, work: impl Fn(T) -> R + Sync) -> Vec<R> {
    let threads = rayon::current_num_threads().min(items.len());
    if threads <= 1 {
        return items.into_iter().map(work).collect();
    }
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.sort_by_key(|&k| std::cmp::Reverse(cost(&items[k]))); // stable: ties in item order
    let todo: Vec<Mutex<Option<T>>> = items.into_iter().map(|t| Mutex::new(Some(t))).collect();
    let done: Vec<Mutex<Option<R>>> = todo.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    (0..threads).into_par_iter().with_max_len(1).for_each(|_| {
        while let Some(&k) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
            let item = todo[k].lock().expect("no panic while held").take().expect("taken once");
            *done[k].lock().expect("no panic while held") = Some(work(item));
        }
    });
    done.into_iter().map(|r| r.into_inner().expect("no panic while held").expect("every item done")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_item_once_and_the_results_in_item_order_on_any_pool() {
        for threads in [1, 2, 3, 8] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let seen = Mutex::new(Vec::new());
            let out = pool.install(|| {
                map_blocks(
                    (0..40usize).collect(),
                    |&i| i % 7,
                    |i| {
                        seen.lock().unwrap().push(i);
                        i * 10
                    },
                )
            });
            assert_eq!(out, (0..40).map(|i| i * 10).collect::<Vec<_>>());
            let mut seen = seen.into_inner().unwrap();
            seen.sort();
            assert_eq!(seen, (0..40).collect::<Vec<_>>(), "{threads} threads");
        }
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        assert!(pool.install(|| map_blocks(Vec::<u8>::new(), |_| 0, |x| x)).is_empty());
    }

    #[test]
    fn on_one_thread_the_items_go_in_order() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let seen = Mutex::new(Vec::new());
        pool.install(|| map_blocks((0..10usize).collect(), |&i| i, |i| seen.lock().unwrap().push(i)));
        assert_eq!(seen.into_inner().unwrap(), (0..10).collect::<Vec<_>>());
    }
}
