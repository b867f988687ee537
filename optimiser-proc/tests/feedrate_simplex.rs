//! Pins the bounded Nelder–Mead of the feedrate update (paper §2.2, Fig. 2) against known minima (Rosenbrock, a
//! KKT point on a bound), against argmin 0.11's own `NelderMead` iteration (bit-identical evaluation sequence),
//! and for its log / cache / budget / error contract.

use std::cell::{Cell, RefCell};
use std::collections::HashSet;

use optimiser_proc::feedrate::{
    minimise, to_bounded, to_unbounded, FeedrateError, NelderMeadParams, NelderMeadResult,
    OptimiseError, StopReason, TroubledAreaParams,
};

// ───────────────────────────── bounded Nelder–Mead ─────────────────────────────

type Res = NelderMeadResult<f64>;

fn inside(res: &Res, lower: &[f64], upper: &[f64]) {
    for e in &res.log {
        for j in 0..lower.len() {
            assert!(
                lower[j] <= e.x[j] && e.x[j] <= upper[j],
                "evaluation {} outside: {:?}",
                e.index,
                e.x
            );
        }
    }
}

fn rosenbrock(x: &[f64]) -> f64 {
    (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2)
}

#[test]
fn rosenbrock_converges_to_one_one_within_the_budget() {
    let (lower, upper) = ([-2.0, -1.0], [2.0, 3.0]);
    let p = NelderMeadParams {
        max_evaluations: 399,
        f_tol_abs: 1e-14,
        f_tol_rel: 0.0,
        x_tol: 1e-8,
        ..Default::default()
    };
    let calls = Cell::new(0usize);
    let res: Res = minimise(
        |x: &[f64]| {
            calls.set(calls.get() + 1);
            Ok::<_, String>((rosenbrock(x), x[0] + x[1]))
        },
        &[-1.2, 1.0],
        &lower,
        &upper,
        &p,
    )
    .unwrap();
    println!(
        "rosenbrock: x = {:?}, f = {:e}, evaluations = {}, cache hits = {}, iterations = {}, stop = {:?}",
        res.x_best, res.f_best, res.evaluations, res.cache_hits, res.iterations, res.stop
    );
    assert!(
        (res.x_best[0] - 1.0).abs() < 1e-3 && (res.x_best[1] - 1.0).abs() < 1e-3,
        "{:?}",
        res.x_best
    );
    assert!(res.evaluations < 400);
    assert_ne!(res.stop, StopReason::MaxEvaluations);
    assert_eq!(calls.get(), res.evaluations);
    assert_eq!(res.log.len(), res.evaluations);
    assert_eq!(
        res.log[0].x,
        vec![-1.2, 1.0],
        "first evaluation is exactly x0"
    );
    assert_eq!(res.best().f, res.f_best);
    assert_eq!(res.best().extra, res.x_best[0] + res.x_best[1]);
    assert!(res.log.iter().all(|e| e.f >= res.f_best));
    for (i, e) in res.log.iter().enumerate() {
        assert_eq!(e.index, i);
    }
    inside(&res, &lower, &upper);
}

