//! The step length of an ILC line search after a rejected trial ([`crate::ilc`], `compensation.line_search`).
//!
//! An ILC iteration tries δ + αΔδ, first at α = 1 (the norm-optimal step of the identified model). When that
//! trial does not lower the accumulated error (Eq. 7), the model over-estimated what the step does, and a shorter
//! one is tried. Two rules, at most three trials either way:
//!
//! - **halving** (the default): α = ½, then ¼, whatever the first trial showed;
//! - **secant**: the rejected trial itself tells how the response moved with the step. For a linear plant the
//!   TCP deviation is affine in α, y(α) = y₀ + (α/α_t)(y_t − y₀), with y₀ the best run's and y_t the trial's
//!   at α_t (Bristow et al., "A survey of iterative learning control", IEEE Control Systems 26(3), 2006: the
//!   lifted-system view; the robot under cutting is linear to first order in the command change). Then
//!   Q(α) = ‖y(α)‖² is a parabola, and with b = ⟨y₀, d⟩, c = ‖d‖², d = y_t − y₀, its minimum is at
//!   α* = α_t·(−b/c) with Q(α*) = Q₀ − b²/c: the exact line minimisation of the linearised objective
//!   (Nocedal & Wright, *Numerical Optimization*, 2nd ed., §3.5, "interpolation"). The next trial is α*,
//!   kept between ⅛ and ½ of α_t (halving where there is no prediction); a rejected α* is the next α_t. The
//!   prediction only places the trials, the runs decide: on a trial far from linear (a plunge pushed into the
//!   stock) it can be poor, so the search never ends on it.
//!
//! Measured (BENCHMARKS.md, "The secant line search"): on the paper case halving rejects ½ and ¼ after α = 1
//! and ends the stage, where the secant finds the step that the linear model promised and the ILC goes on
//! converging, at the cost of more co-simulations.
//!
//! The sums run over the samples both runs have (a stopped trial's up to its stop, [`crate::workflow`]) whose
//! commanded abscissa lies in the stations' range (the nominal engagement: where Eq. 7 is measured). Both runs
//! follow the same speed profile (a compensation changes only the path), so their samples are the same
//! instants. Since the trial was rejected on those samples (its partial sum reached the best run's whole one),
//! 2b + c ≥ 0 there and α* ≤ α_t/2 in the linear model; the rule only predicts, and the trial decides.

use crate::ilc::Signals;

/// Which step lengths an ILC line search tries after a rejected α = 1 (`compensation.line_search`).
pub use job::LineSearch;

/// The linear model's next step after a rejected trial: the fraction `t` ∈ (0, 1) of the trial's α to try next
/// and the relative decrease of Σ‖y‖² it predicts over the compared samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// α_next / α_trial.
    pub fraction: f64,
    /// Predicted (Q₀ − Q(α_next)) / Q₀ over the compared samples (0..1).
    pub gain: f64,
}

