//! Pins the error indices of `optimiser_proc::metrics` (paper Eqs. 6–7, Fig. 5, Table 2) on
//! synthetic signals whose answers are known in closed form or counted by hand.

use nalgebra::Vector3;
use optimiser_proc::metrics::{
    cord_error, cutting_interval, gain, stage_metrics, stage_metrics_in, station_errors,
    station_errors_in, ErrorSample, Gains, Histogram, MetricsError, MetricsParams, StageMetrics,
};

const UM: f64 = 1e-6;
const MM: f64 = 1e-3;

/// Samples s_i = i·ds, t_i = i·dt, with error of norm `norm(s)` along a direction that turns with i (only the norm
/// may matter), in cut for s in [s_in, s_out].
fn run(
    n: usize,
    ds: f64,
    dt: f64,
    s_in: f64,
    s_out: f64,
    norm: impl Fn(f64) -> f64,
) -> Vec<ErrorSample> {
    (0..n)
        .map(|i| {
            let s = i as f64 * ds;
            let a = 0.37 * i as f64;
            let dir = Vector3::new(a.cos() * 0.6, a.sin() * 0.6, 0.8);
            ErrorSample {
                t: i as f64 * dt,
                s,
                error: dir * norm(s),
                in_cut: s >= s_in && s <= s_out,
            }
        })
        .collect()
}

/// Constant ‖e‖ = c inside the cut and 1 mm outside: s = 0..15 mm by 2.5 µm, cut over [2, 12] mm exactly, so the
/// stations are k·0.1 mm for k = 20..=120 (101 stations).
fn constant_case(c: f64) -> Vec<ErrorSample> {
    run(6001, 2.5 * UM, 1e-4, 2.0 * MM, 12.0 * MM, |s| {
        if (2.0 * MM..=12.0 * MM).contains(&s) {
            c
        } else {
            1.0 * MM
        }
    })
}

#[test]
fn cutting_interval_is_first_to_last_in_cut_sample() {
    let s = constant_case(30.0 * UM);
    assert_eq!(cutting_interval(&s), Some((800, 4800)));
    let none: Vec<ErrorSample> = s
        .iter()
        .map(|x| ErrorSample {
            in_cut: false,
            ..*x
        })
        .collect();
    assert_eq!(cutting_interval(&none), None);
    assert_eq!(cutting_interval(&[]), None);
}

#[test]
fn constant_error_below_threshold() {
    let c = 30.0 * UM;
    let samples = constant_case(c);
    let m = stage_metrics(&samples, 0.6, &MetricsParams::default()).unwrap();
    // The 1 mm outside the cut must not count anywhere.
    assert!(
        (m.cord_error_um - 30.0).abs() < 1e-9,
        "cord {}",
        m.cord_error_um
    );
    assert_eq!(m.stations, 101);
    let acc_mm2 = 101.0 * (c / MM).powi(2);
    assert!((m.accumulated_error_mm2 - acc_mm2).abs() < 1e-12 * acc_mm2);
    assert!((m.rms_error_um - 30.0).abs() < 1e-9);
    assert_eq!(m.share_below_threshold, 1.0);
    assert_eq!(m.histogram.counts, vec![101]);
    assert_eq!(m.histogram.fractions, vec![1.0]);
    assert_eq!(m.histogram.bin_edges_um, vec![0.0, 50.0]);
    assert_eq!(m.cycle_time_s, 0.6);
    assert!((m.t_cut_start_s - 0.08).abs() < 1e-12 && (m.t_cut_end_s - 0.48).abs() < 1e-12);
}

#[test]
fn constant_error_above_threshold() {
    let c = 60.0 * UM;
    let m = stage_metrics(&constant_case(c), 0.6, &MetricsParams::default()).unwrap();
    assert!((m.cord_error_um - 60.0).abs() < 1e-9);
    let acc_mm2 = 101.0 * (c / MM).powi(2);
    assert!((m.accumulated_error_mm2 - acc_mm2).abs() < 1e-12 * acc_mm2);
    assert_eq!(m.share_below_threshold, 0.0);
    assert_eq!(m.histogram.counts, vec![0, 101]);
    assert_eq!(m.histogram.fractions, vec![0.0, 1.0]);
    assert_eq!(m.histogram.bin_edges_um, vec![0.0, 50.0, 100.0]);
}