#[test]
fn bounded_quadratic_converges_to_the_kkt_point_on_the_bound() {
    // f = (x−3)² + 2(y−0.4)² + 0.5(x−3)(y−0.4), unconstrained minimum (3, 0.4) outside [0,2]×[0,1].
    // On x = 2: ∂f/∂y = 4(y−0.4) − 0.5 = 0 → y = 0.525; ∂f/∂x = 2(−1) + 0.5·0.125 < 0 pushes against x = 2 (KKT).
    let f = |x: &[f64]| {
        (x[0] - 3.0).powi(2) + 2.0 * (x[1] - 0.4).powi(2) + 0.5 * (x[0] - 3.0) * (x[1] - 0.4)
    };
    let (lower, upper) = ([0.0, 0.0], [2.0, 1.0]);
    let p = NelderMeadParams {
        max_evaluations: 300,
        f_tol_rel: 1e-12,
        x_tol: 1e-7,
        ..Default::default()
    };
    let res: Res = minimise(
        |x: &[f64]| Ok::<_, String>((f(x), 0.0)),
        &[1.0, 0.5],
        &lower,
        &upper,
        &p,
    )
    .unwrap();
    println!(
        "bounded quadratic: x = {:?}, evaluations = {}, stop = {:?}",
        res.x_best, res.evaluations, res.stop
    );
    assert!((res.x_best[0] - 2.0).abs() < 1e-3, "{:?}", res.x_best);
    assert!((res.x_best[1] - 0.525).abs() < 1e-3, "{:?}", res.x_best);
    inside(&res, &lower, &upper);
    // both variables at bounds: f = (x+1)² + (y−5)² on [0,2]×[0,1] → (0, 1)
    let g = |x: &[f64]| (x[0] + 1.0).powi(2) + (x[1] - 5.0).powi(2);
    let res: Res = minimise(
        |x: &[f64]| Ok::<_, String>((g(x), 0.0)),
        &[1.5, 0.2],
        &lower,
        &upper,
        &p,
    )
    .unwrap();
    println!(
        "corner quadratic: x = {:?}, evaluations = {}, stop = {:?}",
        res.x_best, res.evaluations, res.stop
    );
    assert!(
        res.x_best[0].abs() < 1e-3 && (res.x_best[1] - 1.0).abs() < 1e-3,
        "{:?}",
        res.x_best
    );
    inside(&res, &lower, &upper);
}

#[test]
fn one_dimensional_problem() {
    let p = NelderMeadParams {
        f_tol_rel: 1e-12,
        x_tol: 1e-8,
        ..Default::default()
    };
    let res: Res = minimise(
        |x: &[f64]| Ok::<_, String>(((x[0] - 0.7).powi(2) + 0.1, 0.0)),
        &[0.2],
        &[0.0],
        &[1.0],
        &p,
    )
    .unwrap();
    println!(
        "1-D: x = {:?}, evaluations = {}, stop = {:?}",
        res.x_best, res.evaluations, res.stop
    );
    assert!((res.x_best[0] - 0.7).abs() < 1e-4, "{:?}", res.x_best);
    assert!((res.f_best - 0.1).abs() < 1e-8);
    assert!(res.evaluations <= p.max_evaluations);
    inside(&res, &[0.0], &[1.0]);
    // start exactly on a bound, minimum beyond the other one (feed levels in m/s around 37.5 mm/s)
    let (lo, hi) = (0.5 * 37.5e-3, 1.5 * 37.5e-3);
    let res: Res = minimise(
        |x: &[f64]| Ok::<_, String>(((x[0] - 0.1).powi(2), 0.0)),
        &[lo],
        &[lo],
        &[hi],
        &p,
    )
    .unwrap();
    assert!(
        (res.x_best[0] - hi).abs() < 1e-3 * (hi - lo),
        "{:?}",
        res.x_best
    );
    inside(&res, &[lo], &[hi]);
}

#[test]
fn the_evaluation_log_is_deterministic() {
    let run = || -> Res {
        let p = NelderMeadParams {
            max_evaluations: 120,
            ..Default::default()
        };
        minimise(
            |x: &[f64]| Ok::<_, String>((rosenbrock(&x[..2]) + (x[2] - 0.3).powi(2), x[2])),
            &[0.0, 0.0, 0.0],
            &[-2.0, -2.0, -1.0],
            &[2.0, 2.0, 1.0],
            &p,
        )
        .unwrap()
    };
    let (a, b) = (run(), run());
    assert_eq!(a, b);
    for (ea, eb) in a.log.iter().zip(&b.log) {
        for (xa, xb) in ea.x.iter().zip(&eb.x) {
            assert_eq!(xa.to_bits(), xb.to_bits());
        }
        assert_eq!(ea.f.to_bits(), eb.f.to_bits());
    }
}

