//! The feedrate stage end to end on a small case (flexible robot, analytic cutter, in-process): troubled
//! sections are found and reported, every Nelder–Mead evaluation (levels inside the bounds) is logged, and
//! the optimised trajectory is never worse than the compensated one on the objective (Eq. 7).

use cosim_tests::*;
use optimiser_proc::workflow::optimised::FeedrateParams;

#[test]
fn feedrate_stage_on_the_short_case() {
    let out = scratch("feed");
    let mut fp = FeedrateParams::default();
    fp.troubled.threshold = 10e-6; // the short case's compensated error stays below 50 µm
    fp.nelder_mead.max_evaluations = 4;
    fp.recompensation_iterations = 1;
    let s = run_inproc_all(
        &job("tests/jobs/short.toml"),
        &out,
        "flexible",
        "analytic",
        3,
        Some(fp),
    )
    .unwrap();
    let f = s.feedrate.as_ref().expect("feedrate report");
    assert!(!f.sections.is_empty(), "troubled sections found: {f:?}");
    let evals = &f.evaluations;
    assert!(!evals.is_empty() && evals.len() <= 4, "{f:?}");
    let v = 37.5;
    for (levels, _, _) in evals {
        for &l in levels {
            assert!(
                (0.5 * v - 1e-9..=1.5 * v + 1e-9).contains(&l),
                "level {l} mm/s inside the bounds"
            );
        }
    }
    let (c, o) = (&s.stages["compensated"], &s.stages["optimised"]);
    assert!(
        o.accumulated_error_mm2 <= c.accumulated_error_mm2 * (1.0 + 1e-12),
        "{} vs {}",
        o.accumulated_error_mm2,
        c.accumulated_error_mm2
    );
    assert!(s.gains.acc_vs_compensated.is_some() && s.gains.cord_vs_compensated.is_some());
    assert!(out.join("run_optimised.csv").exists());
}
