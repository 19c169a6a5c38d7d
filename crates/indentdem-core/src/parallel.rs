//! How the blocks of a pass are handed to the threads: the blocks are cut into one
//! contiguous run per thread, of about equal work, and each thread does its own run, in
//! block order, then helps with the others' from their ends.
//!
//! A pass over the blocks of the force reduction (see [`crate::neighbor::pairs`]) has few
//! units: 15 blocks of about 0.2 ms each for 29 000 particles on one thread. Split by
//! rayon's recursive halving, one of two threads ended each pair pass about 0.7 of a block
//! earlier than the other and waited, and a step ran 1.50–1.78× faster on 2 threads than
//! on 1. Taking blocks one by one, costliest first, balanced the threads (1.72–2.06× in
//! the same sitting), but a block then went to whichever thread was free, a different one
//! from pass to pass: each step, the thread doing a block's pair pass read the positions
//! and velocities that another thread's step 7 had written, and step 7 read the sums that
//! another thread's pair pass had written. On a host whose two cores hand each other a
//! cache line in about 450 ns instead of 90 (`examples/core_round_trip.rs`; the AMD EPYC
//! VM switches between the two within minutes) a 2-thread step took 1.3–1.4× as long.
//! With the same run of blocks on the same thread in every pass, only the pairs and
//! spills across the runs' boundary and the rare help at the runs' ends cross between
//! the cores. Which thread does a block never changes a result: each block's sums have a
//! fixed order.

use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};

/// `work` on every item; returns the results in item order. The items are cut into one
/// contiguous run per thread of the pool, of about equal total `weight` ([`runs`]); each
/// thread works through the run of its own index (`rayon::current_thread_index`) in item
/// order, then takes items from the back of the other runs while any is left. So from one
/// call to the next, with the same weights, a thread gets the same items, bar a few at the
/// runs' ends. On one thread, simply in item order.
pub fn map_blocks<T: Send, R: Send>(
    items: Vec<T>,
    weight: impl Fn(&T) -> usize,
    work: impl Fn(T) -> R + Sync,
) -> Vec<R> {
    let threads = rayon::current_num_threads().min(items.len());
    if threads <= 1 {
        return items.into_iter().map(work).collect();
    }
    let own_runs = runs(&items.iter().map(&weight).collect::<Vec<_>>(), threads);
    let todo: Vec<Mutex<Option<T>>> = items.into_iter().map(|t| Mutex::new(Some(t))).collect();
    let done: Vec<Mutex<Option<R>>> = todo.iter().map(|_| Mutex::new(None)).collect();
    share_out(&own_runs, |k, _| {
        let item = todo[k].lock().expect("no panic while held").take().expect("taken once");
        *done[k].lock().expect("no panic while held") = Some(work(item));
    });
    done.into_iter().map(|r| r.into_inner().expect("no panic while held").expect("every item done")).collect()
}

/// The scheduling of [`map_blocks`] and [`map_blocks_then`] on the pool's threads, one per
/// run of `own_runs`: each thread takes the items of the run of its own index from the
/// front, in order, then those left of the other runs from their ends, and calls
/// `visit(k, own)` for each: `own` is `Some(lo)` (the start of k's run) when the thread
/// has itself done every earlier item of that run, `None` otherwise (an item taken from
/// another run, or from its own after another thread with the same home took one).
fn share_out(own_runs: &[(usize, usize)], visit: impl Fn(usize, Option<usize>) + Sync) {
    let threads = own_runs.len();
    let left: Vec<AtomicU64> = own_runs.iter().map(|&(lo, hi)| AtomicU64::new(pack(lo, hi))).collect();
    (0..threads).into_par_iter().with_max_len(1).for_each(|_| {
        let home = rayon::current_thread_index().unwrap_or(0) % threads;
        // Items lo..mine of the own run were all done here, in order (`usize::MAX` once
        // another thread with the same home took one of them).
        let (lo, mut mine) = (own_runs[home].0, own_runs[home].0);
        while let Some(k) = take(&left[home], End::First) {
            let in_order = k == mine;
            mine = if in_order { k + 1 } else { usize::MAX };
            visit(k, in_order.then_some(lo));
        }
        for run in (1..threads).map(|d| &left[(home + d) % threads]) {
            while let Some(k) = take(run, End::Last) {
                visit(k, None);
            }
        }
    });
}

