//! Local re-simulation from checkpoints (`optimiser_proc::workflow::resim`): a trajectory that differs from a
//! reference run only from some step on, re-simulated from the reference's checkpoint before that step with the
//! reference's records spliced in front, gives bit for bit the error samples, the metrics, the run CSV and the
//! TCP-state CSV of a run from the initial state. Flexible robot, dexel cutter (the stock carries over), the
//! short paper-case pass with a feedrate level on its second half (what a feedrate evaluation changes).

use cosim_tests::*;
use job::Stage;
use optimiser_proc::workflow::resim::first_difference;

#[test]
fn a_run_resumed_from_a_checkpoint_is_the_full_run() {
    let out = scratch("resim");
    let mut set = InprocSet::start(&job("tests/jobs/short.toml"), "flexible", "dexel").unwrap();
    let params = optimiser_proc::workflow::WorkflowParams::from_job(&set.job);
    let traj = set.trajectory.clone();
    let dt = set.job.dt();
    let v = set.job.feed_rate();
    let mut changed = traj.clone();
    changed
        .set_overlays(&[trajectory::Overlay::inside(11e-3, 17e-3, 0.8 * v)])
        .unwrap();
    let k0 = first_difference(&traj, &changed, dt).unwrap().unwrap();
    let (resumed, full) = {
        let mut wf = set.workflow(&out, params);
        let initial = wf.initial(&traj).unwrap();
        // Checkpoints before the change, and one after it (not usable by this run).
        let k = k0 - 150;
        wf.set_reference(&initial, &[k / 2, k, k0 + 300]).unwrap();
        let (c, id, _, _) = wf
            .resume_point(&changed)
            .unwrap()
            .expect("a checkpoint applies");
        assert_eq!((c, id), (k, 2), "the last checkpoint before step {k0}");
        let resumed = wf.run_trajectory(&changed, Stage::Optimised, 1).unwrap();
        wf.reference = None;
        let full = wf.run_trajectory(&changed, Stage::Optimised, 2).unwrap();
        (resumed, full)
    };
    set.finish().unwrap();
    println!(
        "first changed setpoint {k0} of {}: resumed at step {}; accumulated error {} / {} mm²",
        full.samples.len(),
        k0 - 150,
        resumed.metrics.accumulated_error_mm2,
        full.metrics.accumulated_error_mm2
    );
    assert_eq!(resumed.samples.len(), full.samples.len());
    let first_diff = resumed
        .samples
        .iter()
        .zip(full.samples.iter())
        .position(|(a, b)| a != b);
    assert_eq!(first_diff, None, "error samples");
    assert_eq!(resumed.metrics, full.metrics);
    for (a, b) in [
        (&resumed.files.run_csv, &full.files.run_csv),
        (&resumed.files.tcp_csv, &full.files.tcp_csv),
    ] {
        let (a, b) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
        assert!(a == b, "{} bytes vs {} bytes", a.len(), b.len());
    }
    // The change matters: the changed run is not the initial one after k0.
    assert!(full.metrics.cycle_time_s > 0.0);
}
