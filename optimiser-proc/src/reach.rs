//! Reachability of a plan, checked before any simulation: every sampled setpoint must have an inverse-
//! kinematics solution within the joint limits, following the configuration continuously from the job's
//! reference configuration (the same rule robot-proc applies).

use ipc_types::job::{Job, JobError, JobSource};
use robot_proc::node::{kinematics_from_job, reference_configuration};

use crate::plan::Plan;

/// Check every `stride`-th setpoint (and the last); the error names the job key of the path and the pose.
pub fn check_reachable(
    job: &Job,
    src: &JobSource,
    plan: &Plan,
    stride: usize,
) -> Result<(), JobError> {
    let kin = kinematics_from_job(job);
    let mut q = reference_configuration(job);
    let n = plan.setpoints.len();
    let mut idx: Vec<usize> = (0..n).step_by(stride.max(1)).collect();
    if n > 0 && idx.last() != Some(&(n - 1)) {
        idx.push(n - 1);
    }
    for i in idx {
        let sp = &plan.setpoints[i];
        let pose = robot_proc::node::isometry(&sp.position, &sp.orientation);
        match kin.ik_nearest(&pose, &q) {
            Ok(sol) => q = sol,
            Err(e) => {
                let key = if job.path.program.is_some() {
                    "path.program"
                } else if i == 0 {
                    "path.start_mm"
                } else {
                    "path.end_mm"
                };
                return Err(JobError::invalid(
                    src,
                    key,
                    format!("(path point at s = {:.1} mm, step {i})", sp.s * 1e3),
                    format!("a pose the robot reaches from robot.reference_configuration_deg; {e}"),
                ));
            }
        }
    }
    Ok(())
}
