//! Pins `sections::accumulated_lower_bound`, the bound a line search stops a run on: for every prefix of a run
//! it never exceeds the accumulated error (Eq. 7) that `section_metrics` gives the whole run — bit for bit in
//! floating point, not just within rounding — it never decreases as the run goes on, and on the whole run it is
//! that accumulated error but for the station at the last sample. Checked on three passes with an air move, a dwell and a pass the run never
//! cuts, and on a single pass without sections.

use nalgebra::Vector3;
use optimiser_proc::metrics::{ErrorSample, MetricsParams};
use optimiser_proc::sections::{accumulated_lower_bound, section_metrics, CutSection};

/// A run of `n` steps at dt = 1 ms along s = 0 … 0.1 m with a dwell (s constant) over 40 steps at s = 0.05 m:
/// in cut over [0.01, 0.03], [0.045, 0.07] and nowhere in [0.08, 0.095]; an error that wanders with s and t.
fn run() -> Vec<ErrorSample> {
    let mut out = Vec::new();
    let mut s: f64 = 0.0;
    for k in 0..1100 {
        let t = k as f64 * 1e-3;
        let dwell = (500..540).contains(&k);
        if !dwell && k > 0 {
            s += 1e-4;
        }
        let in_cut = (0.01..=0.03).contains(&s) || (0.045..=0.07).contains(&s);
        let a = 40e-6 * (1.0 + (s * 300.0).sin()) + 5e-6 * (t * 91.0).cos();
        out.push(ErrorSample {
            t,
            s,
            error: Vector3::new(a, -0.5 * a, 0.2 * a * (t * 13.0).sin()),
            in_cut,
        });
    }
    out
}

fn sections() -> Vec<CutSection> {
    let sec = |a: f64, b: f64, st: Option<(f64, f64)>| CutSection {
        run: (a, b),
        stations: st,
        lines: (1, 2),
        n: [None, None],
    };
    vec![
        sec(0.0, 0.035, Some((0.012, 0.028))),
        sec(0.04, 0.075, None),
        sec(0.078, 0.1, Some((0.08, 0.095))),
    ]
}

fn check(samples: &[ErrorSample], secs: Option<&[CutSection]>) {
    let p = MetricsParams::default();
    let full = section_metrics(samples, 1.0, &p, secs)
        .unwrap()
        .accumulated_error_mm2;
    assert!(full > 0.0);
    let mut prev = 0.0;
    for n in 1..=samples.len() {
        let lb = accumulated_lower_bound(&samples[..n], &p, secs);
        assert!(lb <= full, "prefix {n}: bound {lb} > accumulated {full}");
        assert!(lb >= prev, "prefix {n}: bound {lb} fell from {prev}");
        prev = lb;
    }
    // On the whole run only the last station of the last pass (at the last sample) can be missing.
    assert!(prev >= 0.97 * full, "whole run: bound {prev} of {full}");
    // The bound is not trivial: halfway through it already holds a good part of the total.
    let half = accumulated_lower_bound(&samples[..samples.len() / 2], &p, secs);
    assert!(half > 0.2 * full, "half-way bound {half} of {full}");
}

#[test]
fn bound_over_sections_never_exceeds_the_accumulated_error() {
    let secs = sections();
    check(&run(), Some(&secs));
}

#[test]
fn bound_without_sections_never_exceeds_the_accumulated_error() {
    // One pass: the run's own cutting interval (first to last in-cut sample) as the stations.
    let r: Vec<ErrorSample> = run().into_iter().take(800).collect();
    check(&r, None);
}