/// The secant step from `best`'s signals (α = 0) and a rejected `trial`'s (α = α_t) over their common samples
/// with s in `range` (m; `None`: all): `None` where the trial did not change the response there (c = 0), the
/// best run has no error there (Q₀ = 0), or the linear model puts the minimum at α ≤ 0 or α ≥ α_t.
pub fn predict(best: &Signals, trial: &Signals, range: Option<(f64, f64)>) -> Option<Prediction> {
    let n = best.s.len().min(trial.s.len());
    let (lo, hi) = range.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
    let (mut b, mut c, mut q0) = (0.0, 0.0, 0.0);
    for i in (0..n).filter(|&i| best.s[i] >= lo && best.s[i] <= hi) {
        for a in 0..3 {
            let (y0, yt) = (best.y[a][i], trial.y[a][i]);
            let d = yt - y0;
            b += y0 * d;
            c += d * d;
            q0 += y0 * y0;
        }
    }
    if !(c > 0.0 && q0 > 0.0) {
        return None;
    }
    let fraction = -b / c;
    if !(fraction > 0.0 && fraction < 1.0) {
        return None;
    }
    Some(Prediction {
        fraction,
        gain: (b * b / c / q0).min(1.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Signals at abscissae `s` with responses `y` (the same on the three axes, scaled 1, 2, −1).
    fn signals(s: &[f64], y: &[f64]) -> Signals {
        let axis = |k: f64| y.iter().map(|v| v * k).collect::<Vec<_>>();
        Signals {
            s: s.to_vec(),
            u: Default::default(),
            y: [axis(1.0), axis(2.0), axis(-1.0)],
        }
    }

    /// Q(α) = Σ‖y₀ + α d‖² over the three axes, by brute force.
    fn q(y0: &[f64], yt: &[f64], alpha: f64) -> f64 {
        6.0 * y0
            .iter()
            .zip(yt)
            .map(|(a, b)| (a + alpha * (b - a)).powi(2))
            .sum::<f64>()
    }

    #[test]
    fn the_secant_finds_the_minimum_of_a_linear_response() {
        let s: Vec<f64> = (0..50).map(|i| i as f64 * 1e-3).collect();
        let y0: Vec<f64> = s.iter().map(|x| 1e-5 * (1.0 + (300.0 * x).sin())).collect();
        // The step over-shoots: y_t = y₀ − 3.2·y₀ + a part the step cannot cancel.
        let yt: Vec<f64> = y0
            .iter()
            .zip(&s)
            .map(|(v, x)| v - 3.2 * v + 2e-6 * (700.0 * x).cos())
            .collect();
        assert!(q(&y0, &yt, 1.0) > q(&y0, &yt, 0.0), "the trial is rejected");
        let p = predict(&signals(&s, &y0), &signals(&s, &yt), None).unwrap();
        // The minimum by a fine scan of the parabola.
        let (best_a, best_q) = (1..100_000)
            .map(|k| k as f64 * 1e-5)
            .map(|a| (a, q(&y0, &yt, a)))
            .fold((0.0, f64::INFINITY), |m, v| if v.1 < m.1 { v } else { m });
        assert!((p.fraction - best_a).abs() < 2e-5, "{p:?} vs {best_a}");
        let gain = 1.0 - best_q / q(&y0, &yt, 0.0);
        assert!((p.gain - gain).abs() < 1e-8, "{p:?} vs {gain}");
        assert!(p.fraction < 0.5, "rejected at α_t: α* ≤ α_t/2");
    }

    #[test]
    fn only_the_common_samples_in_range_count() {
        let s: Vec<f64> = (0..40).map(|i| i as f64 * 1e-3).collect();
        let y0 = vec![1e-5; 40];
        // In range (s ≤ 19 mm) the trial halves... past the stop (20 samples) it has none.
        let mut yt: Vec<f64> = vec![-1e-5; 20];
        let p = predict(&signals(&s, &y0), &signals(&s[..20], &yt), None).unwrap();
        assert!(
            (p.fraction - 0.5).abs() < 1e-12 && (p.gain - 1.0).abs() < 1e-12,
            "{p:?}"
        );
        // Out of range samples that disagree change nothing.
        yt.extend(vec![5e-5; 20]);
        let r = predict(&signals(&s, &y0), &signals(&s, &yt), Some((0.0, 0.0195))).unwrap();
        assert_eq!(r, p);
    }

    #[test]
    fn no_prediction_without_a_change_or_with_the_minimum_outside_the_step() {
        let s = [0.0, 1e-3, 2e-3];
        let y0 = [1e-5, -2e-5, 1e-5];
        assert_eq!(predict(&signals(&s, &y0), &signals(&s, &y0), None), None);
        // A step that only makes things worse in its direction: the minimum is at α < 0.
        let worse = [2e-5, -4e-5, 2e-5];
        assert_eq!(predict(&signals(&s, &y0), &signals(&s, &worse), None), None);
        // No error to remove.
        let zero = [0.0; 3];
        assert_eq!(predict(&signals(&s, &zero), &signals(&s, &y0), None), None);
    }
}
