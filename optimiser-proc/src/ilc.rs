//! Model-based iterative learning control (ILC) of the commanded path, for robots whose lightly damped modes
//! make the paper's mirroring diverge.
//!
//! Mirroring is the P-type ILC update δ_{k+1} = δ_k + λ e_k (Bristow, Tharayil, Alleyne, "A survey of iterative
//! learning control", IEEE Control Systems 26(3), 2006, §"P-type"). With the command offset u = δ(s(t)) and the
//! TCP deviation y = actual − nominal = −e, a linear model of one run is y = G u + d: G the command-to-TCP
//! dynamics of the robot UNDER CUTTING (the engagement, hence the force, changes with the command), d the
//! deviation of the nominal command. Mirroring then gives y_{k+1} = (I − λG) y_k: it converges only where
//! |1 − λ G(jω)| < 1, which fails near a lightly damped mode excited by the tool entry (the ringing is fed back
//! into the command at resonance).
//!
//! Here the update is the NORM-OPTIMAL ILC (Amann, Owens, Rogers, "Iterative learning control for discrete-time
//! systems with exponential rate of convergence", IEE Proc. Control Theory Appl. 143(2), 1996):
//!
//! ```text
//!     Δδ = argmin ‖y_k + Ĝ Φ Δδ‖² + ρ ‖Δδ‖²,      δ_{k+1} = δ_k + α Δδ
//! ```
//!
//! over the node displacements Δδ of the compensated sections, where Φ maps node displacements to the command
//! offset in time (the path's own interpolation of node displacements, evaluated at the run's samples) and Ĝ is
//! a per-axis causal FIR model of the command-to-TCP dynamics IDENTIFIED from the runs themselves: every pair of
//! runs on the same speed profile gives Δy = G Δu (exactly the robot process's linearised response, the cutting
//! feedback included, whatever robot process is plugged in). The FIR taps solve the least-squares (Wiener)
//! normal equations built from the auto- and cross-correlations of Δu and Δy (Ljung, *System Identification*,
//! 2nd ed., §7.3), with a small ridge. The minimisation is solved by its normal
//! equations, banded (a node's offset reaches the TCP over the model's length only) and factorised directly
//! ([`crate::ilc_band`]; conjugate gradients before: 34 s an axis at a 10-minute program's size, 0.9 s now). For the
//! model the update is a
//! contraction for any ρ > 0: ‖y_{k+1}‖ ≤ ‖y_k‖ (the convergence condition |1 − L G| < 1 with
//! L = (ΦᵀĜᵀĜΦ + ρI)⁻¹ΦᵀĜᵀ holds wherever Ĝ = G; ρ is the robustness filter Q, it damps the directions the
//! data did not excite). For the true system it is checked: α = 1, ½, ¼ (line search) until the accumulated
//! error (Eq. 7) decreases, so no accepted iteration is worse than the last.
//!
//! Before a model exists (the first iteration) the step is the mirroring one; its run provides the first pair.
//! If the identified model does not explain the data (fit below [`MIN_FIT`]), the update falls back to
//! mirroring.

use nalgebra::{DMatrix, DVector, Vector3};
use trajectory::{Trajectory, TrajectoryError};

use crate::metrics::ErrorSample;

/// Sampling interval of the identification and of the update (s).
pub const SAMPLE_S: f64 = 2e-3;
/// Length of the FIR model (s): longer than the decay of the robot's low modes at the samples' resolution.
pub const MODEL_S: f64 = 0.8;
/// Fraction of ‖Δy‖² the model must explain to be used.
pub const MIN_FIT: f64 = 0.5;

/// Command offsets u and TCP deviations y of one run, per axis, sampled every [`SAMPLE_S`].
#[derive(Debug, Clone, PartialEq)]
pub struct Signals {
    /// Commanded abscissa of each sample (m).
    pub s: Vec<f64>,
    /// u = commanded − nominal (m), per axis.
    pub u: [Vec<f64>; 3],
    /// y = actual − nominal (m), per axis.
    pub y: [Vec<f64>; 3],
}

impl Signals {
    /// Keep the first `n` samples.
    pub fn truncate(&mut self, n: usize) {
        self.s.truncate(n);
        for a in 0..3 {
            self.u[a].truncate(n);
            self.y[a].truncate(n);
        }
    }

