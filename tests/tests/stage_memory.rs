//! What a long program's workflow keeps in memory (README "Long programs"): once the ILC compensation has an
//! iterate better than the initial run, nothing holds the initial run's samples any more — not the finished
//! stages' figures (they keep their thinned curves), not the workflow's reference (it keeps only the samples a
//! restart from its checkpoints copies), not the caller (the stage takes the run by value).

use std::sync::Arc;

use cosim_tests::*;
use optimiser_proc::workflow::WorkflowParams;

#[test]
fn the_initial_runs_samples_are_freed_once_a_better_iterate_replaces_it() {
    let out = scratch("stage-memory");
    let mut set = InprocSet::start(
        &job("optimiser-proc/jobs/paper-case.toml"),
        "flexible",
        "analytic",
    )
    .unwrap();
    let params = WorkflowParams::from_job(&set.job);
    let traj = set.trajectory.clone();
    let (freed, comp_a, init_a, trimmed, total) = {
        let mut wf = set.workflow(&out, params);
        let initial = wf.initial(&traj).unwrap();
        assert!(
            wf.reference.is_some(),
            "the initial run saved its checkpoints"
        );
        let init_a = initial.metrics.accumulated_error_mm2;
        let weak = Arc::downgrade(&initial.samples);
        let comp = wf.compensated(initial).unwrap();
        let r = wf
            .reference
            .as_ref()
            .expect("the initial run is the reference");
        (
            weak.upgrade().is_none(),
            comp.metrics.accumulated_error_mm2,
            init_a,
            r.sim.samples.len(),
            r.total,
        )
    };
    set.finish().unwrap();
    assert!(
        comp_a < init_a,
        "the compensation improves: {init_a} → {comp_a} mm²"
    );
    assert!(
        trimmed > 0 && trimmed < total,
        "the reference keeps the samples before its checkpoints only: {trimmed} of {total}"
    );
    assert!(freed, "something still holds the initial run's samples");
}
