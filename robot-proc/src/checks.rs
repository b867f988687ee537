//! The robot's own check of the job, before the first step: reach and joint limits along the planned path.
//!
//! The job's nominal trajectory ([`Job::trajectory`], the one the optimiser plans on) is sampled at the job's
//! time step; every [`REACH_STRIDE`]-th sample and the last one must have an inverse-kinematics solution of the
//! job's TX200 within the joint limits, following the configuration continuously from the job's reference
//! configuration (as the models do when they run). A failure is a job error located at the job key of the path.

use job::{Job, JobError, JobSource};

use crate::setup::kinematics_from_job;

/// Every this many samples of the nominal trajectory (and the last one) are checked.
pub const REACH_STRIDE: usize = 50;

/// Check that the robot reaches the job's path; returns the number of samples checked (for the Ready report).
///
/// Errors: the trajectory cannot be built or sampled (located by [`Job::trajectory`], or at `path`), or a
/// sample is out of reach, located at `path.program` for a program job, else at `path.start_mm` for the first
/// sample and `path.end_mm` for any other, quoting the abscissa s and the step.
pub fn check_reach(job: &Job, src: &JobSource) -> Result<u64, JobError> {
    let traj = job.trajectory(src)?;
    let samples = trajectory::setpoints(&traj.path, &traj.profile, job.dt())
        .map_err(|e| JobError::invalid(src, "path", "(sampling)", e.to_string()))?;
    let kin = kinematics_from_job(job);
    let mut q = job.reference_configuration();
    let n = samples.len();
    let mut checked = 0;
    for (i, sp) in samples.enumerate() {
        if !i.is_multiple_of(REACH_STRIDE) && i + 1 != n {
            continue;
        }
        checked += 1;
        match kin.ik_nearest(&sp.pose, &q) {
            Ok(sol) => q = sol,
            Err(e) => {
                return Err(JobError::invalid(
                    src,
                    job.path_key(i == 0),
                    format!("(path point at s = {:.1} mm, step {i})", sp.s * 1e3),
                    format!("a pose the robot reaches from robot.reference_configuration_deg; {e}"),
                ));
            }
        }
    }
    Ok(checked)
}