    /// Append the signals of the run's next steps.
    pub fn append(&mut self, next: Signals) {
        self.s.extend(next.s);
        for a in 0..3 {
            self.u[a].extend_from_slice(&next.u[a]);
            self.y[a].extend_from_slice(&next.y[a]);
        }
    }
}

/// The decimation stride of a run with time step `dt` (s).
pub fn stride(dt: f64) -> usize {
    ((SAMPLE_S / dt).round() as usize).max(1)
}

impl Signals {
    /// Samples every `stride`-th step of a run of `traj`: the command u = p(s) − p_nominal(s) is the
    /// trajectory's own (the setpoint position at the step's s), the response y = −e.
    pub fn from_samples(traj: &Trajectory, samples: &[ErrorSample], stride: usize) -> Self {
        Self::from_samples_at(traj, samples, 0, stride)
    }

    /// [`Self::from_samples`] of the steps `first`.. of a run, `samples` holding those steps: the samples whose
    /// step is a multiple of `stride`, so that the signals of a run's parts, appended ([`Self::append`]), are
    /// those of the whole run.
    pub fn from_samples_at(
        traj: &Trajectory,
        samples: &[ErrorSample],
        first: usize,
        stride: usize,
    ) -> Self {
        let stride = stride.max(1);
        let mut out = Signals {
            s: Vec::new(),
            u: Default::default(),
            y: Default::default(),
        };
        let skip = (stride - first % stride) % stride;
        for r in samples.iter().skip(skip).step_by(stride) {
            out.s.push(r.s);
            let u = traj.path.position(r.s) - traj.path.nominal_position(r.s);
            let y = -r.error;
            for a in 0..3 {
                out.u[a].push(u[a]);
                out.y[a].push(y[a]);
            }
        }
        out
    }
}

/// Per-axis causal FIR model y(n) = Σ_i h_i u(n − i) of the command-to-TCP dynamics.
#[derive(Debug, Clone, PartialEq)]
pub struct Fir {
    /// Taps per axis.
    pub taps: [Vec<f64>; 3],
    /// Fraction of ‖Δy‖² explained, per axis (1 = perfect).
    pub fit: [f64; 3],
}

impl Fir {
    /// Whether the model explains the data on at least one axis ([`MIN_FIT`]).
    pub fn usable(&self) -> bool {
        self.fit.iter().any(|v| *v >= MIN_FIT)
    }

    /// The model's step on the axes it explains, `fallback` on the others (node by node).
    pub fn masked(&self, model: &[Vector3<f64>], fallback: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        model
            .iter()
            .zip(fallback)
            .map(|(m, f)| Vector3::from_fn(|a, _| if self.fit[a] >= MIN_FIT { m[a] } else { f[a] }))
            .collect()
    }
}

/// Outputs of [`convolve`] summed at once (independent sums, one per output).
const BLOCK: usize = 8;

/// Causal convolution (h ∗ x)(n) = Σ_i h_i x(n − i), same length as x.
pub fn convolve(h: &[f64], x: &[f64]) -> Vec<f64> {
    let len = x.len();
    let mut y = vec![0.0; len];
    // The outputs whose sum has every tap (n ≥ taps − 1) [`BLOCK`] at a time: independent sums, each in the
    // order of the one-at-a-time loop (bit for bit its result, `tests::blocked_products_are_the_plain_ones`),
    // so the additions overlap instead of waiting on each other.
    let full = h.len().saturating_sub(1).min(len);
    for (n, yn) in y.iter_mut().enumerate().take(full) {
        let mut acc = 0.0;
        for i in 0..=n {
            acc += h[i] * x[n - i];
        }
        *yn = acc;
    }
    let mut n = full;
    while n + BLOCK <= len {
        let mut acc = [0.0; BLOCK];
        for (i, hi) in h.iter().enumerate() {
            let xs = &x[n - i..n - i + BLOCK];
            for (a, xv) in acc.iter_mut().zip(xs) {
                *a += hi * xv;
            }
        }
        y[n..n + BLOCK].copy_from_slice(&acc);
        n += BLOCK;
    }
    for (k, yk) in y.iter_mut().enumerate().skip(n) {
        let mut acc = 0.0;
        for (i, hi) in h.iter().enumerate() {
            acc += hi * x[k - i];
        }
        *yk = acc;
    }
    y
}

