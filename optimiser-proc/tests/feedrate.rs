//! Pins the feedrate-update core (paper §2.2): troubled-section detection against analytic threshold crossings
//! of synthetic error bumps, the centred moving average against hand-computed and brute-force values, and the
//! bounded Nelder–Mead against known minima (Rosenbrock, a KKT point on a bound), against argmin 0.11's own
//! `NelderMead` iteration (bit-identical evaluation sequence), and for its log / cache / budget / error contract.

use std::cell::{Cell, RefCell};
use std::collections::HashSet;

use optimiser_proc::feedrate::{
    centred_moving_average, minimise, to_bounded, to_unbounded, FeedrateError, NelderMeadParams,
    NelderMeadResult, OptimiseError, StopReason, TroubledAreaParams, TroubledSection,
};

// ───────────────────────────── troubled sections ─────────────────────────────

const BASE: f64 = 20e-6;
const THR: f64 = 50e-6;

/// Uniform grid on [0, len] with `n + 1` samples.
fn grid(len: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|i| len * i as f64 / n as f64).collect()
}

/// Baseline plus Gaussian bumps (centre, amplitude, sigma), all in m.
fn bumps(s: &[f64], list: &[(f64, f64, f64)]) -> Vec<f64> {
    s.iter()
        .map(|&x| {
            BASE + list
                .iter()
                .map(|&(c, a, sg)| a * (-(x - c).powi(2) / (2.0 * sg * sg)).exp())
                .sum::<f64>()
        })
        .collect()
}

/// Analytic half-width of the above-threshold part of one bump: BASE + a·exp(−d²/2σ²) = THR.
fn half_width(a: f64, sigma: f64) -> f64 {
    sigma * (2.0 * (a / (THR - BASE)).ln()).sqrt()
}

fn params(padding: f64, min_gap: f64) -> TroubledAreaParams {
    TroubledAreaParams {
        threshold: THR,
        padding,
        min_gap,
    }
}

#[test]
fn two_bumps_at_entry_and_exit_give_two_padded_sections_at_the_analytic_crossings() {
    let s = grid(0.1, 10_000); // ds = 10 µm
    let (ca, aa, sa) = (0.01, 120e-6, 1e-3);
    let (cb, ab, sb) = (0.09, 80e-6, 0.5e-3);
    let e = bumps(&s, &[(ca, aa, sa), (cb, ab, sb)]);
    let p = TroubledAreaParams::default();
    assert_eq!((p.threshold, p.padding, p.min_gap), (50e-6, 1e-3, 2e-3));
    let secs = optimiser_proc::feedrate::troubled_sections(&s, &e, [0.0, 0.1], &p).unwrap();
    assert_eq!(secs.len(), 2, "{secs:?}");
    let (da, db) = (half_width(aa, sa), half_width(ab, sb));
    // linear interpolation of a smooth bump on a 10 µm grid: crossing error ≲ ds²·|e''|/(8|e'|) ≪ 0.1 µm
    let tol = 1e-7;
    assert!(
        (secs[0].s_a - (ca - da - 1e-3)).abs() < tol,
        "{:?} vs {}",
        secs[0],
        ca - da - 1e-3
    );
    assert!((secs[0].s_b - (ca + da + 1e-3)).abs() < tol);
    assert!((secs[1].s_a - (cb - db - 1e-3)).abs() < tol);
    assert!((secs[1].s_b - (cb + db + 1e-3)).abs() < tol);
    // the peaks are the bump tops, which lie on grid samples
    assert!((secs[0].peak_error - (BASE + aa)).abs() < 1e-12);
    assert!((secs[0].s_peak - ca).abs() < 1e-12);
    assert!((secs[1].peak_error - (BASE + ab)).abs() < 1e-12);
    assert!((secs[1].s_peak - cb).abs() < 1e-12);
    assert!(secs[0].s_b < secs[1].s_a);
}

