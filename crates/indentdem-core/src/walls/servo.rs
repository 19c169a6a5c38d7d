//! [`PistonServo`]: the pre-consolidation drive of SPEC §3 stage 3.
//!
//! The piston (a plane wall whose normal points into the bed) moves along its normal at
//! `speed` until the mean of its compressive force over the last `window` steps reaches
//! `target_force`, then back at the same speed until that mean is zero (no particle has
//! touched it for a whole window), then it stops ([`ServoPhase::Done`]). Averaging over a
//! window keeps a single-step spike from ending a phase. The state is updated at the end
//! of every step and checkpointed with its wall, so the drive does not depend on how a run
//! is cut into chunks.

use crate::error::{require_positive, Error, Result};
use serde::{Deserialize, Serialize};

/// Phase of the piston drive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ServoPhase {
    /// Moving into the bed.
    Loading,
    /// Moving back out of the bed.
    Unloading,
    /// Stopped: the piston carries no load.
    Done,
}

/// A piston drive with a moving-average force window.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PistonServo {
    /// Speed along the wall normal [m/s], in both phases.
    pub speed: f64,
    /// Mean compressive force that ends loading [N] (target stress × piston area).
    pub target_force: f64,
    /// Length of the averaging window [steps].
    pub window: u32,
    /// Current phase.
    pub phase: ServoPhase,
    /// Mean compressive force over the last `window` steps (fewer at the start) [N].
    pub mean_force: f64,
    /// Largest `mean_force` seen [N].
    pub peak_mean_force: f64,
    /// Distance moved into the bed at the end of loading [m].
    pub travel_at_peak: f64,
    /// Signed distance moved along the normal so far [m] (into the bed positive).
    pub travel: f64,
    /// Compressive forces of the last steps, a ring buffer [N].
    recent: Vec<f64>,
    /// Next write position in `recent`.
    head: usize,
}

impl PistonServo {
    /// A drive starting in [`ServoPhase::Loading`].
    pub fn new(speed: f64, target_force: f64, window: u32) -> Result<Self> {
        require_positive("servo.speed", speed, "m/s")?;
        require_positive("servo.target_force", target_force, "N")?;
        if window == 0 {
            return Err(Error::invalid("servo.window", window, "must be at least 1 step"));
        }
        Ok(PistonServo {
            speed,
            target_force,
            window,
            phase: ServoPhase::Loading,
            mean_force: 0.0,
            peak_mean_force: 0.0,
            travel_at_peak: 0.0,
            travel: 0.0,
            recent: Vec::with_capacity(window as usize),
            head: 0,
        })
    }

    /// Signed speed along the wall normal [m/s] for the current phase (into the bed positive).
    pub fn normal_speed(&self) -> f64 {
        match self.phase {
            ServoPhase::Loading => self.speed,
            ServoPhase::Unloading => -self.speed,
            ServoPhase::Done => 0.0,
        }
    }

    /// Record the compressive force of the step just taken [N] and the distance moved
    /// along the normal in it [m]; switch phase when due.
    pub fn update(&mut self, force: f64, moved: f64) {
        self.travel += moved;
        if self.recent.len() < self.window as usize {
            self.recent.push(force);
        } else {
            self.recent[self.head] = force;
        }
        self.head = (self.head + 1) % self.window as usize;
        // Sum in chronological order, so the mean depends only on the window's contents.
        let n = self.recent.len();
        let start = if n < self.window as usize { 0 } else { self.head };
        let sum: f64 = (0..n).map(|k| self.recent[(start + k) % n]).sum();
        self.mean_force = sum / n as f64;
        if self.mean_force > self.peak_mean_force {
            self.peak_mean_force = self.mean_force;
        }
        let full = n == self.window as usize;
        match self.phase {
            ServoPhase::Loading if full && self.mean_force >= self.target_force => {
                self.phase = ServoPhase::Unloading;
                self.travel_at_peak = self.travel;
            }
            ServoPhase::Unloading if full && self.mean_force <= 0.0 => self.phase = ServoPhase::Done,
            _ => {}
        }
    }
}
