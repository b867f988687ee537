//! Bounded Nelder–Mead simplex for the feedrate levels (paper §2.2: "min over f_d,k of e_acc such that
//! f_d,min < f_d,k < f_d,max … Nelder-Mead non-linear simplex"). Nelder & Mead, Comput. J. 7 (1965) 308;
//! the step rules and coefficients (α = 1, γ = 2, ρ = ½, σ = ½) and the decision sequence are those of argmin
//! 0.11's `NelderMead` (scholarpedia variant), which the tests reproduce bit for bit on the transformed problem.
//!
//! # Why not argmin's solver directly
//! argmin 0.11's `NelderMead::init` calls `problem.cost(p).unwrap()`, so an objective error on the initial
//! simplex panics instead of being returned; it stops on iterations (each costs 1 to n + 1 evaluations), not on
//! evaluations, and only on the standard deviation of f; and its `CostFunction::cost(&self)` would need interior
//! mutability for the evaluation log and cache. The objective here is a co-simulation (seconds per call), so the
//! evaluation budget, the log and the cache are the point. The implementation below is a line-by-line port of
//! argmin's iteration, checked against it in `tests/feedrate_simplex.rs`.
//!
//! # Bounds
//! The simplex moves in an unbounded variable `z`, mapped coordinate-wise onto the box by
//! `x = lo + (hi − lo)·(1 − cos z)/2` ([`to_bounded`]), then clamped to `[lo, hi]` against rounding, so every
//! evaluated `x` lies in the closed box. The map is smooth and periodic; at a bound `dx/dz = 0`, so a minimum
//! on the bound is a smooth stationary point in `z` and the simplex converges to it (x − lo ∝ z²). The initial
//! simplex is built in `x` and mapped back with [`to_unbounded`] (`z ∈ [0, π]`); the initial vertices are
//! evaluated at their exact `x`, so the first evaluation is exactly `x0`.
//!
//! # Initial simplex (deterministic)
//! Vertex 0 is `x0`; vertex `i` (1..=n) is `x0 + δ_i e_i` with `δ_i = initial_step·(hi_i − lo_i)`, or
//! `x0 − δ_i e_i` when the former leaves the box; when both leave the box the coordinate is set to the farther
//! bound.
//!
//! # Stop criteria (checked before every iteration, in this order)
//! 1. f: the sample standard deviation of f over the n + 1 vertices ≤ `f_tol_abs + f_tol_rel·|f_best|`;
//! 2. x: max over coordinates of (sample standard deviation of x_j over the vertices)/(hi_j − lo_j) ≤ `x_tol`;
//! 3. the number of (distinct) evaluations has reached `max_evaluations` — also checked before each new
//!    evaluation inside an iteration, so the budget is never exceeded;
//! 4. `max_iterations` iterations done (guards the case where every requested point is a cache hit).
//!
//! # Cache and log
//! Points are cached by the bit pattern of the clamped `x` (with −0 read as +0): a repeated point is answered
//! from the cache, not re-evaluated, and not logged again. Each real evaluation is logged as an
//! [`Evaluation`], in call order. The best point is the first logged point with the smallest f.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use super::error::{check_finite, FeedrateError};

/// Maps an unbounded `z` onto `[lo, hi]`: `lo + (hi − lo)·(1 − cos z)/2`, clamped to `[lo, hi]`.
pub fn to_bounded(z: f64, lo: f64, hi: f64) -> f64 {
    (lo + (hi - lo) * (0.5 - 0.5 * z.cos())).clamp(lo, hi)
}

/// Inverse of [`to_bounded`] on `z ∈ [0, π]`: `acos(1 − 2(x − lo)/(hi − lo))` (argument clamped to [−1, 1]).
pub fn to_unbounded(x: f64, lo: f64, hi: f64) -> f64 {
    (1.0 - 2.0 * (x - lo) / (hi - lo)).clamp(-1.0, 1.0).acos()
}

