//! The force curve of an indentation: the z-force of the particles on the
//! tip at every step, filtered through the cantilever's transfer function
//! (paper Appendix A.1, Eq. 30) at every step, sampled evenly over the run,
//! and read for the quantities the paper discusses (Figure 6): the pull-off
//! force, the sawtooth peaks, and where the tip last carried a load.
//!
//! Sign: the force is the one the particles exert on the tip, +z upward, so
//! an aggregate that pulls the retracting tip back toward the substrate
//! gives a negative force; "attraction" below is minus that force.

use analysis::AfmFilter;
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// One sample of `force_curve.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Simulated time, s.
    pub t: f64,
    /// Height of the tip's apex, m.
    pub tip_z: f64,
    /// Displacement of the tip from its start along z, m (Eq. 25 integrated).
    pub displacement: f64,
    /// z-force of the particles on the tip at this step, N.
    pub force: f64,
    /// The same through the cantilever filter (Eq. 30), N.
    pub filtered: f64,
}

/// Header of `force_curve.csv`.
pub const CURVE_HEADER: &str = "t,tip_z,tip_displacement,force,filtered_force";

/// `force_curve.csv`: the header and one line per sample, shortest
/// round-trip floats.
pub fn curve_csv(points: &[CurvePoint]) -> String {
    let mut s = String::with_capacity(80 * (points.len() + 1));
    s.push_str(CURVE_HEADER);
    s.push('\n');
    for p in points {
        let _ = writeln!(
            s,
            "{:e},{:e},{:e},{:e},{:e}",
            p.t, p.tip_z, p.displacement, p.force, p.filtered
        );
    }
    s
}

/// The recorder's state, advanced at every step and saved in checkpoints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recorder {
    /// The cantilever filter (Eq. 30, exact for a force held over each step).
    pub filter: FilterState,
    /// Force of the last step, held over the next step by the filter, N.
    pub last_force: f64,
    /// Samples so far.
    pub points: Vec<CurvePoint>,
    /// Index of the next sample (0..=samples).
    pub next: u64,
    /// Step of the next sample (`u64::MAX` after the last).
    pub next_step: u64,
    /// Largest attraction (minus the filtered force) over every step, N,
    /// and the displacement where it occurred, m.
    pub pull_off: (f64, f64),
    /// (dt, exp(-omega0 dt)) of the last step.
    #[serde(skip)]
    decay: (f64, f64),
}

/// [`AfmFilter`]'s state as plain values (for checkpoints).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FilterState {
    /// Natural angular frequency, rad/s.
    pub omega0: f64,
    /// First section's output, N.
    pub x1: f64,
    /// Apparent force, N.
    pub g: f64,
}

impl Recorder {
    /// A recorder at rest on `force0`, the force at the start (the filter
    /// settled there, so a constant force passes unchanged).
    pub fn new(omega0: f64, force0: f64) -> Self {
        Self {
            filter: FilterState {
                omega0,
                x1: force0,
                g: force0,
            },
            last_force: force0,
            points: Vec::new(),
            next: 0,
            next_step: 0,
            pull_off: (f64::NEG_INFINITY, 0.0),
            decay: (0.0, 0.0),
        }
    }

    /// Advance by one step of `dt` to a state where the tip feels `force`:
    /// the filter sees the previous step's force held over the step (the
    /// force a DEM step applies; zero-order hold, as
    /// [`analysis::afm_filter_uniform`] over the whole record). Returns the
    /// filtered force.
    #[inline]
    pub fn step(&mut self, force: f64, dt: f64, displacement: f64) -> f64 {
        let mut f = AfmFilter::from_state(self.filter.omega0, self.filter.x1, self.filter.g);
        let g = f.step_decayed(self.last_force, dt, self.decay(dt));
        (self.filter.x1, self.filter.g) = f.state();
        self.last_force = force;
        if -g > self.pull_off.0 {
            self.pull_off = (-g, displacement);
        }
        g
    }
}

impl Recorder {
    /// exp(-omega0 dt), computed once per dt.
    #[inline]
    fn decay(&mut self, dt: f64) -> f64 {
        if self.decay.0 != dt {
            self.decay = (dt, (-self.filter.omega0 * dt).exp());
        }
        self.decay.1
    }
}

/// Local maxima of the attraction `a` (minus the filtered force) that rise
/// above `drop` and from which it falls by more than `drop` before rising
/// above them again: the sawtooth peaks. A hysteresis walk, so noise
/// smaller than `drop` makes no peak. Returns the indices of the peaks.
pub fn sawtooth_peaks(a: &[f64], drop: f64) -> Vec<usize> {
    let mut peaks = Vec::new();
    // Rising: the highest point since the last valley; falling: the lowest since the last peak.
    let (mut rising, mut best, mut at) = (true, f64::NEG_INFINITY, 0usize);
    for (k, &x) in a.iter().enumerate() {
        if !x.is_finite() {
            continue;
        }
        if rising {
            if x > best {
                (best, at) = (x, k);
            } else if x < best - drop && best > drop {
                peaks.push(at);
                (rising, best) = (false, x);
            }
        } else if x < best {
            best = x;
        } else if x > best + drop {
            (rising, best, at) = (true, x, k);
        }
    }
    peaks
}

/// The last sample at which the filtered force exceeds `threshold` in
/// magnitude: where the tip last carried a load.
pub fn last_loaded(points: &[CurvePoint], threshold: f64) -> Option<&CurvePoint> {
    points.iter().rev().find(|p| p.filtered.abs() > threshold)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peaks_need_a_drop_larger_than_the_threshold() {
        // Three teeth of heights 1, 0.8 and 0.5 with noise of 0.05.
        let mut a = Vec::new();
        for (k, h) in [1.0, 0.8, 0.5].into_iter().enumerate() {
            for s in 0..=20 {
                let noise = 0.05 * ((s * 7 + k) % 3) as f64 / 2.0;
                a.push(h * s as f64 / 20.0 + noise);
            }
            a.push(0.0);
        }
        assert_eq!(sawtooth_peaks(&a, 0.1).len(), 3);
        // A threshold above the smallest tooth drops it; above the largest, all.
        assert_eq!(sawtooth_peaks(&a, 0.6).len(), 2);
        assert_eq!(sawtooth_peaks(&a, 1.2).len(), 0);
        // Noise (peak to peak 0.16) is no peak for a larger drop; for a
        // smaller one each of its 20 cycles is a tooth.
        let noise: Vec<f64> = (0..100).map(|k| 0.3 + 0.04 * ((k % 5) as f64)).collect();
        assert!(sawtooth_peaks(&noise, 0.2).is_empty());
        assert_eq!(sawtooth_peaks(&noise, 0.1).len(), 19);
    }

    #[test]
    fn the_recorder_filters_as_the_whole_record_would_be() {
        let (w0, dt) = (4.4e8, 5e-12);
        let force: Vec<f64> = (0..3000)
            .map(|k| (k as f64 * 0.013).sin() * 1e-9 + if k > 1500 { -2e-9 } else { 0.0 })
            .collect();
        let whole = analysis::afm_filter_uniform(&force, dt, w0);
        let mut r = Recorder::new(w0, force[0]);
        for k in 1..force.len() {
            let g = r.step(force[k], dt, 0.0);
            // The same operations in the same order: equal to the last bit.
            assert_eq!(g, whole[k], "step {k}");
        }
        assert_eq!(
            r.pull_off.0,
            whole.iter().map(|g| -g).fold(f64::NEG_INFINITY, f64::max)
        );
    }
}
