//! Per-stage timers of the step, for the benchmark and the live steps/s display.

use std::time::Instant;

/// Wall-clock nanoseconds spent in each stage of [`crate::world::World::step`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StageCounters {
    /// Steps taken.
    pub steps: u64,
    /// Neighbour-list rebuilds (grid, pair list, wall candidates, spatial sort).
    pub rebuilds: u64,
    /// First half kick and drift, and the walls' advance (the kick and drift are counted
    /// in `gather_ns` when the previous step's last pass did them ahead).
    pub integrate_ns: u64,
    /// Neighbour-list rebuilds.
    pub neighbor_ns: u64,
    /// Particle–particle contact forces.
    pub pairs_ns: u64,
    /// Particle–wall contact forces and wall loads.
    pub walls_ns: u64,
    /// Summing contact forces per particle, the second half kick and the wall loads (and
    /// the next step's first half kick and drift, when done ahead). A step that runs ahead
    /// does this for a block right after the block's pair pass where it can (every block
    /// on one thread); the time of those parts, summed over the threads and divided by
    /// their number, is counted here, the rest in `pairs_ns`.
    pub gather_ns: u64,
}

/// A running stopwatch for [`StageCounters`].
pub(crate) struct Lap(Instant);

impl Lap {
    pub(crate) fn start() -> Self {
        Lap(Instant::now())
    }
    /// Nanoseconds since the last lap; restarts the watch.
    pub(crate) fn lap(&mut self) -> u64 {
        let now = Instant::now();
        let ns = (now - self.0).as_nanos() as u64;
        self.0 = now;
        ns
    }
}