/// Tuning of the bounded Nelder–Mead simplex.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NelderMeadParams {
    /// Initial simplex step as a fraction of each variable's range `hi − lo` (-), default 0.1; in (0, 1].
    pub initial_step: f64,
    /// Budget of distinct objective evaluations (-), default 100; at least n + 1.
    pub max_evaluations: usize,
    /// Budget of simplex iterations (-), default 10 000; a guard for cache-only iterations.
    pub max_iterations: usize,
    /// Absolute tolerance on the standard deviation of f over the simplex (unit of f), default 0 (off).
    pub f_tol_abs: f64,
    /// Relative tolerance on the standard deviation of f, as a fraction of |f_best| (-), default 1e-4.
    pub f_tol_rel: f64,
    /// Tolerance on the standard deviation of each coordinate over the simplex, as a fraction of its range
    /// (-), default 1e-3 (0 = off).
    pub x_tol: f64,
    /// Reflection coefficient α (-), default 1; > 0.
    pub reflection: f64,
    /// Expansion coefficient γ (-), default 2; > 1 and > α.
    pub expansion: f64,
    /// Contraction coefficient ρ (-), default 0.5; in (0, 0.5].
    pub contraction: f64,
    /// Shrink coefficient σ (-), default 0.5; in (0, 1).
    pub shrink: f64,
}

impl Default for NelderMeadParams {
    fn default() -> Self {
        Self {
            initial_step: 0.1,
            max_evaluations: 100,
            max_iterations: 10_000,
            f_tol_abs: 0.0,
            f_tol_rel: 1e-4,
            x_tol: 1e-3,
            reflection: 1.0,
            expansion: 2.0,
            contraction: 0.5,
            shrink: 0.5,
        }
    }
}

impl NelderMeadParams {
    /// Checks the parameters for an `n`-dimensional problem.
    pub fn validate(&self, n: usize) -> Result<(), FeedrateError> {
        let bad = |name, value, reason| {
            Err(FeedrateError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if !(self.initial_step > 0.0 && self.initial_step <= 1.0) {
            return bad("initial_step", self.initial_step, "must be in (0, 1]");
        }
        if self.max_evaluations < n + 1 {
            return bad(
                "max_evaluations",
                self.max_evaluations as f64,
                "must be >= n + 1",
            );
        }
        for (name, value) in [
            ("f_tol_abs", self.f_tol_abs),
            ("f_tol_rel", self.f_tol_rel),
            ("x_tol", self.x_tol),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return bad(name, value, "must be finite and >= 0");
            }
        }
        if !(self.reflection > 0.0 && self.reflection.is_finite()) {
            return bad("reflection", self.reflection, "must be finite and > 0");
        }
        if !(self.expansion > 1.0 && self.expansion > self.reflection && self.expansion.is_finite())
        {
            return bad(
                "expansion",
                self.expansion,
                "must be finite, > 1 and > reflection",
            );
        }
        if !(self.contraction > 0.0 && self.contraction <= 0.5) {
            return bad("contraction", self.contraction, "must be in (0, 0.5]");
        }
        if !(self.shrink > 0.0 && self.shrink < 1.0) {
            return bad("shrink", self.shrink, "must be in (0, 1)");
        }
        Ok(())
    }
}

/// One objective evaluation, in call order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation<E> {
    /// 0-based index of the evaluation (its position in the log).
    pub index: usize,
    /// The evaluated point (inside the box).
    pub x: Vec<f64>,
    /// Objective value.
    pub f: f64,
    /// Whatever else the objective reported (e.g. the cord error).
    pub extra: E,
}

/// Why the simplex stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StopReason {
    /// The spread of f over the simplex fell below the f tolerance.
    FTolerance,
    /// The spread of x over the simplex fell below the x tolerance.
    XTolerance,
    /// The evaluation budget is spent.
    MaxEvaluations,
    /// The iteration budget is spent.
    MaxIterations,
}

/// Outcome of [`minimise`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NelderMeadResult<E> {
    /// Best point found (the first logged point with the smallest f).
    pub x_best: Vec<f64>,
    /// Objective at `x_best`.
    pub f_best: f64,
    /// Index of the best point in `log`.
    pub best_index: usize,
    /// Every distinct evaluation, in call order.
    pub log: Vec<Evaluation<E>>,
    /// Number of distinct evaluations (= `log.len()`).
    pub evaluations: usize,
    /// Number of requested points answered from the cache.
    pub cache_hits: usize,
    /// Number of completed simplex iterations.
    pub iterations: usize,
    /// Why it stopped.
    pub stop: StopReason,
}