#[test]
fn padding_is_added_exactly_on_each_side() {
    let s = grid(0.1, 10_000);
    let list = [(0.03, 100e-6, 1e-3), (0.07, 60e-6, 2e-3)];
    let e = bumps(&s, &list);
    let raw =
        optimiser_proc::feedrate::troubled_sections(&s, &e, [0.0, 0.1], &params(0.0, 0.0)).unwrap();
    let pad = 1.5e-3;
    let padded =
        optimiser_proc::feedrate::troubled_sections(&s, &e, [0.0, 0.1], &params(pad, 0.0)).unwrap();
    assert_eq!(raw.len(), 2);
    assert_eq!(padded.len(), 2);
    for (r, p) in raw.iter().zip(&padded) {
        assert!((r.s_a - pad - p.s_a).abs() < 1e-15, "{r:?} {p:?}");
        assert!((r.s_b + pad - p.s_b).abs() < 1e-15);
        assert_eq!(r.peak_error, p.peak_error);
        // raw ends are threshold crossings: the interpolated error there is the threshold
        // (linear interpolation on a 10 µm grid: error ≲ ds²·|e''|/8 ≈ 1e-9 m)
        for end in [r.s_a, r.s_b] {
            let e_end = bumps(&[end], &list)[0];
            assert!((e_end - THR).abs() < 1e-8, "error at {end}: {e_end}");
        }
    }
}

#[test]
fn close_bumps_merge_when_the_padded_gap_is_below_min_gap() {
    let s = grid(0.1, 10_000);
    let (c1, c2, a, sg) = (0.040, 0.046, 80e-6, 0.5e-3);
    let e = bumps(&s, &[(c1, a, sg), (c2, a, sg)]);
    let d = half_width(a, sg);
    let pad = 1e-3;
    // gap between the padded sections: (c2 − d − pad) − (c1 + d + pad)
    let gap = (c2 - c1) - 2.0 * d - 2.0 * pad;
    assert!(
        (gap - 2.5994e-3).abs() < 1e-6,
        "hand value of the gap: {gap}"
    );
    let apart =
        optimiser_proc::feedrate::troubled_sections(&s, &e, [0.0, 0.1], &params(pad, gap - 1e-5))
            .unwrap();
    assert_eq!(apart.len(), 2, "{apart:?}");
    assert!((apart[1].s_a - apart[0].s_b - gap).abs() < 2e-7);
    let merged =
        optimiser_proc::feedrate::troubled_sections(&s, &e, [0.0, 0.1], &params(pad, gap + 1e-5))
            .unwrap();
    assert_eq!(merged.len(), 1, "{merged:?}");
    assert!((merged[0].s_a - (c1 - d - pad)).abs() < 1e-7);
    assert!((merged[0].s_b - (c2 + d + pad)).abs() < 1e-7);
    assert!((merged[0].peak_error - (BASE + a)).abs() < 1e-9);
    // overlapping padded sections always merge, even with min_gap = 0
    let wide = optimiser_proc::feedrate::troubled_sections(&s, &e, [0.0, 0.1], &params(3e-3, 0.0))
        .unwrap();
    assert_eq!(wide.len(), 1);
}

#[test]
fn clipping_to_the_admissible_range() {
    let s = grid(0.1, 10_000);
    let (c, a, sg) = (0.003, 120e-6, 1e-3);
    let e = bumps(&s, &[(c, a, sg), (0.097, a, sg)]);
    let d = half_width(a, sg); // ≈ 1.665 mm: raw [1.335, 4.665] mm, padded [0.335, 5.665] mm
    let p = TroubledAreaParams::default();
    let secs = optimiser_proc::feedrate::troubled_sections(&s, &e, [2e-3, 0.096], &p).unwrap();
    assert_eq!(secs.len(), 2, "{secs:?}");
    assert_eq!(secs[0].s_a, 2e-3);
    assert!((secs[0].s_b - (c + d + 1e-3)).abs() < 1e-7);
    assert!((secs[0].s_peak - c).abs() < 1e-12);
    assert!((secs[1].s_a - (0.097 - d - 1e-3)).abs() < 1e-7);
    assert_eq!(secs[1].s_b, 0.096);
    // peak of a clipped section: inside the clipped range only (the exit bump's top at 97 mm is outside)
    assert!(
        secs[1].peak_error < BASE + a && secs[1].s_peak == 0.096,
        "{:?}",
        secs[1]
    );
    // s_min beyond the raw part (4.665 mm) but inside the padding: padding alone never creates a section
    let secs = optimiser_proc::feedrate::troubled_sections(&s, &e, [5e-3, 0.1], &p).unwrap();
    assert_eq!(secs.len(), 1);
    assert!(secs[0].s_a > 0.09);
}