#[test]
fn repeated_points_come_from_the_cache() {
    // 1-D, start on the lower bound (z0 = 0) and f increasing in x. The simplex {0, z1} reflects the worst
    // vertex to −z1; cos is even, so x(−z1) is bit-identical to x(z1) — except in the first iteration, where
    // vertex 1 holds its exact x = 0.1 and x(−z1) is its round trip through z (a new point). The reflected
    // value equals the worst one, so an inside contraction to z1/2 follows (a new, better point). Hence, by
    // hand: cache hits = iterations − 1 and evaluations = 3 + iterations.
    let calls = Cell::new(0usize);
    let res: Res = minimise(
        |x: &[f64]| {
            calls.set(calls.get() + 1);
            Ok::<_, String>(((x[0] + 5.0).powi(2), 0.0))
        },
        &[0.0],
        &[0.0],
        &[1.0],
        &NelderMeadParams {
            x_tol: 1e-9,
            f_tol_rel: 0.0,
            ..Default::default()
        },
    )
    .unwrap();
    println!(
        "cache: evaluations = {}, cache hits = {}, iterations = {}, stop = {:?}",
        res.evaluations, res.cache_hits, res.iterations, res.stop
    );
    assert!(res.iterations >= 5);
    assert_eq!(res.cache_hits, res.iterations - 1);
    assert_eq!(res.evaluations, 3 + res.iterations);
    assert_eq!(calls.get(), res.evaluations);
    let distinct: HashSet<Vec<u64>> = res
        .log
        .iter()
        .map(|e| e.x.iter().map(|v| v.to_bits()).collect())
        .collect();
    assert_eq!(
        distinct.len(),
        res.evaluations,
        "a point was evaluated twice"
    );
    assert_eq!(res.x_best, vec![0.0]);
    assert_eq!(res.best_index, 0);
    // the contracted points halve z: evaluation k ≥ 3 is at x = (1 − cos(z1/2^(k−2)))/2
    let z1 = to_unbounded(0.1, 0.0, 1.0);
    assert!((res.log[2].x[0] - 0.1).abs() < 1e-15);
    for (k, e) in res.log.iter().enumerate().skip(3) {
        let expected = to_bounded(z1 / 2f64.powi(k as i32 - 2), 0.0, 1.0);
        assert!(
            (e.x[0] - expected).abs() < 1e-15,
            "evaluation {k}: {} vs {expected}",
            e.x[0]
        );
    }
}

#[test]
fn the_evaluation_budget_is_never_exceeded() {
    let calls = Cell::new(0usize);
    let p = NelderMeadParams {
        max_evaluations: 17,
        f_tol_rel: 0.0,
        x_tol: 0.0,
        ..Default::default()
    };
    let res: Res = minimise(
        |x: &[f64]| {
            calls.set(calls.get() + 1);
            Ok::<_, String>((rosenbrock(x), 0.0))
        },
        &[-1.2, 1.0],
        &[-2.0, -2.0],
        &[2.0, 2.0],
        &p,
    )
    .unwrap();
    assert_eq!(res.stop, StopReason::MaxEvaluations);
    assert!(res.evaluations <= 17 && calls.get() == res.evaluations);
    let bad = NelderMeadParams {
        max_evaluations: 2,
        ..Default::default()
    };
    let r = minimise(
        |x: &[f64]| Ok::<_, String>((x[0], 0.0)),
        &[0.0, 0.0],
        &[-1.0, -1.0],
        &[1.0, 1.0],
        &bad,
    );
    assert!(matches!(
        r,
        Err(OptimiseError::Input(FeedrateError::InvalidParameter {
            name: "max_evaluations",
            ..
        }))
    ));
}

