//! The decimation of a robot program built window by window, so that exporting a long program holds one window
//! of its setpoints, not all of them (`robot-proc export` on a 10-minute program's 9.75 M setpoints: BENCHMARKS.md,
//! "The robot program of a long program, streamed").
//!
//! The setpoints are taken in windows of at most [`WINDOW_STEPS`] steps; consecutive windows share one step (the
//! last of a window is the first of the next). Each window is decimated on its own by
//! [`crate::export::decimate_by`] (Douglas–Peucker) with its two ends and its changes of the machine state as
//! anchors, so a window's end is always a kept point: every setpoint is still within the tolerance of the
//! polyline (each lies between two kept points of its own window), at the cost of at most one point per window
//! more than a decimation of the whole program. A program of at most one window is decimated exactly as a whole.
//! What the program writers need ([`crate::export::val3_text`], [`crate::export_rapid::rapid_text`]) is kept per
//! kept point ([`KeptPoint`]): its step, joint solution, the largest commanded feed into it, whether the machine
//! state changes there; and, over every window, the largest distance of a setpoint to the polyline.

use nalgebra::Vector3;

use crate::export::{decimate_by, point_segment, ExportStep};
use crate::kinematics::NUM_JOINTS;

/// Setpoints of one window at most (26 s of program at a 0.1 ms step; ≈ 38 MB of steps and joint solutions).
pub const WINDOW_STEPS: usize = 1 << 18;

/// The position (m) of a setpoint as a program stores it.
pub type Written = fn(&Vector3<f64>) -> Vector3<f64>;

/// A point the decimation kept, with what a program writes of it.
#[derive(Debug, Clone, PartialEq)]
pub struct KeptPoint {
    /// The index of its step in the program (0-based: the setpoint file's data row).
    pub index: usize,
    /// The step.
    pub step: ExportStep,
    /// Its joint solution (rad).
    pub q: [f64; NUM_JOINTS],
    /// The largest commanded feed (m/s) over the steps after the kept point before, up to this one (0 for the
    /// first point).
    pub feed_in: f64,
    /// The machine state (tool, spindle) differs from that of the step before.
    pub change: bool,
}

/// The decimation of a program, window by window ([`Decimation::push`]).
#[derive(Debug, Clone)]
pub struct Decimation {
    tol_m: f64,
    tol_rad: f64,
    /// The position of a kept point as the program stores it (RAPID's single precision), if it differs.
    written: Option<Written>,
    /// The kept points, in order.
    pub kept: Vec<KeptPoint>,
    /// Largest distance (m) from a setpoint to the polyline through the kept points (as written), and from a
    /// kept point as written to its setpoint.
    pub deviation: f64,
    /// Steps decimated so far.
    pub steps: usize,
}

impl Decimation {
    /// A decimation within `tol_m` (m) of the polyline and `tol_rad` of the interpolated orientation
    /// ([`crate::export::decimate`]); `written`: the position of a kept point as the program stores it, when
    /// it differs from the setpoint's.
    pub fn new(tol_m: f64, tol_rad: f64, written: Option<Written>) -> Self {
        Self {
            tol_m,
            tol_rad,
            written,
            kept: Vec::new(),
            deviation: 0.0,
            steps: 0,
        }
    }

    /// Decimate the next window: `steps` with their joint solutions `q`, `steps[0]` being program step
    /// `first`. After the first window, `steps[0]` must be the last step of the window before (`first` its
    /// index): it is that window's last kept point.
    pub fn push(&mut self, first: usize, steps: &[ExportStep], q: &[[f64; NUM_JOINTS]]) {
        let n = steps.len().min(q.len());
        if n == 0 || (!self.kept.is_empty() && n < 2) {
            return;
        }
        let changes: Vec<usize> = (1..n)
            .filter(|&i| steps[i].machine != steps[i - 1].machine)
            .collect();
        let kept = decimate_by(n, |i| &steps[i].pose, self.tol_m, self.tol_rad, &changes);
        let raw = |i: usize| steps[i].pose.translation.vector;
        let at = |i: usize| self.written.map_or_else(|| raw(i), |w| w(&raw(i)));
        let mut dev = self.deviation;
        if self.written.is_some() {
            for &i in &kept {
                dev = dev.max((at(i) - raw(i)).norm());
            }
        }
        if self.kept.is_empty() {
            self.kept.push(point(first, steps, q, 0, 0.0, false));
        }
        for w in kept.windows(2) {
            let (a, b) = (w[0], w[1]);
            let (pa, pb) = (at(a), at(b));
            for i in a..=b {
                let p = if i == a || i == b { at(i) } else { raw(i) };
                dev = dev.max(point_segment(&p, &pa, &pb).0);
            }
            let feed = steps[a + 1..=b].iter().map(|s| s.feed).fold(0.0, f64::max);
            let change = changes.binary_search(&b).is_ok();
            self.kept.push(point(first, steps, q, b, feed, change));
        }
        self.deviation = dev;
        self.steps = first + n;
    }

    /// The speed levels of the moves: the distinct tool speeds (0.1 mm/s, ascending; the largest commanded feed
    /// into a point, rounded up, at least 1), and for the move into each point after the first the index of its
    /// level.
    pub fn feed_levels(&self) -> (Vec<u64>, Vec<usize>) {
        let speed: Vec<u64> = self
            .kept
            .iter()
            .skip(1)
            .map(|p| feed_level(p.feed_in))
            .collect();
        let mut levels = speed.clone();
        levels.sort_unstable();
        levels.dedup();
        let moves = speed
            .iter()
            .map(|v| levels.binary_search(v).unwrap_or(0))
            .collect();
        (levels, moves)
    }
}

fn point(
    first: usize,
    steps: &[ExportStep],
    q: &[[f64; NUM_JOINTS]],
    i: usize,
    feed_in: f64,
    change: bool,
) -> KeptPoint {
    KeptPoint {
        index: first + i,
        step: steps[i].clone(),
        q: q[i],
        feed_in,
        change,
    }
}

/// The tool speed of the move into a kept point, in units of 0.1 mm/s (at least 1): its largest commanded feed
/// rounded up.
fn feed_level(feed_in: f64) -> u64 {
    ((feed_in * 1e4 - 1e-6).ceil().max(1.0)) as u64
}
