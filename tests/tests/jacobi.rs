//! The robot's optional Jacobi coupling (`robot-proc run --coupling jacobi`): step n → n+1 under the milling
//! force of step n − 1, so robot and cutter compute at once. On the short paper-case pass (flexible robot,
//! dexel cutter) it gives the strong explicit scheme's cord and accumulated errors within 2 % — one more step
//! (0.1 ms, 1/27 of a tooth period) of delay on the force — but not bit for bit (the option does change the
//! scheme); and a run continued from a checkpoint reproduces the unbroken Jacobi run bit for bit (the lagged
//! force is part of the robot's checkpoint).

use cosim_tests::*;
use job::Stage;
use robot_proc::node::Coupling;

fn initial_and_again(
    coupling: Coupling,
) -> (
    optimiser_proc::workflow::Simulated,
    optimiser_proc::workflow::Simulated,
) {
    let out = scratch("jacobi");
    let mut set =
        InprocSet::start_with(&job("tests/jobs/short.toml"), "flexible", "dexel", coupling)
            .unwrap();
    let params = optimiser_proc::workflow::WorkflowParams::from_job(&set.job);
    let traj = set.trajectory.clone();
    let r = {
        let mut wf = set.workflow(&out, params);
        let initial = wf.initial(&traj).unwrap();
        // The same trajectory again: resumed from a checkpoint in the middle of the cut.
        wf.set_reference(&initial, &[3000]).unwrap();
        let again = wf.run_trajectory(&traj, Stage::Compensated, 1).unwrap();
        (initial, again)
    };
    set.finish().unwrap();
    r
}

#[test]
fn jacobi_coupling_is_close_to_the_strong_scheme_and_resumes_exactly() {
    let (strong, _) = initial_and_again(Coupling::Strong);
    let (jacobi, again) = initial_and_again(Coupling::Jacobi);
    let (s, j) = (&strong.metrics, &jacobi.metrics);
    println!(
        "strong: cord {} µm, accumulated {} mm²; jacobi: cord {} µm, accumulated {} mm²",
        s.cord_error_um, s.accumulated_error_mm2, j.cord_error_um, j.accumulated_error_mm2
    );
    assert!(
        strong.samples != jacobi.samples,
        "the coupling changes the scheme"
    );
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(j.cord_error_um, s.cord_error_um) < 0.02);
    assert!(rel(j.accumulated_error_mm2, s.accumulated_error_mm2) < 0.02);
    assert!(
        again.samples == jacobi.samples,
        "resumed from a checkpoint, bit for bit"
    );
}