/// Identifies the FIR model from pairs of runs on the same time base (Δu = u_b − u_a, Δy = y_b − y_a): per axis
/// the least-squares taps of `n_taps` length, ridge 1e-6 of the input power. `None` without usable data.
pub fn identify(pairs: &[(&Signals, &Signals)], n_taps: usize) -> Option<Fir> {
    // The three axes are independent: one thread each (the same sums in the same order as one after the other).
    let axes: Vec<Option<(Vec<f64>, f64)>> = on_axes(|a| identify_axis(pairs, a, n_taps));
    let mut taps: [Vec<f64>; 3] = Default::default();
    let mut fit = [0.0; 3];
    for (a, r) in axes.into_iter().enumerate() {
        let (h, f) = r?;
        taps[a] = h;
        fit[a] = f;
    }
    Some(Fir { taps, fit })
}

/// `f(0)`, `f(1)`, `f(2)` on three threads (a panic in one is raised again here).
fn on_axes<R: Send>(f: impl Fn(usize) -> R + Sync) -> Vec<R> {
    std::thread::scope(|sc| {
        let f = &f;
        let hs: Vec<_> = (0..3).map(|a| sc.spawn(move || f(a))).collect();
        hs.into_iter()
            .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    })
}

/// The taps of axis `a` and the fraction of ‖Δy‖² they explain ([`identify`]).
fn identify_axis(
    pairs: &[(&Signals, &Signals)],
    a: usize,
    n_taps: usize,
) -> Option<(Vec<f64>, f64)> {
    let mut r = DMatrix::<f64>::zeros(n_taps, n_taps);
    let mut p = DVector::<f64>::zeros(n_taps);
    let mut diffs = Vec::new();
    for (ra, rb) in pairs {
        let n = ra.u[a].len().min(rb.u[a].len());
        let du: Vec<f64> = (0..n).map(|k| rb.u[a][k] - ra.u[a][k]).collect();
        let dy: Vec<f64> = (0..n).map(|k| rb.y[a][k] - ra.y[a][k]).collect();
        // Exact normal equations of the causal regression (zero input before the first sample), in
        // O(n·taps + taps³): R_ij = Σ_{k=j}^{n−1} Δu(k−i) Δu(k−j) (j ≥ i, d = j − i) is the full lag-d
        // autocorrelation less its last i products.
        let full: Vec<f64> = (0..n_taps)
            .map(|d| (0..n.saturating_sub(d)).map(|m| du[m + d] * du[m]).sum())
            .collect();
        for i in 0..n_taps {
            for j in i..n_taps {
                let d = j - i;
                let mut tail = 0.0;
                for m in n.saturating_sub(j)..n.saturating_sub(d) {
                    tail += du[m + d] * du[m];
                }
                r[(i, j)] += full[d] - tail;
            }
            let mut acc = 0.0;
            for k in i..n {
                acc += dy[k] * du[k - i];
            }
            p[i] += acc;
        }
        diffs.push((du, dy));
    }
    for i in 0..n_taps {
        for j in 0..i {
            r[(i, j)] = r[(j, i)];
        }
    }
    let power = r.diagonal().mean();
    if !(power > 0.0 && power.is_finite()) {
        return None;
    }
    for i in 0..n_taps {
        r[(i, i)] += 1e-6 * power;
    }
    let h = r.cholesky()?.solve(&p);
    let h: Vec<f64> = h.iter().copied().collect();
    let (mut res, mut tot) = (0.0, 0.0);
    for (du, dy) in &diffs {
        let model = convolve(&h, du);
        for (m, d) in model.iter().zip(dy) {
            res += (d - m) * (d - m);
            tot += d * d;
        }
    }
    let fit = if tot > 0.0 { 1.0 - res / tot } else { 1.0 };
    Some((h, fit))
}

/// The map Φ from the displacement of each active node (one axis, unit) to the command offset at the samples:
/// `(first sample, weights)` per active node, from the path's own interpolation of node displacements.
fn basis(traj: &Trajectory, nodes: &[usize], samples_s: &[f64]) -> Vec<(usize, Vec<f64>)> {
    let mut path = traj.path.clone();
    let ns = path.node_abscissae().to_vec();
    let n = ns.len();
    let unit = 1e-3;
    nodes
        .iter()
        .map(|&i| {
            let lo = ns[i.saturating_sub(2)];
            let hi = ns[(i + 2).min(n - 1)];
            let k0 = samples_s.partition_point(|s| *s < lo);
            let k1 = samples_s.partition_point(|s| *s <= hi);
            let before: Vec<f64> = samples_s[k0..k1]
                .iter()
                .map(|&s| path.position(s).x)
                .collect();
            let p = path.node_position(i).expect("node index");
            path.set_node_position(i, p + Vector3::new(unit, 0.0, 0.0))
                .expect("finite node");
            let w: Vec<f64> = samples_s[k0..k1]
                .iter()
                .zip(&before)
                .map(|(&s, b)| (path.position(s).x - b) / unit)
                .collect();
            path.set_node_position(i, p).expect("finite node");
            (k0, w)
        })
        .collect()
}

