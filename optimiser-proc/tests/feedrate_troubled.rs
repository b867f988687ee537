//! Pins the troubled-area detection of the feedrate update (paper §2.2, first block of Fig. 2): troubled
//! sections against analytic threshold crossings of synthetic error bumps, and the centred moving average
//! against hand-computed and brute-force values.

use optimiser_proc::feedrate::{
    centred_moving_average, FeedrateError, TroubledAreaParams, TroubledSection,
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
