//! Offline path compensation by iterative mirroring (the "path modification" step of the paper's Fig. 1;
//! its ref. \[24\], the modified mirroring approach).
//!
//! After a co-simulation, the error at each path node H_i is read from the run: e_i = e(s_i), the error
//! e = nominal − actual of the step whose commanded abscissa passes s_i (linear interpolation in s over the
//! samples where s increases). Each node's POSITION is then moved against the deflection:
//!
//! ```text
//!     δ_i ← δ_i + λ · ē_i          (commanded node = nominal node + δ_i; orientation unchanged)
//! ```
//!
//! where ē_i is e_i averaged over a short window in s (`smoothing`): the update targets the steady-state error;
//! the vibration of the robot's lightly damped low modes (10–40 Hz) cannot be cancelled by moving nodes and
//! would only be re-excited. Only nodes within `cut_margin` of the cutting interval move (the metrics are taken
//! over the cut, and in the air the error is vibration only).
//!
//! so that, if the robot's deviation at a node does not change when the command moves a little (quasi-static,
//! linear stiffness), one iteration with λ = 1 cancels the steady-state error and later iterations remove the
//! remaining part geometrically. The path parameterisation is unchanged: s stays the nominal abscissa, so the
//! speed profile, overlays and error reference are untouched (see `trajectory::Path::set_node_displacements`).
//! The loop stops after `max_iterations` or as soon as the accumulated error (Eq. 7) stops improving; the best
//! iterate is kept.

use nalgebra::Vector3;
use trajectory::{Trajectory, TrajectoryError};

use crate::metrics::ErrorSample;

pub use job::CompensationMethod;

/// Compensation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompensationParams {
    /// Update law of the compensation stage (the feedrate stage re-compensates its sections with the same law:
    /// ILC steps with this stage's identified model, or mirroring).
    /// Default ILC.
    pub method: CompensationMethod,
    /// Step lengths of the ILC's line search after a rejected α = 1 ([`crate::line_search`]). Default
    /// halving.
    pub line_search: crate::line_search::LineSearch,
    /// Largest number of mirroring iterations (co-simulations after the reference run). Default 6.
    pub max_iterations: usize,
    /// Relaxation factor λ (–), 0 < λ ≤ 1.5. Default 1.
    pub relaxation: f64,
    /// Relative improvement of the accumulated error below which the loop stops (–). Default 0.01.
    pub min_improvement: f64,
    /// Width of the centred moving average applied in s to the node errors before the update (m). It keeps the
    /// quasi-static (steady-state) part and filters the vibration of the lightly damped low modes, which a
    /// position update cannot cancel and would only re-excite. Default 2e-3 (≈ 0.05 s at 37.5 mm/s).
    pub smoothing: f64,
    /// Nodes farther than this from the cutting interval (in s) are left alone (m): in the air the error is only
    /// vibration. Default 1e-3.
    pub cut_margin: f64,
}

impl Default for CompensationParams {
    fn default() -> Self {
        Self {
            method: CompensationMethod::default(),
            line_search: Default::default(),
            max_iterations: 6,
            relaxation: 1.0,
            min_improvement: 0.01,
            smoothing: 2e-3,
            cut_margin: 1e-3,
        }
    }
}

/// Error vector of a run interpolated at abscissae `s_nodes` (m). Only samples where s strictly increases are
/// used (the standstill at the ends carries no information on the path); nodes outside the covered range take
/// the nearest sample's error.
fn errors_at(s_nodes: &[f64], recs: &[ErrorSample]) -> Vec<Vector3<f64>> {
    let mut s = Vec::with_capacity(recs.len());
    let mut e = Vec::with_capacity(recs.len());
    for r in recs {
        if s.last().is_none_or(|last: &f64| r.s > *last) {
            s.push(r.s);
            e.push(r.error());
        }
    }
    if s.is_empty() {
        return vec![Vector3::zeros(); s_nodes.len()];
    }
    s_nodes
        .iter()
        .map(|&x| {
            let k = s.partition_point(|v| *v < x);
            if k == 0 {
                e[0]
            } else if k >= s.len() {
                e[s.len() - 1]
            } else {
                let w = (x - s[k - 1]) / (s[k] - s[k - 1]);
                e[k - 1] * (1.0 - w) + e[k] * w
            }
        })
        .collect()
}