/// The least share of the work (by weight) whose second stage [`map_blocks_then`] must be
/// able to do right after the first for it to do so; below it, all first stages and then
/// all second stages, each thread on its own run in both. Measured with the pair pass and
/// step 7 (one process alternating this with the two passes every 10–20 steps, 2 threads,
/// AVX2, AMD EPYC, the 29 000 bed tiled), the step took, with as much at once as could be:
/// share 0.51 (29 000 particles) 1.018x as long (median of 6 runs), 0.62 (58 000) 1.013x
/// (4), 0.76 (116 000) 0.985x (8), 0.83 (319 000) 0.958x (7), 0.90 (1 015 000) 0.921x (5).
pub const AT_ONCE_FROM: f64 = 0.75;

/// The share of the work (by `weights`) whose second stage [`map_blocks_then`] on `threads`
/// threads can do right after the first: that of the items whose `needs` lie in their own
/// thread's run (1 on one thread; 0 without work).
pub(crate) fn at_once_share(weights: &[usize], needs: &[usize], threads: usize) -> f64 {
    let total: usize = weights.iter().sum();
    if threads.min(weights.len()) <= 1 {
        return if total > 0 { 1.0 } else { 0.0 };
    }
    share_in_runs(weights, needs, &runs(weights, threads.min(weights.len())))
}

/// [`at_once_share`] for the runs `own_runs` of the items.
fn share_in_runs(weights: &[usize], needs: &[usize], own_runs: &[(usize, usize)]) -> f64 {
    let total: usize = weights.iter().sum();
    let at_once: usize =
        own_runs.iter().flat_map(|&(lo, hi)| (lo..hi).filter(move |&k| needs[k] >= lo)).map(|k| weights[k]).sum();
    if total > 0 {
        at_once as f64 / total as f64
    } else {
        0.0
    }
}

/// Two stages per item, as [`map_blocks`] hands them out: `first(k, item)` gives a result
/// `S` that later items' second stage reads and a part `O` for the item's own second stage,
/// `second(k, own, shared)`, which may read `shared[b]` (set) for every b in
/// `needs[k]..k` and no other. Each thread runs its own run in item order and does an
/// item's second stage right after its first when everything that stage reads is in its
/// own run (done by itself, before: the others take only from a run's end), while the
/// item's data are still in its cache; it keeps the other items' second stages for after
/// every first stage is done, when all threads share them out. When that would leave less
/// than [`AT_ONCE_FROM`] of the work to do at once, all first stages and then all second
/// stages instead. On one thread, both stages item by item in order. Returns every `S`
/// and every result, in item order.
pub fn map_blocks_then<T: Send, S: Send + Sync, O: Send, R: Send>(
    items: Vec<T>,
    weight: impl Fn(&T) -> usize,
    needs: &[usize],
    first: impl Fn(usize, T) -> (S, O) + Sync,
    second: impl Fn(usize, O, &[OnceLock<S>]) -> R + Sync,
) -> (Vec<S>, Vec<R>) {
    let n = items.len();
    assert!(needs.len() == n && needs.iter().enumerate().all(|(k, &b)| b <= k), "each item needs only earlier items");
    let shared: Vec<OnceLock<S>> = (0..n).map(|_| OnceLock::new()).collect();
    let threads = rayon::current_num_threads().min(n);
    let unwrap =
        |shared: Vec<OnceLock<S>>| shared.into_iter().map(|s| s.into_inner().expect("every item done")).collect();
    if threads <= 1 {
        let mut out = Vec::with_capacity(n);
        for (k, item) in items.into_iter().enumerate() {
            let (s, own) = first(k, item);
            let _ = shared[k].set(s);
            out.push(second(k, own, &shared));
        }
        return (unwrap(shared), out);
    }
    let weights: Vec<usize> = items.iter().map(&weight).collect();
    let own_runs = runs(&weights, threads);
    if share_in_runs(&weights, needs, &own_runs) < AT_ONCE_FROM {
        // Too few: every first stage, then every second stage (each thread the same run).
        let (shared, own): (Vec<S>, Vec<O>) =
            map_blocks(items.into_iter().enumerate().collect(), |(k, _)| weights[*k], |(k, t)| first(k, t))
                .into_iter()
                .unzip();
        let shared: Vec<OnceLock<S>> = shared.into_iter().map(OnceLock::from).collect();
        let out =
            map_blocks(own.into_iter().enumerate().collect(), |(k, _)| weights[*k], |(k, o)| second(k, o, &shared));
        return (unwrap(shared), out);
    }
    let todo: Vec<Mutex<Option<T>>> = items.into_iter().map(|t| Mutex::new(Some(t))).collect();
    let done: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let kept: Vec<Mutex<Option<O>>> = (0..n).map(|_| Mutex::new(None)).collect();
    share_out(&own_runs, |k, own| {
        let item = todo[k].lock().expect("no panic while held").take().expect("taken once");
        let (s, o) = first(k, item);
        let _ = shared[k].set(s);
        if own.is_some_and(|lo| needs[k] >= lo) {
            *done[k].lock().expect("no panic while held") = Some(second(k, o, &shared));
        } else {
            *kept[k].lock().expect("no panic while held") = Some(o);
        }
    });
    let waiting: Vec<usize> = (0..n).filter(|&k| kept[k].lock().expect("no panic while held").is_some()).collect();
    let late = map_blocks(
        waiting.iter().map(|&k| (k, kept[k].lock().expect("no panic while held").take().expect("kept"))).collect(),
        |_| 1,
        |(k, own)| second(k, own, &shared),
    );
    for (&k, r) in waiting.iter().zip(late) {
        *done[k].lock().expect("no panic while held") = Some(r);
    }
    let out =
        done.into_iter().map(|r| r.into_inner().expect("no panic while held").expect("every item done")).collect();
    (unwrap(shared), out)
}