#[test]
fn error_above_threshold_at_the_first_sample_starts_there() {
    let s = grid(0.05, 5_000);
    let e: Vec<f64> = s
        .iter()
        .map(|&x| if x < 0.004 { 90e-6 } else { 10e-6 })
        .collect();
    let secs = optimiser_proc::feedrate::troubled_sections(&s, &e, [0.0, 0.05], &params(0.0, 0.0))
        .unwrap();
    assert_eq!(secs.len(), 1);
    assert_eq!(secs[0].s_a, 0.0);
    // the step falls between the samples at 3.99 and 4.00 mm: crossing at 3.99 + (90−50)/80 · 0.01 mm
    assert!(
        (secs[0].s_b - (0.00399 + 0.5 * 1e-5)).abs() < 1e-12,
        "{:?}",
        secs[0]
    );
    assert_eq!(secs[0].peak_error, 90e-6);
    assert_eq!(secs[0].s_peak, 0.0);
}

#[test]
fn nothing_above_threshold_gives_no_section() {
    let s = grid(0.1, 1000);
    let e = bumps(&s, &[(0.05, 30e-6, 1e-3)]); // peaks at exactly 50 µm − rounding: not strictly above
    let mut at_thr = e.clone();
    at_thr.iter_mut().for_each(|v| *v = v.min(THR));
    let p = TroubledAreaParams::default();
    assert!(
        optimiser_proc::feedrate::troubled_sections(&s, &at_thr, [0.0, 0.1], &p)
            .unwrap()
            .is_empty()
    );
    let low: Vec<f64> = e.iter().map(|v| 0.9 * v).collect();
    assert!(
        optimiser_proc::feedrate::troubled_sections(&s, &low, [0.0, 0.1], &p)
            .unwrap()
            .is_empty()
    );
}

#[test]
fn troubled_sections_reject_bad_input() {
    let p = TroubledAreaParams::default();
    let f = optimiser_proc::feedrate::troubled_sections;
    assert!(matches!(
        f(&[0.0, 1.0], &[0.0], [0.0, 1.0], &p),
        Err(FeedrateError::LengthMismatch { .. })
    ));
    assert!(matches!(
        f(&[], &[], [0.0, 1.0], &p),
        Err(FeedrateError::Empty { .. })
    ));
    assert!(matches!(
        f(&[0.0, 1.0, 0.5], &[0.0; 3], [0.0, 1.0], &p),
        Err(FeedrateError::NotMonotonic { index: 2, .. })
    ));
    assert!(matches!(
        f(&[0.0, 1.0], &[0.0, f64::NAN], [0.0, 1.0], &p),
        Err(FeedrateError::NonFinite { index: 1, .. })
    ));
    assert!(matches!(
        f(&[0.0, 1.0], &[0.0; 2], [1.0, 0.0], &p),
        Err(FeedrateError::InvalidParameter { .. })
    ));
    let neg = TroubledAreaParams {
        padding: -1e-3,
        ..p
    };
    assert!(matches!(
        f(&[0.0, 1.0], &[0.0; 2], [0.0, 1.0], &neg),
        Err(FeedrateError::InvalidParameter {
            name: "padding",
            ..
        })
    ));
    let sec = TroubledSection {
        s_a: 0.1,
        s_b: 0.25,
        peak_error: 0.0,
        s_peak: 0.2,
    };
    assert!((sec.length() - 0.15).abs() < 1e-15);
}