#[test]
fn an_objective_error_aborts_and_is_returned_with_the_completed_log() {
    let calls = Cell::new(0usize);
    let r: Result<Res, _> = minimise(
        |x: &[f64]| {
            calls.set(calls.get() + 1);
            if calls.get() == 5 {
                Err(format!("co-simulation diverged at {x:?}"))
            } else {
                Ok((rosenbrock(x), 1.0))
            }
        },
        &[0.0, 0.0],
        &[-2.0, -2.0],
        &[2.0, 2.0],
        &NelderMeadParams::default(),
    );
    match r {
        Err(OptimiseError::Objective {
            index,
            x,
            error,
            completed,
        }) => {
            assert_eq!(index, 4);
            assert_eq!(completed.len(), 4);
            assert!(error.starts_with("co-simulation diverged"));
            assert!(x.iter().all(|v| (-2.0..=2.0).contains(v)));
        }
        other => panic!("expected an objective error, got {other:?}"),
    }
    assert_eq!(calls.get(), 5, "no evaluation after the failure");
    // a non-finite objective value is refused too, at the initial simplex already
    let r: Result<Res, _> = minimise(
        |_: &[f64]| Ok::<_, String>((f64::NAN, 0.0)),
        &[0.5],
        &[0.0],
        &[1.0],
        &NelderMeadParams::default(),
    );
    assert!(matches!(
        r,
        Err(OptimiseError::NonFiniteObjective { index: 0, .. })
    ));
    // bad inputs are reported before any evaluation
    let never = |_: &[f64]| -> Result<(f64, f64), String> { panic!("must not be called") };
    let p = NelderMeadParams::default();
    assert!(matches!(
        minimise(never, &[0.5], &[1.0], &[0.0], &p),
        Err(OptimiseError::Input(FeedrateError::InvalidBounds { .. }))
    ));
    assert!(matches!(
        minimise(never, &[1.5], &[0.0], &[1.0], &p),
        Err(OptimiseError::Input(
            FeedrateError::StartOutsideBounds { .. }
        ))
    ));
    assert!(matches!(
        minimise(never, &[], &[], &[], &p),
        Err(OptimiseError::Input(FeedrateError::Empty { .. }))
    ));
    assert!(matches!(
        minimise(never, &[0.5], &[0.0, 0.0], &[1.0], &p),
        Err(OptimiseError::Input(FeedrateError::LengthMismatch { .. }))
    ));
}

#[test]
fn every_evaluated_point_lies_inside_the_bounds() {
    // An objective that fails outside the closed box; minima beyond the bounds in every direction.
    let lower = [0.0, -1.0, 10.0, 1e-3];
    let upper = [1.0, 1.0, 10.5, 2e-3];
    let p = NelderMeadParams {
        max_evaluations: 250,
        f_tol_rel: 0.0,
        x_tol: 0.0,
        ..Default::default()
    };
    let res: Res = minimise(
        |x: &[f64]| {
            for j in 0..4 {
                if !(lower[j] <= x[j] && x[j] <= upper[j]) {
                    return Err(format!("outside at {j}: {x:?}"));
                }
            }
            Ok((
                (x[0] - 2.0).powi(2)
                    + (x[1] + 3.0).powi(2)
                    + (x[2] - 10.2).powi(2)
                    + 1e6 * (x[3] - 5e-3).powi(2),
                0.0,
            ))
        },
        &[1.0, -1.0, 10.25, 1.5e-3],
        &lower,
        &upper,
        &p,
    )
    .unwrap();
    inside(&res, &lower, &upper);
    assert!((res.x_best[0] - 1.0).abs() < 1e-3 && (res.x_best[1] + 1.0).abs() < 1e-3);
    assert!((res.x_best[2] - 10.2).abs() < 1e-3 && (res.x_best[3] - 2e-3).abs() < 1e-6);
}

#[test]
fn transform_round_trip_and_range() {
    // lo + (hi − lo)·1 rounds above hi for these bounds (the paper's 0.5–1.5 × 37.5 mm/s feeds among them):
    // the clamp keeps the image in the closed box, exactly on the bound
    for &(lo, hi) in &[(18.75e-3, 56.25e-3), (-0.3, 0.1)] {
        assert!(lo + (hi - lo) > hi, "rounding premise");
        assert_eq!(to_bounded(std::f64::consts::PI, lo, hi), hi);
        assert_eq!(to_bounded(0.0, lo, hi), lo);
    }
    for &(lo, hi) in &[(0.0, 1.0), (-2.0, 3.0), (18.75e-3, 56.25e-3)] {
        for k in 0..=10 {
            let x = lo + (hi - lo) * k as f64 / 10.0;
            let z = to_unbounded(x, lo, hi);
            assert!((0.0..=std::f64::consts::PI).contains(&z));
            assert!((to_bounded(z, lo, hi) - x).abs() < 1e-12 * (hi - lo).max(1.0));
        }
        for k in -50..50 {
            let x = to_bounded(k as f64 * 0.37, lo, hi);
            assert!(lo <= x && x <= hi);
        }
    }
}

// ───────────────────────────── identity with argmin 0.11 ─────────────────────────────

mod argmin_oracle {
    use super::*;
    use argmin::core::{CostFunction, Error, Executor};
    use argmin::solver::neldermead::NelderMead;

