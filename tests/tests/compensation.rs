//! Path compensation by mirroring on a small case (flexible robot, analytic cutter, in-process transport): the
//! first iterations reduce the accumulated error monotonically, the compensated stage removes most of it, and
//! the results of the earlier stage stay on disk.

use cosim_tests::*;

#[test]
fn mirroring_converges_on_the_short_case() {
    let out = scratch("comp");
    let s = run_inproc_stages(
        &job("tests/jobs/short.toml"),
        &out,
        "flexible",
        "analytic",
        3,
    )
    .unwrap();
    let acc: Vec<f64> = s.runs.iter().map(|r| r.accumulated_error_mm2).collect();
    assert!(acc.len() >= 2, "{acc:?}");
    assert!(
        acc[1] < 0.5 * acc[0],
        "first mirroring iteration halves the accumulated error at least: {acc:?}"
    );
    let initial = &s.stages["initial"];
    let comp = &s.stages["compensated"];
    assert!(
        comp.accumulated_error_mm2 < 0.2 * initial.accumulated_error_mm2,
        "{acc:?}"
    );
    assert!(comp.cord_error_um < initial.cord_error_um);
    let g = s.gains.acc_vs_initial.unwrap();
    assert!(g > 0.8, "gain {g}");
    for f in ["run_initial.csv", "run_compensated.csv", "summary.json"] {
        assert!(out.join(f).exists(), "{f} written");
    }
}