// ───────────────────────────── moving average ─────────────────────────────

#[test]
fn moving_average_of_a_step_is_the_hand_counted_fraction() {
    // dt = 1 ms, window 100 ms → 101 samples in the interior; step to 1 at t ≥ 0.5 s (sample 500)
    let t: Vec<f64> = (0..=1000).map(|i| i as f64 * 1e-3).collect();
    let x: Vec<f64> = (0..=1000)
        .map(|i| if i >= 500 { 1.0 } else { 0.0 })
        .collect();
    let m = centred_moving_average(&t, &x, 0.1).unwrap();
    for (i, expected) in [
        (500, 51.0 / 101.0),
        (449, 0.0),
        (450, 1.0 / 101.0),
        (549, 100.0 / 101.0),
        (550, 1.0),
        (520, 71.0 / 101.0),
    ] {
        assert!(
            (m[i] - expected).abs() < 1e-14,
            "sample {i}: {} vs {expected}",
            m[i]
        );
    }
}

#[test]
fn moving_average_shrinks_symmetrically_at_the_edges() {
    // x = t² on a uniform grid: a centred window of 2k+1 samples gives t_i² + dt²·k(k+1)/3 (hand sum of j²)
    let dt = 1e-3;
    let t: Vec<f64> = (0..=400).map(|i| i as f64 * dt).collect();
    let x: Vec<f64> = t.iter().map(|v| v * v).collect();
    let w = 0.02; // 20 ms → k = 10 in the interior
    let m = centred_moving_average(&t, &x, w).unwrap();
    assert_eq!(m[0], x[0]);
    assert_eq!(m[400], x[400]);
    for i in [1usize, 3, 7, 10, 11, 200, 393, 399] {
        let k = i.min(400 - i).min(10) as f64;
        let expected = t[i] * t[i] + dt * dt * k * (k + 1.0) / 3.0;
        assert!(
            (m[i] - expected).abs() < 1e-15,
            "i = {i}: {} vs {expected}",
            m[i]
        );
    }
    // a linear signal is reproduced exactly (within rounding), edges included
    let lin: Vec<f64> = t.iter().map(|v| 3.0 * v - 0.5).collect();
    let ml = centred_moving_average(&t, &lin, w).unwrap();
    for (a, b) in ml.iter().zip(&lin) {
        assert!((a - b).abs() < 1e-14);
    }
}

#[test]
fn moving_average_matches_a_brute_force_definition_on_a_non_uniform_grid() {
    let mut state = 12345u64;
    let mut rnd = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut t = vec![0.0];
    for _ in 0..2000 {
        let last = *t.last().unwrap();
        t.push(last + 1e-4 * (0.2 + 1.6 * rnd()));
    }
    let x: Vec<f64> = t.iter().map(|_| 1e-4 * rnd()).collect();
    for w in [0.0, 5e-4, 0.01, 0.05] {
        let m = centred_moving_average(&t, &x, w).unwrap();
        let (t0, tl) = (t[0], *t.last().unwrap());
        for i in 0..t.len() {
            let h = (w / 2.0).min(t[i] - t0).min(tl - t[i]);
            let slack = 1e-9 * (tl - t0);
            let (sum, cnt) = t
                .iter()
                .zip(&x)
                .filter(|(tj, _)| (**tj - t[i]).abs() <= h + slack)
                .fold((0.0, 0usize), |(s, c), (_, xj)| (s + xj, c + 1));
            assert!((m[i] - sum / cnt as f64).abs() < 1e-15, "w = {w}, i = {i}");
        }
    }
    let m0 = centred_moving_average(&t, &x, 0.0).unwrap();
    assert!(m0 == x, "a zero window must return the input");
    assert!(matches!(
        centred_moving_average(&[0.0, 0.0], &[1.0, 1.0], 0.1),
        Err(FeedrateError::NotMonotonic { .. })
    ));
    assert!(matches!(
        centred_moving_average(&t, &x, -1.0),
        Err(FeedrateError::InvalidParameter { .. })
    ));
}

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