    /// The bounded problem seen by argmin: cost(z) = f(x(z)), recording every call's x.
    struct Transformed<'a> {
        f: &'a dyn Fn(&[f64]) -> f64,
        lower: Vec<f64>,
        upper: Vec<f64>,
        /// Initial vertices: z → exact x (our optimiser evaluates them at their exact x).
        initial: Vec<(Vec<f64>, Vec<f64>)>,
        calls: RefCell<Vec<Vec<f64>>>,
    }

    impl CostFunction for Transformed<'_> {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, z: &Vec<f64>) -> Result<f64, Error> {
            let x = match self.initial.iter().find(|(zi, _)| zi == z) {
                Some((_, xi)) => xi.clone(),
                None => z
                    .iter()
                    .enumerate()
                    .map(|(j, &zj)| to_bounded(zj, self.lower[j], self.upper[j]))
                    .collect(),
            };
            let fx = (self.f)(&x);
            self.calls.borrow_mut().push(x);
            Ok(fx)
        }
    }

    fn compare(
        f: &dyn Fn(&[f64]) -> f64,
        x0: &[f64],
        lower: &[f64],
        upper: &[f64],
        iterations: usize,
    ) {
        let n = x0.len();
        let step = 0.1;
        // the documented initial simplex, rebuilt here
        let mut initial = Vec::new();
        for i in 0..=n {
            let mut x = x0.to_vec();
            if i > 0 {
                let d = step * (upper[i - 1] - lower[i - 1]);
                x[i - 1] = if x0[i - 1] + d <= upper[i - 1] {
                    x0[i - 1] + d
                } else {
                    x0[i - 1] - d
                };
            }
            let z: Vec<f64> = (0..n)
                .map(|j| to_unbounded(x[j], lower[j], upper[j]))
                .collect();
            initial.push((z, x));
        }
        let problem = Transformed {
            f,
            lower: lower.to_vec(),
            upper: upper.to_vec(),
            initial: initial.clone(),
            calls: RefCell::new(Vec::new()),
        };
        let p = NelderMeadParams {
            initial_step: step,
            max_evaluations: 100_000,
            max_iterations: iterations,
            f_tol_abs: 0.0,
            f_tol_rel: 0.0,
            x_tol: 0.0,
            ..Default::default()
        };
        let res: Res = minimise(
            |x: &[f64]| Ok::<_, String>((f(x), 0.0)),
            x0,
            lower,
            upper,
            &p,
        )
        .unwrap();
        // our run may stop earlier on a collapsed simplex (all f equal); replay argmin for as many iterations
        assert!(
            res.iterations >= iterations / 2,
            "only {} iterations",
            res.iterations
        );
        let solver = NelderMead::new(initial.iter().map(|(z, _)| z.clone()).collect())
            .with_sd_tolerance(0.0)
            .unwrap();
        let out = Executor::new(problem, solver)
            .configure(|s| s.max_iters(res.iterations as u64))
            .run()
            .unwrap();
        let calls = out.problem.problem.as_ref().unwrap().calls.borrow().clone();
        let mut seen = HashSet::new();
        let distinct: Vec<Vec<f64>> = calls
            .iter()
            .filter(|x| seen.insert(x.iter().map(|v| v.to_bits()).collect::<Vec<u64>>()))
            .cloned()
            .collect();

        println!(
            "argmin identity (n = {n}): {} argmin calls, {} distinct, ours {} evaluations + {} cache hits, {} iterations",
            calls.len(),
            distinct.len(),
            res.evaluations,
            res.cache_hits,
            res.iterations
        );
        assert_eq!(res.evaluations, distinct.len());
        assert_eq!(res.evaluations + res.cache_hits, calls.len());
        for (e, x) in res.log.iter().zip(&distinct) {
            assert_eq!(&e.x, x, "evaluation {} differs from argmin", e.index);
        }
        // and argmin's best equals ours
        let best = out.state.best_param.unwrap();
        let xb: Vec<f64> = best
            .iter()
            .enumerate()
            .map(|(j, &z)| to_bounded(z, lower[j], upper[j]))
            .collect();
        assert!(f(&xb) >= res.f_best);
    }

    #[test]
    fn same_evaluation_sequence_as_argmin_nelder_mead() {
        let f3 = |x: &[f64]| {
            (x[0] - 0.3).powi(2)
                + 3.0 * (x[1] + 0.2).powi(2)
                + (x[2] - 2.0).powi(2)
                + 0.4 * x[0] * x[1]
                + 0.1 * x[2].powi(4)
        };
        compare(
            &f3,
            &[0.1, 0.4, 0.5],
            &[-1.0, -1.0, 0.0],
            &[1.0, 1.0, 1.0],
            150,
        );
        compare(&rosenbrock, &[-1.2, 1.0], &[-2.0, -1.0], &[2.0, 3.0], 200);
        let f1 = |x: &[f64]| (x[0] - 0.05).powi(2);
        compare(&f1, &[0.03], &[18.75e-3, 0.0][..1], &[56.25e-3], 80);
    }
}

