//! A line-search trial stopped once it can no longer beat its bound (`optimiser_proc::workflow::runs`): on the
//! short paper-case pass (flexible robot, dexel cutter), a trial of the initial trajectory against half its
//! accumulated error stops before the end (its last piece ending within two steps of the stop grid after the
//! stop), its samples are bit for bit the first steps of the whole run, and the
//! error it reports (the stations passed) lies between the bound and the whole run's accumulated error; against
//! twice that error it runs to its end, in pieces, and gives the whole run's samples and metrics exactly. With
//! `--full-runs` (`checkpoints = false`) it runs to its end and is rejected with its samples up to the same
//! stop.
//!
//! A resumable trial (`Workflow::trial_resumable`, the ILC's line search) stops the same way with the peers'
//! state saved; completed, it is the whole run bit for bit (ILC signals, run CSV and TCP CSV, which hold every
//! step); with `--full-runs` it runs whole and is logged exactly as the stopped one.

use cosim_tests::*;
use job::Stage;
use optimiser_proc::workflow::runs::Trial;

#[test]
fn a_stopped_trial_is_a_prefix_of_the_whole_run_and_bounds_its_error() {
    let out = scratch("early-stop");
    let mut set = InprocSet::start(&job("tests/jobs/short.toml"), "flexible", "dexel").unwrap();
    let params = optimiser_proc::workflow::WorkflowParams::from_job(&set.job);
    let traj = set.trajectory.clone();
    let (initial, stopped, done, full_runs) = {
        let mut wf = set.workflow(&out, params);
        let initial = wf.initial(&traj).unwrap();
        let a = initial.metrics.accumulated_error_mm2;
        let start = wf.reference.as_ref().map_or(0, |r| r.steps[0]);
        let stopped = wf
            .trial(&traj, Stage::Compensated, 1, Some(0.5 * a), false)
            .unwrap();
        let done = wf
            .trial(&traj, Stage::Compensated, 2, Some(2.0 * a), false)
            .unwrap();
        wf.params.checkpoints = false;
        let full_runs = wf
            .trial(&traj, Stage::Compensated, 3, Some(0.5 * a), false)
            .unwrap();
        let logs = wf.summary.runs.clone();
        (
            initial,
            (stopped, logs[1].clone(), start),
            done,
            (full_runs, logs[3].clone()),
        )
    };
    set.finish().unwrap();
    let a = initial.metrics.accumulated_error_mm2;
    let n = initial.samples.len();

    let (Trial::Stopped { samples, .. }, log, start) = stopped else {
        panic!("the trial against half the error ran to its end");
    };
    println!(
        "stopped at step {} of {n} (s = {:?} mm): ≥ {} mm² of {a} mm²; ran steps {start}..{}",
        samples.len(),
        log.stopped_at_mm,
        log.accumulated_error_mm2,
        start + log.steps_run
    );
    assert!(samples.len() < n, "stopped before the end");
    // Its pieces end where the stop is expected (`StopScan::predict`): the run ends within two steps of the
    // stop grid after its stop, where its fixed pieces alone (a twelfth of the run) would end later.
    let grid = (n / 100).max(500);
    let end = start + log.steps_run;
    assert!(
        end >= samples.len() && end <= samples.len() + 2 * grid,
        "ended at step {end}, the stop at {} (grid {grid})",
        samples.len()
    );
    assert!(
        samples[..] == initial.samples[..samples.len()],
        "a prefix of the whole run, bit for bit"
    );
    assert!(
        log.accumulated_error_mm2 >= 0.5 * a,
        "the stop bound was reached"
    );
    assert!(
        log.accumulated_error_mm2 <= a,
        "a lower bound of the whole run's error"
    );
    assert_eq!(log.stopped_at_mm, Some(samples.last().unwrap().s * 1e3));

    let Trial::Done(done) = done else {
        panic!("the trial against twice the error was stopped");
    };
    assert!(
        done.samples == initial.samples,
        "pieces give the whole run bit for bit"
    );
    assert_eq!(done.metrics, initial.metrics);

    // With --full-runs the trial runs to its end (logged with the whole run's metrics) and is rejected with its
    // samples up to the same stop: the ILC identifies the same model in both modes.
    let (Trial::Stopped { samples: full, .. }, full_log) = full_runs else {
        panic!("--full-runs accepted a trial no better than its bound");
    };
    assert!(full == samples, "the same stop with --full-runs");
    assert_eq!(full_log.stopped_at_mm, None);
    assert_eq!(full_log.accumulated_error_mm2, a);
}