/// Centred moving average of node values over `width` in s (nodes are evenly spaced or nearly so; the window
/// shrinks symmetrically at the path ends).
fn smooth_in_s(s_nodes: &[f64], v: &[Vector3<f64>], width: f64) -> Vec<Vector3<f64>> {
    if width <= 0.0 {
        return v.to_vec();
    }
    let n = s_nodes.len();
    (0..n)
        .map(|i| {
            let half = (width / 2.0)
                .min(s_nodes[i] - s_nodes[0])
                .min(s_nodes[n - 1] - s_nodes[i]);
            let (mut sum, mut k) = (Vector3::zeros(), 0.0);
            for j in 0..n {
                if (s_nodes[j] - s_nodes[i]).abs() <= half + 1e-12 {
                    sum += v[j];
                    k += 1.0;
                }
            }
            sum / k
        })
        .collect()
}

/// One mirroring update of the trajectory's path from a run's records: δ_i ← δ_i + λ·ē_i for the nodes within
/// `cut_margin` of the cutting interval, ē the node error smoothed over `smoothing` in s.
pub fn mirror(
    traj: &mut Trajectory,
    recs: &[ErrorSample],
    p: &CompensationParams,
) -> Result<(), TrajectoryError> {
    let range = cut_range(recs).map(|(a, b)| (a - p.cut_margin, b + p.cut_margin));
    match range {
        Some(r) => mirror_in(traj, recs, p, &[r]),
        None => Ok(()),
    }
}

/// s-range of the cutting interval of a run.
pub fn cut_range(recs: &[ErrorSample]) -> Option<(f64, f64)> {
    let a = recs.iter().position(|r| r.in_cut)?;
    let b = recs.iter().rposition(|r| r.in_cut)?;
    Some((recs[a].s, recs[b].s))
}

/// Mirroring restricted to nodes inside the sections `[s_a, s_b]` (feedrate stage: re-compensation where the
/// speed changed, the rest of the path keeps its compensation).
pub fn mirror_in(
    traj: &mut Trajectory,
    recs: &[ErrorSample],
    p: &CompensationParams,
    sections: &[(f64, f64)],
) -> Result<(), TrajectoryError> {
    let relaxation = p.relaxation;
    let s_nodes: Vec<f64> = traj.path.node_abscissae().to_vec();
    let errs = smooth_in_s(&s_nodes, &errors_at(&s_nodes, recs), p.smoothing);
    let d: Vec<Vector3<f64>> = traj
        .path
        .node_displacements()
        .iter()
        .zip(&errs)
        .zip(&s_nodes)
        .map(|((d, e), s)| {
            if sections.iter().any(|(a, b)| s >= a && s <= b) {
                d + e * relaxation
            } else {
                *d
            }
        })
        .collect();
    traj.path.set_node_displacements(&d)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(s: f64, err_y: f64) -> ErrorSample {
        ErrorSample {
            t: 0.0,
            s,
            error: Vector3::new(0.0, err_y, 0.0),
            in_cut: false,
        }
    }

    #[test]
    fn interpolation_in_s_skips_standstill() {
        // Standstill at s = 0 with a large error first: ignored after the first sample.
        let recs = vec![
            rec(0.0, 1.0),
            rec(0.0, 5.0),
            rec(1.0, 3.0),
            rec(2.0, 5.0),
            rec(2.0, 9.0),
        ];
        let e = errors_at(&[-1.0, 0.5, 1.5, 2.0, 3.0], &recs);
        let y: Vec<f64> = e.iter().map(|v| v.y).collect();
        assert_eq!(y, vec![1.0, 2.0, 4.0, 5.0, 5.0]);
    }
}