#[test]
fn default_parameters_on_a_feed_level_shaped_problem() {
    // Feed levels bounded to 0.5–1.5 × 37.5 mm/s; a smooth bowl with its minimum at chosen levels, scaled like
    // an accumulated error (m²). With the default tolerances the simplex must land within 1 % of the range.
    let nominal = 37.5e-3;
    for target in [
        vec![30e-3],
        vec![30e-3, 45e-3],
        vec![30e-3, 45e-3, 40e-3, 25e-3],
    ] {
        let n = target.len();
        let lower = vec![0.5 * nominal; n];
        let upper = vec![1.5 * nominal; n];
        let t = target.clone();
        let res: Res = minimise(
            move |v: &[f64]| {
                let q: f64 = v
                    .iter()
                    .zip(&t)
                    .map(|(a, b)| ((a - b) / 10e-3).powi(2))
                    .sum();
                Ok::<_, String>((1e-6 * (1.0 + q + 0.3 * q * q), 0.0))
            },
            &vec![nominal; n],
            &lower,
            &upper,
            &NelderMeadParams::default(),
        )
        .unwrap();
        let worst = res
            .x_best
            .iter()
            .zip(&target)
            .map(|(a, b)| (a - b).abs() / nominal)
            .fold(0.0, f64::max);
        println!(
            "defaults, n = {n}: {} evaluations, {} cache hits, stop = {:?}, max |Δv|/range = {worst:.2e}",
            res.evaluations, res.cache_hits, res.stop
        );
        assert!(worst < 0.01, "n = {n}: {:?}", res.x_best);
        assert!(res.evaluations <= 100);
        inside(&res, &lower, &upper);
    }
}

#[test]
fn parameter_structs_read_from_partial_toml_with_defaults() {
    let p: NelderMeadParams = toml::from_str("max_evaluations = 60\nx_tol = 1e-4").unwrap();
    assert_eq!(
        p,
        NelderMeadParams {
            max_evaluations: 60,
            x_tol: 1e-4,
            ..Default::default()
        }
    );
    let q: TroubledAreaParams = toml::from_str("padding = 0.002").unwrap();
    assert_eq!(
        q,
        TroubledAreaParams {
            padding: 2e-3,
            ..Default::default()
        }
    );
    assert!(
        toml::from_str::<TroubledAreaParams>("treshold = 1.0").is_err(),
        "unknown fields are refused"
    );
    let d = NelderMeadParams::default();
    assert_eq!(
        (
            d.initial_step,
            d.max_evaluations,
            d.max_iterations,
            d.f_tol_abs,
            d.f_tol_rel,
            d.x_tol
        ),
        (0.1, 100, 10_000, 0.0, 1e-4, 1e-3)
    );
    assert_eq!(
        (d.reflection, d.expansion, d.contraction, d.shrink),
        (1.0, 2.0, 0.5, 0.5)
    );
    assert!(NelderMeadParams {
        contraction: 0.7,
        ..d
    }
    .validate(2)
    .is_err());
    assert!(NelderMeadParams {
        expansion: 0.9,
        ..d
    }
    .validate(2)
    .is_err());
    assert!(NelderMeadParams {
        initial_step: 0.0,
        ..d
    }
    .validate(2)
    .is_err());
    assert!(d.validate(2).is_ok());
}