impl<E> NelderMeadResult<E> {
    /// The logged evaluation of the best point.
    pub fn best(&self) -> &Evaluation<E> {
        &self.log[self.best_index]
    }
}

/// Failure of [`minimise`]: bad input, or the objective failed (the optimisation is aborted).
#[derive(Debug, thiserror::Error)]
pub enum OptimiseError<Err, E> {
    /// Invalid bounds, start point or parameters; nothing was evaluated.
    #[error(transparent)]
    Input(#[from] FeedrateError),
    /// The objective returned an error at evaluation `index`.
    #[error("objective failed at evaluation {index} (x = {x:?}): {error}")]
    Objective {
        /// Index the failed evaluation would have had.
        index: usize,
        /// The point being evaluated.
        x: Vec<f64>,
        /// The objective's error.
        error: Err,
        /// The evaluations completed before the failure.
        completed: Vec<Evaluation<E>>,
    },
    /// The objective returned a NaN or infinite value (return a large finite penalty to reject a point).
    #[error("objective returned f = {f} at evaluation {index} (x = {x:?})")]
    NonFiniteObjective {
        /// Index of the evaluation.
        index: usize,
        /// The point.
        x: Vec<f64>,
        /// The value returned.
        f: f64,
        /// The evaluations completed before this one.
        completed: Vec<Evaluation<E>>,
    },
}

/// A simplex vertex: unbounded coordinates, the point actually evaluated, its objective value.
#[derive(Clone)]
struct Vertex {
    z: Vec<f64>,
    x: Vec<f64>,
    f: f64,
}

/// Objective wrapper: cache, log, budget.
struct Evaluator<'a, E, F> {
    objective: F,
    lower: &'a [f64],
    upper: &'a [f64],
    max_evaluations: usize,
    log: Vec<Evaluation<E>>,
    cache: HashMap<Vec<u64>, usize>,
    cache_hits: usize,
}

impl<E, F> Evaluator<'_, E, F> {
    /// Maps `z` into the box.
    fn map(&self, z: &[f64]) -> Vec<f64> {
        z.iter()
            .zip(self.lower.iter().zip(self.upper))
            .map(|(&z, (&lo, &hi))| to_bounded(z, lo, hi))
            .collect()
    }

    /// Objective at `x` (cached); `Ok(None)` when the evaluation budget is spent.
    fn eval<Err>(&mut self, x: &[f64]) -> Result<Option<f64>, OptimiseError<Err, E>>
    where
        F: FnMut(&[f64]) -> Result<(f64, E), Err>,
    {
        let key: Vec<u64> = x.iter().map(|v| (v + 0.0).to_bits()).collect();
        if let Some(&i) = self.cache.get(&key) {
            self.cache_hits += 1;
            return Ok(Some(self.log[i].f));
        }
        if self.log.len() >= self.max_evaluations {
            return Ok(None);
        }
        let index = self.log.len();
        match (self.objective)(x) {
            Ok((f, extra)) if f.is_finite() => {
                self.log.push(Evaluation {
                    index,
                    x: x.to_vec(),
                    f,
                    extra,
                });
                self.cache.insert(key, index);
                Ok(Some(f))
            }
            Ok((f, _)) => Err(OptimiseError::NonFiniteObjective {
                index,
                x: x.to_vec(),
                f,
                completed: std::mem::take(&mut self.log),
            }),
            Err(error) => Err(OptimiseError::Objective {
                index,
                x: x.to_vec(),
                error,
                completed: std::mem::take(&mut self.log),
            }),
        }
    }

    /// Vertex at unbounded point `z`; `Ok(None)` when the budget is spent.
    fn vertex<Err>(&mut self, z: Vec<f64>) -> Result<Option<Vertex>, OptimiseError<Err, E>>
    where
        F: FnMut(&[f64]) -> Result<(f64, E), Err>,
    {
        let x = self.map(&z);
        Ok(self.eval(&x)?.map(|f| Vertex { z, x, f }))
    }
}

/// `a + (b − a)·c`, coordinate-wise, in argmin's operation order (`a.add(&b.sub(a).mul(&c))`).
fn towards(a: &[f64], b: &[f64], c: f64) -> Vec<f64> {
    a.iter().zip(b).map(|(&a, &b)| a + (b - a) * c).collect()
}