/// `threads` contiguous runs `lo..hi` of the items, together all of them in order, each
/// ending where the running total of `weights` comes nearest to its share of the whole
/// (the first such place on a tie). A run may be empty.
fn runs(weights: &[usize], threads: usize) -> Vec<(usize, usize)> {
    let prefix: Vec<usize> = std::iter::once(0)
        .chain(weights.iter().scan(0, |sum, w| {
            *sum += w;
            Some(*sum)
        }))
        .collect();
    let (n, total) = (weights.len(), prefix[weights.len()]);
    let nearest = |t: usize| (0..=n).min_by_key(|&i| (prefix[i] * threads).abs_diff(total * t)).expect("0..=n");
    let bounds: Vec<usize> = std::iter::once(0).chain((1..threads).map(nearest)).chain(std::iter::once(n)).collect();
    bounds.windows(2).map(|w| (w[0], w[1])).collect()
}

/// The items `lo..hi` left of a run, in one word (both below 2^32).
fn pack(lo: usize, hi: usize) -> u64 {
    debug_assert!(lo <= hi && hi >> 32 == 0, "a run of fewer than 2^32 items");
    (lo as u64) | ((hi as u64) << 32)
}

/// Which end of a run [`take`] takes from.
#[derive(Clone, Copy)]
enum End {
    First,
    Last,
}