/// Σ_i ‖W (h ∗ φ_i)‖², the squared column norms of the operator x ↦ W (h ∗ Φx) summed, each column computed
/// over its own support only — node i's basis function φ_i spans a few nodes, its response the FIR's length
/// more — rather than as a whole-run convolution per node (a 10-minute program has ~22 000 nodes and ~500 000
/// samples). The nonzero terms are summed in the order the whole-run convolution sums them, and its other terms
/// are exact zeros, so the value is the same to the last bit (`tests::column_norms_are_the_whole_run_ones`).
fn column_norms2(h: &[f64], phi: &[(usize, Vec<f64>)], weight: &[f64]) -> f64 {
    phi.iter()
        .map(|(k0, w)| {
            let (_, c) = crate::ilc_band::column(h, *k0, w, weight);
            c.iter().fold(0.0, |sum, v| sum + v * v)
        })
        .sum()
}

/// Norm-optimal update Δδ of the nodes of one axis: minimises ‖y + h∗(ΦΔδ)‖²_W + ρ‖Δδ‖², the residual
/// weighted by `weight` (1 on the samples to correct, 0 elsewhere), by its banded normal equations
/// ([`crate::ilc_band`]).
fn solve_axis(
    h: &[f64],
    phi: &[(usize, Vec<f64>)],
    y: &[f64],
    weight: &[f64],
    rho_rel: f64,
) -> Vec<f64> {
    let m = phi.len();
    // ρ relative to the mean squared column norm of the operator.
    let col = column_norms2(h, phi, weight);
    let rho = rho_rel * col / m.max(1) as f64;
    if rho.is_nan() || rho <= 0.0 {
        return vec![0.0; m];
    }
    crate::ilc_band::solve(h, phi, y, weight, rho).unwrap_or_else(|| vec![0.0; m])
}

/// The ILC update of the node displacements from the last run (`recs`, same time base as the model's data):
/// the nodes inside `ranges` (s-ranges, m) move by Δδ (module doc), the others keep theirs. Returns Δδ for
/// every node (zero outside the ranges).
pub fn update(
    traj: &Trajectory,
    recs: &[ErrorSample],
    stride: usize,
    fir: &Fir,
    ranges: &[(f64, f64)],
    rho_rel: f64,
) -> Vec<Vector3<f64>> {
    update_observed(traj, recs, stride, fir, ranges, ranges, rho_rel)
}

/// [`update`] with the residual observed over `observe` (s-ranges, m) while only the nodes inside `ranges` move:
/// a node moved in a short section (the feedrate stage's troubled areas) changes the TCP response after it as
/// well — the robot's lag and the ringing of its low modes, over the length of the model — so the update must
/// see the error it causes downstream, not only the error inside the section.
pub fn update_observed(
    traj: &Trajectory,
    recs: &[ErrorSample],
    stride: usize,
    fir: &Fir,
    ranges: &[(f64, f64)],
    observe: &[(f64, f64)],
    rho_rel: f64,
) -> Vec<Vector3<f64>> {
    let sig = Signals::from_samples(traj, recs, stride);
    let ns = traj.path.node_abscissae();
    let nodes: Vec<usize> = (0..ns.len())
        .filter(|&i| ranges.iter().any(|(a, b)| ns[i] >= *a && ns[i] <= *b))
        .collect();
    let mut out = vec![Vector3::zeros(); ns.len()];
    if nodes.is_empty() {
        return out;
    }
    let phi = basis(traj, &nodes, &sig.s);
    let weight: Vec<f64> = sig
        .s
        .iter()
        .map(|s| f64::from(u8::from(observe.iter().any(|(a, b)| s >= a && s <= b))))
        .collect();
    let dxs = on_axes(|a| solve_axis(&fir.taps[a], &phi, &sig.y[a], &weight, rho_rel));
    for (a, dx) in dxs.iter().enumerate() {
        for (k, &i) in nodes.iter().enumerate() {
            out[i][a] = dx[k];
        }
    }
    out
}