/// Triangle ‖e‖(s) over the cut [2, 13] mm, 0 at the ends and 200 µm at s = 7.5 mm.
fn triangle(s: f64) -> f64 {
    200.0 * UM * (1.0 - (s - 7.5 * MM).abs() / (5.5 * MM)).max(0.0)
}

#[test]
fn accumulated_error_does_not_depend_on_feed_or_time_step() {
    // Run A: 37.5 mm/s at dt = 1e-4 s (3.75 µm per step); run B: half the feed at half the time step
    // (four times the samples); both hold the kink s = 7.5 mm as a sample, so linear interpolation is exact.
    let a = run(4000, 3.75 * UM, 1e-4, 2.0 * MM, 13.0 * MM, triangle);
    let b = run(16000, 1.875 * UM, 0.5e-4, 2.0 * MM, 13.0 * MM, triangle);
    let p = MetricsParams::default();
    let ma = stage_metrics(&a, 0.4, &p).unwrap();
    let mb = stage_metrics(&b, 1.6, &p).unwrap();
    assert_eq!(ma.stations, mb.stations);
    let rel =
        (ma.accumulated_error_mm2 - mb.accumulated_error_mm2).abs() / ma.accumulated_error_mm2;
    assert!(
        rel < 1e-9,
        "A {} B {} rel {rel}",
        ma.accumulated_error_mm2,
        mb.accumulated_error_mm2
    );

    // Independent oracle: the first in-cut samples are 2.0025 mm (A) and 2.000625 mm (B), the last 12.9975 mm and
    // 12.999375 mm, so the stations are k·0.1 mm for k = 21..=129.
    assert_eq!(ma.stations, 109);
    let oracle_m2: f64 = (21..=129)
        .map(|k| triangle(k as f64 * 0.1 * MM).powi(2))
        .sum();
    let rel = (ma.accumulated_error_mm2 - oracle_m2 * 1e6).abs() / (oracle_m2 * 1e6);
    assert!(rel < 1e-9, "rel {rel}");
    assert!((ma.cord_error_um - 200.0).abs() < 1e-9 && (mb.cord_error_um - 200.0).abs() < 1e-9);
    assert!((ma.share_below_threshold - mb.share_below_threshold).abs() < 1e-15);

    // Sanity of the argument: a sum over time samples would differ by the ratio of sample counts (~ 2×).
    let time_sum = |v: &[ErrorSample]| {
        v.iter()
            .filter(|x| x.in_cut)
            .map(|x| x.error.norm_squared())
            .sum::<f64>()
    };
    assert!(time_sum(&b) / time_sum(&a) > 1.9);
}

#[test]
fn ramp_gives_rms_share_and_histogram_of_the_path() {
    // ‖e‖ = 0.5 µm + 10 µm/mm · s over the cut [0, 20] mm: at station k (0.1 mm) ‖e‖ = (k + 0.5) µm, k = 0..=200,
    // never on a bin edge.
    let samples = run(8001, 2.5 * UM, 1e-4, 0.0, 20.0 * MM, |s| {
        0.5 * UM + 0.01 * s
    });
    let m = stage_metrics(&samples, 1.0, &MetricsParams::default()).unwrap();
    assert_eq!(m.stations, 201);
    assert_eq!(m.histogram.counts, vec![50, 50, 50, 50, 1]);
    assert!((m.share_below_threshold - 50.0 / 201.0).abs() < 1e-15);
    let sum_sq: f64 = (0..=200).map(|k| (k as f64 + 0.5).powi(2)).sum(); // µm²
    assert!((m.rms_error_um - (sum_sq / 201.0).sqrt()).abs() < 1e-9);
    assert!((m.accumulated_error_mm2 - sum_sq * 1e-6).abs() < 1e-9 * sum_sq * 1e-6);
    assert!((m.cord_error_um - 200.5).abs() < 1e-9);
}