#[test]
fn a_resumable_trial_completes_to_the_whole_run_bit_for_bit() {
    let out = scratch("early-stop-resume");
    let mut set = InprocSet::start(&job("tests/jobs/short.toml"), "flexible", "dexel").unwrap();
    let params = optimiser_proc::workflow::WorkflowParams::from_job(&set.job);
    let traj = set.trajectory.clone();
    let set_dt = set.job.dt();
    let (initial, whole_csv, stopped, completed, full_runs) = {
        let mut wf = set.workflow(&out, params);
        let initial = wf.initial(&traj).unwrap();
        let whole_csv = std::fs::read(&initial.files.run_csv).unwrap();
        let whole_tcp = std::fs::read(&initial.files.tcp_csv).unwrap();
        let a = initial.metrics.accumulated_error_mm2;
        let stride = optimiser_proc::ilc::stride(set_dt);
        let Trial::Suspended(p) = wf
            .trial_resumable(&traj, Stage::Compensated, 1, 0.5 * a, 7, stride)
            .unwrap()
        else {
            panic!("the trial against half the error was not stopped");
        };
        let at = p.steps_run();
        // Another run between the stop and the completion (the next trial of a line search).
        wf.trial(&traj, Stage::Compensated, 2, None, false).unwrap();
        let (signals, files) = wf.complete(*p).unwrap();
        let csv = std::fs::read(&files.run_csv).unwrap();
        let tcp = std::fs::read(&files.tcp_csv).unwrap();
        wf.params.checkpoints = false;
        let full = wf
            .trial_resumable(&traj, Stage::Compensated, 3, 0.5 * a, 7, stride)
            .unwrap();
        let logs = wf.summary.runs.clone();
        let whole = optimiser_proc::ilc::Signals::from_samples(&traj, &initial.samples, stride);
        (
            initial,
            (whole_csv, whole_tcp),
            (at, logs[1].clone()),
            (signals == whole, csv, tcp),
            (full, logs[3].clone()),
        )
    };
    set.finish().unwrap();
    let n = initial.samples.len();
    let (at, log) = stopped;
    println!("stopped after {at} of {n} steps, completed; log {log:?}");
    assert!(at < n, "stopped before the end");
    assert!(log.stopped_at_mm.is_some());
    let (same_signals, csv, tcp) = completed;
    assert!(
        same_signals,
        "completed: the whole run's ILC signals, bit for bit"
    );
    assert!(
        csv == whole_csv.0,
        "completed: the whole run's run CSV, byte for byte"
    );
    assert!(
        tcp == whole_csv.1,
        "completed: the whole run's TCP CSV, byte for byte"
    );
    let (full, full_log) = full_runs;
    let Trial::Rejected { samples: full, .. } = full else {
        panic!("--full-runs: the whole run, judged rejected");
    };
    assert!(
        full[..] == initial.samples[..],
        "--full-runs: the whole run"
    );
    assert_eq!(
        full_log.stopped_at_mm, log.stopped_at_mm,
        "--full-runs: logged at the same stop"
    );
    assert_eq!(full_log.accumulated_error_mm2, log.accumulated_error_mm2);
    assert_eq!(full_log.cord_error_um, log.cord_error_um);
}