/// Sample standard deviation (denominator m − 1) of `values`.
fn sample_sd(values: impl Iterator<Item = f64> + Clone) -> f64 {
    let m = values.clone().count() as f64;
    let mean = values.clone().sum::<f64>() / m;
    (values.map(|v| (v - mean).powi(2)).sum::<f64>() / (m - 1.0)).sqrt()
}

/// Minimises `objective(x)` over the box `lower ≤ x ≤ upper` with the bounded Nelder–Mead simplex described
/// in the module documentation, starting from `x0`.
///
/// * `objective` — returns `(f, extra)`; `f` must be finite. An `Err` aborts the optimisation and is returned
///   in [`OptimiseError::Objective`] together with the evaluations completed so far.
/// * `x0`, `lower`, `upper` — same length n ≥ 1, finite, `lower < upper`, `x0` inside the closed box.
pub fn minimise<E, Err, F>(
    objective: F,
    x0: &[f64],
    lower: &[f64],
    upper: &[f64],
    params: &NelderMeadParams,
) -> Result<NelderMeadResult<E>, OptimiseError<Err, E>>
where
    F: FnMut(&[f64]) -> Result<(f64, E), Err>,
{
    let n = x0.len();
    if n == 0 {
        return Err(FeedrateError::Empty { what: "x0" }.into());
    }
    if lower.len() != n || upper.len() != n {
        let right = if lower.len() != n {
            lower.len()
        } else {
            upper.len()
        };
        return Err(FeedrateError::LengthMismatch {
            what: "x0/bounds",
            left: n,
            right,
        }
        .into());
    }
    params.validate(n)?;
    check_finite("x0", x0)?;
    for i in 0..n {
        let (lo, hi) = (lower[i], upper[i]);
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(FeedrateError::InvalidBounds {
                index: i,
                lower: lo,
                upper: hi,
            }
            .into());
        }
        if !(lo <= x0[i] && x0[i] <= hi) {
            return Err(FeedrateError::StartOutsideBounds {
                index: i,
                value: x0[i],
                lower: lo,
                upper: hi,
            }
            .into());
        }
    }

    let mut ev = Evaluator {
        objective,
        lower,
        upper,
        max_evaluations: params.max_evaluations,
        log: Vec::new(),
        cache: HashMap::new(),
        cache_hits: 0,
    };

    // Initial simplex, evaluated at the exact x of each vertex (max_evaluations ≥ n + 1, so it completes).
    let mut simplex: Vec<Vertex> = Vec::with_capacity(n + 1);
    for i in 0..=n {
        let mut x = x0.to_vec();
        if i > 0 {
            let k = i - 1;
            let (lo, hi) = (lower[k], upper[k]);
            let d = params.initial_step * (hi - lo);
            x[k] = if x0[k] + d <= hi {
                x0[k] + d
            } else if x0[k] - d >= lo {
                x0[k] - d
            } else if hi - x0[k] >= x0[k] - lo {
                hi
            } else {
                lo
            };
        }
        let z: Vec<f64> = (0..n)
            .map(|j| to_unbounded(x[j], lower[j], upper[j]))
            .collect();
        let f = match ev.eval(&x)? {
            Some(f) => f,
            None => unreachable_budget(),
        };
        simplex.push(Vertex { z, x, f });
    }
    sort(&mut simplex);

    let (alpha, gamma, rho, sigma) = (
        params.reflection,
        params.expansion,
        params.contraction,
        params.shrink,
    );
    let mut iterations = 0usize;
    let stop = loop {
        let f_sd = sample_sd(simplex.iter().map(|v| v.f));
        if f_sd <= params.f_tol_abs + params.f_tol_rel * simplex[0].f.abs() {
            break StopReason::FTolerance;
        }
        let x_sd = (0..n)
            .map(|j| sample_sd(simplex.iter().map(|v| v.x[j])) / (upper[j] - lower[j]))
            .fold(0.0, f64::max);
        if x_sd <= params.x_tol {
            break StopReason::XTolerance;
        }
        if ev.log.len() >= params.max_evaluations {
            break StopReason::MaxEvaluations;
        }
        if iterations >= params.max_iterations {
            break StopReason::MaxIterations;
        }
        match iterate(&mut ev, &mut simplex, alpha, gamma, rho, sigma)? {
            true => iterations += 1,
            false => break StopReason::MaxEvaluations,
        }
    };

    let best_index = ev
        .log
        .iter()
        .enumerate()
        .fold(0, |b, (i, e)| if e.f < ev.log[b].f { i } else { b });
    let best = &ev.log[best_index];
    Ok(NelderMeadResult {
        x_best: best.x.clone(),
        f_best: best.f,
        best_index,
        evaluations: ev.log.len(),
        cache_hits: ev.cache_hits,
        iterations,
        stop,
        log: ev.log,
    })
}