#[test]
fn histogram_of_known_values() {
    let v: Vec<f64> = [10.0, 20.0, 60.0, 120.0, 130.0, 140.0, 260.0]
        .iter()
        .map(|x| x * UM)
        .collect();
    let h = Histogram::from_values(&v, 50.0 * UM).unwrap();
    assert_eq!(h.counts, vec![2, 1, 3, 0, 0, 1]);
    assert_eq!(
        h.bin_edges_um,
        vec![0.0, 50.0, 100.0, 150.0, 200.0, 250.0, 300.0]
    );
    let f: Vec<f64> = [2.0, 1.0, 3.0, 0.0, 0.0, 1.0]
        .iter()
        .map(|c| c / 7.0)
        .collect();
    for (a, b) in h.fractions.iter().zip(&f) {
        assert!((a - b).abs() < 1e-15);
    }
    let cum = h.cumulative_below();
    let expect = [
        0.0,
        2.0 / 7.0,
        3.0 / 7.0,
        6.0 / 7.0,
        6.0 / 7.0,
        6.0 / 7.0,
        1.0,
    ];
    assert_eq!(cum.len(), expect.len());
    for (a, b) in cum.iter().zip(&expect) {
        assert!((a - b).abs() < 1e-12, "{cum:?}");
    }
    // Bins are half-open [lo, hi): 50 µm belongs to the second group; 20 µm groups change the layout.
    let h = Histogram::from_values(&[0.0, 50.0 * UM], 50.0 * UM).unwrap();
    assert_eq!(h.counts, vec![1, 1]);
    let h = Histogram::from_values(&v, 20.0 * UM).unwrap();
    assert_eq!(h.bins(), 14);
    assert_eq!(h.counts.iter().sum::<usize>(), 7);
    assert_eq!(
        (h.counts[0], h.counts[1], h.counts[3], h.counts[13]),
        (1, 1, 1, 1)
    );
    // Errors instead of panics.
    assert!(matches!(
        Histogram::from_values(&[-1.0], 50.0 * UM),
        Err(MetricsError::NegativeValue { index: 0, .. })
    ));
    assert!(matches!(
        Histogram::from_values(&[1.0], 0.0),
        Err(MetricsError::InvalidParameter { .. })
    ));
    assert!(matches!(
        Histogram::from_values(&[1.0], 1e-12),
        Err(MetricsError::TooMany { .. })
    ));
}

#[test]
fn standstill_samples_do_not_change_station_metrics_but_count_for_cord() {
    let base = run(4000, 3.75 * UM, 1e-4, 2.0 * MM, 13.0 * MM, triangle);
    // Insert a dwell at sample 2000 (s = 7.5 mm): 50 samples at the same s with a larger error, then one step back.
    let mut dwell = base[..=2000].to_vec();
    let at = base[2000];
    for j in 1..=50 {
        dwell.push(ErrorSample {
            t: at.t + j as f64 * 1e-4,
            error: Vector3::new(0.0, 300.0 * UM, 0.0),
            ..at
        });
    }
    dwell.push(ErrorSample {
        t: at.t + 51e-4,
        s: at.s - 1.0 * UM,
        error: Vector3::new(0.0, 0.0, 250.0 * UM),
        ..at
    });
    dwell.extend(base[2001..].iter().map(|x| ErrorSample {
        t: x.t + 52e-4,
        ..*x
    }));

    let p = MetricsParams::default();
    let m0 = stage_metrics(&base, 0.4, &p).unwrap();
    let m1 = stage_metrics(&dwell, 0.4052, &p).unwrap();
    assert_eq!(m0.stations, m1.stations);
    assert_eq!(m0.accumulated_error_mm2, m1.accumulated_error_mm2);
    assert_eq!(m0.histogram, m1.histogram);
    assert!((m0.cord_error_um - 200.0).abs() < 1e-9);
    assert!(
        (m1.cord_error_um - 300.0).abs() < 1e-9,
        "dwell peak must count for Eq. 6"
    );
    let peak = cord_error(&dwell).unwrap();
    assert_eq!(peak.index, 2001);
}

#[test]
fn station_errors_interpolate_linearly_in_s() {
    // Two samples in cut: s = 0.05 mm (10 µm) and 0.35 mm (40 µm) → stations 0.1, 0.2, 0.3 mm at 15, 25, 35 µm.
    let mk = |t: f64, s: f64, e: f64| ErrorSample {
        t,
        s,
        error: Vector3::new(e, 0.0, 0.0),
        in_cut: true,
    };
    let v = [mk(0.0, 0.05 * MM, 10.0 * UM), mk(1.0, 0.35 * MM, 40.0 * UM)];
    let st = station_errors(&v, 0.1 * MM).unwrap();
    assert_eq!(st.len(), 3);
    for (k, (s, e)) in st.points().into_iter().enumerate() {
        assert!((s - (k + 1) as f64 * 0.1 * MM).abs() < 1e-15);
        assert!(
            (e - (15.0 + 10.0 * k as f64) * UM).abs() < 1e-15,
            "station {k}: {e}"
        );
    }
    // A cut shorter than a station spacing and between two stations has no station.
    let v = [mk(0.0, 0.11 * MM, 1.0 * UM), mk(1.0, 0.19 * MM, 1.0 * UM)];
    assert!(matches!(
        station_errors(&v, 0.1 * MM),
        Err(MetricsError::NoStations { .. })
    ));
}