/// δ + α Δδ applied to the trajectory's path.
pub fn apply(
    traj: &mut Trajectory,
    base: &[Vector3<f64>],
    step: &[Vector3<f64>],
    alpha: f64,
) -> Result<(), TrajectoryError> {
    let d: Vec<Vector3<f64>> = base.iter().zip(step).map(|(b, s)| b + s * alpha).collect();
    traj.path.set_node_displacements(&d)
}

#[cfg(test)]
mod tests {
    /// Φx: the command offset at the samples of the node displacements `x`.
    fn apply_basis(phi: &[(usize, Vec<f64>)], x: &[f64], len: usize) -> Vec<f64> {
        let mut u = vec![0.0; len];
        for ((k0, w), xi) in phi.iter().zip(x) {
            for (j, wj) in w.iter().enumerate() {
                u[k0 + j] += wj * xi;
            }
        }
        u
    }

    fn convolve_plain(h: &[f64], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        for (n, yn) in y.iter_mut().enumerate() {
            let m = h.len().min(n + 1);
            let mut acc = 0.0;
            for i in 0..m {
                acc += h[i] * x[n - i];
            }
            *yn = acc;
        }
        y
    }

    #[test]
    fn blocked_products_are_the_plain_ones() {
        let mut z = 0.61_f64;
        let mut rnd = || {
            z = (z * 3.9 * (1.0 - z)).clamp(1e-6, 1.0 - 1e-6);
            z - 0.5
        };
        for (taps, len) in [
            (1, 1),
            (3, 2),
            (40, 39),
            (40, 40),
            (40, 41),
            (40, 203),
            (7, 1000),
            (400, 1203),
        ] {
            let h: Vec<f64> = (0..taps).map(|_| rnd()).collect();
            let x: Vec<f64> = (0..len).map(|_| rnd()).collect();
            let bits = |v: Vec<f64>| v.into_iter().map(f64::to_bits).collect::<Vec<_>>();
            assert_eq!(
                bits(convolve(&h, &x)),
                bits(convolve_plain(&h, &x)),
                "convolve {taps}/{len}"
            );
        }
    }

    /// The whole-run computation [`super::column_norms2`] replaces: one full convolution per node.
    fn column_norms_whole_run(h: &[f64], phi: &[(usize, Vec<f64>)], weight: &[f64]) -> f64 {
        let len = weight.len();
        let m = phi.len();
        let mut col = 0.0;
        for i in 0..m {
            let mut e = vec![0.0; m];
            e[i] = 1.0;
            let mut v = convolve(h, &apply_basis(phi, &e, len));
            for (vi, w) in v.iter_mut().zip(weight) {
                *vi *= w;
            }
            col += v.iter().map(|v| v * v).sum::<f64>();
        }
        col
    }