/// The initial simplex never exceeds the budget (validated `max_evaluations ≥ n + 1`); kept out of line.
#[cold]
fn unreachable_budget() -> f64 {
    debug_assert!(
        false,
        "initial simplex exceeded a validated evaluation budget"
    );
    f64::INFINITY
}

/// Stable sort by f, with argmin's comparison (finite values; −0 and +0 compare equal).
fn sort(simplex: &mut [Vertex]) {
    simplex.sort_by(|a, b| a.f.partial_cmp(&b.f).unwrap_or(std::cmp::Ordering::Equal));
}

/// One Nelder–Mead iteration (argmin 0.11's decision sequence). `Ok(false)` when the budget ran out mid-way
/// (the simplex is then left as it was before the iteration).
fn iterate<E, Err, F>(
    ev: &mut Evaluator<'_, E, F>,
    simplex: &mut [Vertex],
    alpha: f64,
    gamma: f64,
    rho: f64,
    sigma: f64,
) -> Result<bool, OptimiseError<Err, E>>
where
    F: FnMut(&[f64]) -> Result<(f64, E), Err>,
{
    let m = simplex.len();
    let n = m - 1;
    // centroid of all but the worst: ((p0 + p1) + …) · (1/n), as argmin computes it
    let mut c = simplex[0].z.clone();
    for v in &simplex[1..n] {
        for (ci, vi) in c.iter_mut().zip(&v.z) {
            *ci += vi;
        }
    }
    let inv = 1.0 / n as f64;
    c.iter_mut().for_each(|ci| *ci *= inv);

    let (f_best, f_second, f_worst) = (simplex[0].f, simplex[n - 1].f, simplex[n].f);
    // reflection x0 + (x0 − worst)·α
    let zr: Vec<f64> = c
        .iter()
        .zip(&simplex[n].z)
        .map(|(&c, &w)| c + (c - w) * alpha)
        .collect();
    let Some(r) = ev.vertex(zr)? else {
        return Ok(false);
    };

    if r.f < f_second && r.f >= f_best {
        simplex[n] = r;
    } else if r.f < f_best {
        let Some(e) = ev.vertex(towards(&c, &r.z, gamma))? else {
            return Ok(false);
        };
        simplex[n] = if e.f < r.f { e } else { r };
    } else if r.f < f_worst {
        // outside contraction
        let Some(oc) = ev.vertex(towards(&c, &r.z, rho))? else {
            return Ok(false);
        };
        if oc.f <= r.f {
            simplex[n] = oc;
        } else if !shrink(ev, simplex, sigma)? {
            return Ok(false);
        }
    } else {
        // inside contraction
        let Some(ic) = ev.vertex(towards(&c, &simplex[n].z, rho))? else {
            return Ok(false);
        };
        if ic.f < f_worst {
            simplex[n] = ic;
        } else if !shrink(ev, simplex, sigma)? {
            return Ok(false);
        }
    }
    sort(simplex);
    Ok(true)
}

/// Shrinks every vertex but the best toward the best by σ; `Ok(false)` (simplex unchanged) when the budget
/// runs out.
fn shrink<E, Err, F>(
    ev: &mut Evaluator<'_, E, F>,
    simplex: &mut [Vertex],
    sigma: f64,
) -> Result<bool, OptimiseError<Err, E>>
where
    F: FnMut(&[f64]) -> Result<(f64, E), Err>,
{
    let mut shrunk = Vec::with_capacity(simplex.len() - 1);
    for v in &simplex[1..] {
        match ev.vertex(towards(&simplex[0].z, &v.z, sigma))? {
            Some(s) => shrunk.push(s),
            None => return Ok(false),
        }
    }
    for (slot, s) in simplex[1..].iter_mut().zip(shrunk) {
        *slot = s;
    }
    Ok(true)
}