#[test]
fn invalid_inputs_are_errors() {
    let mut s = constant_case(30.0 * UM);
    let p = MetricsParams::default();
    let bad = MetricsParams {
        station_spacing_m: 0.0,
        ..p
    };
    assert!(matches!(
        stage_metrics(&s, 1.0, &bad),
        Err(MetricsError::InvalidParameter {
            name: "station_spacing_m",
            ..
        })
    ));
    assert!(matches!(
        stage_metrics(&s, f64::NAN, &p),
        Err(MetricsError::InvalidParameter { .. })
    ));
    s[1000].error.x = f64::NAN;
    assert_eq!(
        stage_metrics(&s, 1.0, &p),
        Err(MetricsError::NonFinite {
            index: 1000,
            field: "error"
        })
    );
    let none: Vec<ErrorSample> = s
        .iter()
        .map(|x| ErrorSample {
            in_cut: false,
            ..*x
        })
        .collect();
    assert_eq!(
        stage_metrics(&none, 1.0, &p),
        Err(MetricsError::NoCuttingInterval)
    );
    assert_eq!(cord_error(&none), Err(MetricsError::NoCuttingInterval));
}

fn stage(cord_um: f64, acc_mm2: f64) -> StageMetrics {
    StageMetrics {
        cord_error_um: cord_um,
        accumulated_error_mm2: acc_mm2,
        rms_error_um: 0.0,
        share_below_threshold: 0.0,
        cycle_time_s: 1.0,
        histogram: Histogram::from_values(&[], 50.0 * UM).unwrap(),
        stations: 0,
        t_cut_start_s: 0.0,
        t_cut_end_s: 1.0,
        gains: None,
        sections: Vec::new(),
        vibration: None,
    }
}

#[test]
fn gains_as_in_table_2() {
    // Hand-made: 123 / 400 = 0.3075 → 69.25 %; 17 / 2000 = 0.0085 → 99.15 % (the paper's gains w.r.t. initial);
    // 123 / 150 = 0.82 → 18 %; 17 / 25 = 0.68 → 32 %.
    let (i, c, o) = (stage(400.0, 2000.0), stage(150.0, 25.0), stage(123.0, 17.0));
    let g = Gains::from_stages(Some(&i), Some(&c), Some(&o));
    let close = |a: Option<f64>, b: f64| (a.unwrap() - b).abs() < 1e-12;
    assert!(close(g.cord_vs_initial, 0.6925), "{g:?}");
    assert!(close(g.acc_vs_initial, 0.9915));
    assert!(close(g.cord_vs_compensated, 0.18));
    assert!(close(g.acc_vs_compensated, 0.32));
    assert!((gain(95.712, 120.0).unwrap() - 0.2024).abs() < 1e-12);

    // Before the feedrate stage the gains are those of the compensated stage w.r.t. initial.
    let g = Gains::from_stages(Some(&i), Some(&c), None);
    assert!(close(g.cord_vs_initial, 0.625) && close(g.acc_vs_initial, 0.9875));
    assert_eq!((g.cord_vs_compensated, g.acc_vs_compensated), (None, None));
    assert!(Gains::from_stages(Some(&i), None, None).is_empty());
    assert!(Gains::from_stages(None, Some(&c), Some(&o))
        .cord_vs_initial
        .is_none());
    // A zero reference gives no gain rather than an infinity.
    assert_eq!(gain(1.0, 0.0), None);
    let g = Gains::from_stages(Some(&stage(0.0, 0.0)), Some(&c), None);
    assert!(g.is_empty());
}