/// Take the first or the last item left of a run (packed as [`pack`]), if any is left.
fn take(run: &AtomicU64, end: End) -> Option<usize> {
    let mut cur = run.load(Ordering::Acquire);
    loop {
        let (lo, hi) = ((cur & 0xffff_ffff) as usize, (cur >> 32) as usize);
        if lo >= hi {
            return None;
        }
        let (next, k) = match end {
            End::First => (pack(lo + 1, hi), lo),
            End::Last => (pack(lo, hi - 1), hi - 1),
        };
        match run.compare_exchange_weak(cur, next, Ordering::AcqRel, Ordering::Acquire) {
            Ok(_) => return Some(k),
            Err(now) => cur = now,
        }
    }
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

    /// `map_blocks_then` with `needs`, on pools of 1, 2, 3 and 8 threads: each stage once
    /// per item, every second stage after the first stages it reads, the outputs in item
    /// order; returns per pool how many second stages ran before every first stage was done.
    fn two_stages(needs: &[usize], weight: impl Fn(usize) -> usize + Sync) -> Vec<usize> {
        use std::sync::atomic::AtomicUsize;
        let n = needs.len();
        [1, 2, 3, 8]
            .into_iter()
            .map(|threads| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                let (firsts, early) = (AtomicUsize::new(0), AtomicUsize::new(0));
                let (shared, out) = pool.install(|| {
                    map_blocks_then(
                        (0..n).collect(),
                        |&k| weight(k),
                        needs,
                        |k, item| {
                            assert_eq!(k, item);
                            std::thread::sleep(std::time::Duration::from_micros(100));
                            firsts.fetch_add(1, Ordering::SeqCst);
                            (k * 10, k * 100)
                        },
                        |k, own, shared| {
                            assert_eq!(own, k * 100);
                            for (b, s) in shared.iter().enumerate().take(k + 1).skip(needs[k]) {
                                assert_eq!(s.get(), Some(&(b * 10)), "item {k} reads {b} ({threads} threads)");
                            }
                            if firsts.load(Ordering::SeqCst) < n {
                                early.fetch_add(1, Ordering::SeqCst);
                            }
                            k * 1000
                        },
                    )
                });
                assert_eq!(shared, (0..n).map(|k| k * 10).collect::<Vec<_>>());
                assert_eq!(out, (0..n).map(|k| k * 1000).collect::<Vec<_>>());
                assert_eq!(firsts.into_inner(), n);
                early.into_inner()
            })
            .collect()
    }

    #[test]
    fn two_stages_each_once_in_order_and_after_what_they_read() {
        // Each item needs only itself: every second stage can follow its first at once.
        let early = two_stages(&(0..40).collect::<Vec<_>>(), |_| 1);
        assert_eq!(early[0], 39, "one thread: both stages item by item");
        assert!(early[1..].iter().all(|&e| e > 0), "some at once on every pool: {early:?}");
        // Each item needs its predecessor: on one thread at once, on several the items of
        // a run that need the previous run's last item wait (a small share: still at once).
        let early = two_stages(&[0].into_iter().chain(0..39).collect::<Vec<_>>(), |_| 1);
        assert_eq!(early[0], 39);
        assert!(early[1] > 0, "{early:?}");
        // Everything needs item 0: on several threads below the share done at once, so all
        // first stages come first.
        let early = two_stages(&[0; 40], |k| k % 7 + 1);
        assert_eq!(early[0], 39);
        assert!(early[1..].iter().all(|&e| e == 0), "{early:?}");
        assert!(two_stages(&[], |_| 1).iter().all(|&e| e == 0));
    }

    #[test]
    fn the_share_done_at_once_counts_the_items_whose_needs_are_in_their_run() {
        assert_eq!(at_once_share(&[1; 4], &[0, 0, 0, 0], 1), 1.0);
        assert_eq!(at_once_share(&[1; 4], &[0, 1, 2, 3], 2), 1.0);
        assert_eq!(at_once_share(&[1; 4], &[0, 0, 0, 0], 2), 0.5); // runs 0..2 and 2..4
        assert_eq!(at_once_share(&[1; 4], &[0, 0, 1, 2], 2), 0.75); // item 2 needs 1
        assert_eq!(at_once_share(&[3, 1, 1, 1], &[0, 0, 0, 0], 2), 0.5); // runs 0..1, 1..4
        assert_eq!(at_once_share(&[], &[], 2), 0.0);
    }

    #[test]
    fn on_one_thread_the_items_go_in_order() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let seen = Mutex::new(Vec::new());
        pool.install(|| map_blocks((0..10usize).collect(), |&i| i, |i| seen.lock().unwrap().push(i)));
        assert_eq!(seen.into_inner().unwrap(), (0..10).collect::<Vec<_>>());
    }

    #[test]
    fn the_runs_split_the_weight_nearest_to_equal_shares() {
        assert_eq!(runs(&[1; 15], 2), [(0, 7), (7, 15)]); // a tie: the first place
        let bed = [vec![2048; 14], vec![328]].concat(); // the 29 000 bed's blocks
        assert_eq!(runs(&bed, 2), [(0, 7), (7, 15)]);
        assert_eq!(runs(&[5, 1, 1, 1, 1, 1, 5], 3), [(0, 1), (1, 6), (6, 7)]);
        assert_eq!(runs(&[9, 1, 1], 2), [(0, 1), (1, 3)]);
        assert_eq!(runs(&[0, 0, 0], 2), [(0, 0), (0, 3)]);
        assert_eq!(runs(&[4], 1), [(0, 1)]);
    }

    #[test]
    fn each_thread_does_its_own_run_in_order_then_the_others_from_their_ends() {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let own = runs(&[1; 15], 2);
        for _ in 0..20 {
            let by_thread = Mutex::new(vec![Vec::new(); 2]);
            pool.install(|| {
                map_blocks(
                    (0..15usize).collect(),
                    |_| 1,
                    |i| {
                        std::thread::sleep(std::time::Duration::from_micros(200));
                        by_thread.lock().unwrap()[rayon::current_thread_index().unwrap()].push(i)
                    },
                )
            });
            for (home, seq) in by_thread.into_inner().unwrap().into_iter().enumerate() {
                let (lo, hi) = own[home];
                let mine = seq.iter().take_while(|&&i| (lo..hi).contains(&i)).count();
                assert!(seq[..mine].iter().copied().eq(lo..lo + mine), "thread {home}: {seq:?}");
                let helped = &seq[mine..];
                assert!(helped.iter().all(|i| !(lo..hi).contains(i)), "thread {home}: {seq:?}");
                assert!(helped.windows(2).all(|w| w[0] > w[1]), "thread {home}: {seq:?}");
            }
        }
    }
}