    #[test]
    fn column_norms_are_the_whole_run_ones() {
        // Pseudo-random taps, overlapping supports (one at the start, one running past the end, one empty),
        // a weight with gaps.
        let mut x = 0.37_f64;
        let mut rnd = || {
            x = (x * 3.9 * (1.0 - x)).clamp(1e-6, 1.0 - 1e-6);
            x - 0.5
        };
        let h: Vec<f64> = (0..40).map(|_| rnd()).collect();
        let len = 500;
        let phi: Vec<(usize, Vec<f64>)> =
            [(0, 30), (20, 60), (100, 45), (470, 30), (300, 0), (250, 80)]
                .iter()
                .map(|&(k0, n)| (k0, (0..n).map(|_| rnd()).collect()))
                .collect();
        let weight: Vec<f64> = (0..len).map(|k| f64::from(u8::from(k % 97 > 12))).collect();
        let a = column_norms2(&h, &phi, &weight);
        let b = column_norms_whole_run(&h, &phi, &weight);
        assert!(a > 0.0);
        assert_eq!(a.to_bits(), b.to_bits(), "{a} vs {b}");
    }

    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }

    /// Impulse response (per sample of [`SAMPLE_S`], unit static gain) of a 7 Hz mode damped 3 %, over
    /// [`MODEL_S`]; with its ω, ζ, ω_d.
    fn mode_fir() -> (Vec<f64>, f64, f64, f64) {
        let (w, z, dt): (f64, f64, f64) = (2.0 * std::f64::consts::PI * 7.0, 0.03, SAMPLE_S);
        let wd = w * (1.0 - z * z).sqrt();
        let h = (0..(MODEL_S / dt) as usize)
            .map(|k| {
                let t = k as f64 * dt;
                dt * w * w / wd * (-z * w * t).exp() * (wd * t).sin()
            })
            .collect();
        (h, w, z, wd)
    }

    /// A second-order lightly damped system sampled at 2 ms: identification recovers its impulse response.
    #[test]
    fn identification_recovers_a_known_fir() {
        let (h, _, _, _) = mode_fir();
        let n_taps = h.len();
        let mut seed = 7;
        let n = 1500;
        let u: Vec<f64> = (0..n).map(|_| lcg(&mut seed) * 1e-4).collect();
        let y = convolve(&h, &u);
        let zero = Signals {
            s: (0..n).map(|k| k as f64).collect(),
            u: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            y: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        };
        let run = Signals {
            s: zero.s.clone(),
            u: [u.clone(), u.clone(), u.clone()],
            y: [y.clone(), y.clone(), y.clone()],
        };
        let fir = identify(&[(&zero, &run)], n_taps).unwrap();
        let err: f64 = fir.taps[1]
            .iter()
            .zip(&h)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        let norm: f64 = h.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(err < 1e-3 * norm, "relative tap error {}", err / norm);
        assert!(fir.fit[1] > 0.999999);
    }

    /// Data the command does not explain (the response is unrelated noise): the fit is poor, so the
    /// compensation falls back to mirroring on that axis.
    #[test]
    fn unrelated_data_is_not_used_as_a_model() {
        let n = 1000;
        let mut seed = 11;
        let u: Vec<f64> = (0..n).map(|_| lcg(&mut seed) * 1e-4).collect();
        let y: Vec<f64> = (0..n).map(|_| lcg(&mut seed) * 1e-4).collect();
        let zero = Signals {
            s: (0..n).map(|k| k as f64).collect(),
            u: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            y: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        };
        let run = Signals {
            s: zero.s.clone(),
            u: [u.clone(), u.clone(), u.clone()],
            y: [y.clone(), y.clone(), y.clone()],
        };
        let fir = identify(&[(&zero, &run)], 50).unwrap();
        assert!(fir.fit.iter().all(|f| *f < MIN_FIT), "{:?}", fir.fit);
        // No excitation at all: no model.
        assert!(identify(&[(&zero, &zero)], 50).is_none());
    }

    /// On the model itself the norm-optimal update never increases the weighted error and removes most of it.
    #[test]
    fn update_is_a_contraction_on_the_model() {
        // Command-to-TCP: unit static gain, lightly damped mode.
        let (h, w, z, wd) = mode_fir();
        let dt = SAMPLE_S;
        let n = 1200;
        // Node basis: hat functions every 13 samples (≈ 1 mm at 37.5 mm/s).
        let phi: Vec<(usize, Vec<f64>)> = (0..n / 13 - 1)
            .map(|i| {
                let w: Vec<f64> = (0..27)
                    .map(|j| 1.0 - ((j as f64) - 13.0).abs() / 13.0)
                    .collect();
                (i * 13, w)
            })
            .collect();
        // Deviation: a step (tool entry) with ringing.
        let d: Vec<f64> = (0..n)
            .map(|k| {
                let t = (k as f64 - 200.0) * dt;
                if t < 0.0 {
                    0.0
                } else {
                    -80e-6 * (1.0 - (-z * w * t).exp() * (wd * t).cos())
                }
            })
            .collect();
        let weight = vec![1.0; n];
        let mut u_nodes = vec![0.0; phi.len()];
        let mut last = f64::INFINITY;
        let err0: f64 = d.iter().map(|v| v * v).sum();
        for _ in 0..4 {
            let u = apply_basis(&phi, &u_nodes, n);
            let y: Vec<f64> = convolve(&h, &u)
                .iter()
                .zip(&d)
                .map(|(a, b)| a + b)
                .collect();
            let e: f64 = y.iter().map(|v| v * v).sum();
            assert!(e <= last * (1.0 + 1e-12), "{e} after {last}");
            last = e;
            let dx = solve_axis(&h, &phi, &y, &weight, 1e-4);
            for (a, b) in u_nodes.iter_mut().zip(&dx) {
                *a += b;
            }
        }
        assert!(last < 0.05 * err0, "{last} of {err0}");
    }
}