#[test]
fn summary_json_field_names() {
    let m = stage_metrics(&constant_case(30.0 * UM), 0.6, &MetricsParams::default()).unwrap();
    let v = serde_json::to_value(&m).unwrap();
    for key in [
        "cord_error_um",
        "accumulated_error_mm2",
        "rms_error_um",
        "share_below_threshold",
        "cycle_time_s",
        "histogram",
        "stations",
        "t_cut_start_s",
        "t_cut_end_s",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert!(
        v["histogram"].get("bin_edges_um").is_some() && v["histogram"].get("fractions").is_some()
    );
    let back: StageMetrics = serde_json::from_value(v).unwrap();
    assert_eq!(back, m);
    let g = serde_json::to_value(Gains::from_stages(
        Some(&stage(400.0, 2000.0)),
        Some(&stage(150.0, 25.0)),
        None,
    ))
    .unwrap();
    for key in [
        "cord_vs_initial",
        "cord_vs_compensated",
        "acc_vs_initial",
        "acc_vs_compensated",
    ] {
        assert!(g.get(key).is_some(), "missing {key}");
    }
    assert!(g["cord_vs_compensated"].is_null());
}

#[test]
fn error_exactly_at_threshold_is_not_below() {
    // "Below the threshold" is strict and the 50 µm groups are [lo, hi): ‖e‖ = 50 µm exactly counts in neither
    // the share below nor the first group.
    let v: Vec<ErrorSample> = (0..=400)
        .map(|i| ErrorSample {
            t: i as f64 * 1e-4,
            s: i as f64 * 2.5 * UM,
            error: Vector3::new(50e-6, 0.0, 0.0), // the literal of the default, not 50.0 * 1e-6
            in_cut: true,
        })
        .collect();
    let m = stage_metrics(&v, 0.04, &MetricsParams::default()).unwrap();
    assert_eq!(m.stations, 11);
    assert_eq!(m.share_below_threshold, 0.0);
    assert_eq!(m.histogram.counts, vec![0, 11]);
}

#[test]
fn common_station_range_compares_runs_with_different_cutting_intervals() {
    // Two runs with the same error profile (triangle over [2, 13] mm, 0 elsewhere); run B also touches the stock
    // briefly at s = 14 mm (a stray contact after the exit), which stretches its own cutting interval to 14 mm.
    let a = run(4800, 3.75 * UM, 1e-4, 2.0 * MM, 13.0 * MM, triangle);
    let b: Vec<ErrorSample> = a
        .iter()
        .map(|x| ErrorSample {
            in_cut: x.in_cut || (x.s - 14.0 * MM).abs() < 2.0 * UM,
            ..*x
        })
        .collect();
    let p = MetricsParams::default();
    let (oa, ob) = (
        stage_metrics(&a, 0.5, &p).unwrap(),
        stage_metrics(&b, 0.5, &p).unwrap(),
    );
    // Own intervals: B has the ten stations of (13, 14] mm more (all at zero error, so the same sum here) ...
    assert_eq!(ob.stations, oa.stations + 10);
    // ... and with a shared range both have exactly the stations of [1, 15] mm that their samples cover
    // (s up to 17.99625 mm): k = 10..=150, 141 stations, and equal sums.
    let range = Some((1.0 * MM, 15.0 * MM));
    let (ca, cb) = (
        stage_metrics_in(&a, 0.5, &p, range).unwrap(),
        stage_metrics_in(&b, 0.5, &p, range).unwrap(),
    );
    assert_eq!((ca.stations, cb.stations), (141, 141));
    assert_eq!(ca.accumulated_error_mm2, cb.accumulated_error_mm2);
    // Hand value: the sum of triangle(s_k)² over the stations, stations outside [2, 13] mm adding zero (the
    // linear interpolation between samples 3.75 µm apart is exact but next to the kinks at 2 and 13 mm).
    let hand: f64 = (10..=150)
        .map(|k| triangle(k as f64 * 0.1 * MM).powi(2))
        .sum::<f64>()
        * 1e6;
    assert!(
        (ca.accumulated_error_mm2 - hand).abs() < 1e-6 * hand,
        "{} vs {hand}",
        ca.accumulated_error_mm2
    );
    // The cord error stays on each run's own cutting interval (Eq. 6).
    assert_eq!(ca.cord_error_um, oa.cord_error_um);
    // A range beyond the samples keeps only the covered stations; an inverted range is an error.
    let st = station_errors_in(&a, 0.1 * MM, Some((17.0 * MM, 30.0 * MM))).unwrap();
    assert_eq!(st.len(), 10, "17.0 ..= 17.9 mm");
    assert!(station_errors_in(&a, 0.1 * MM, Some((5.0 * MM, 4.0 * MM))).is_err());
}

/// What a run keeps in memory per step (README "Long programs", the per-step bound): one error sample.
#[test]
fn an_error_sample_takes_48_bytes() {
    assert_eq!(
        std::mem::size_of::<optimiser_proc::metrics::ErrorSample>(),
        48
    );
}
