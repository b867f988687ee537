//! The cutter's own check of a job, before the first step: what the cutting model needs of the job's geometry.
//! The cutter builds the job's nominal trajectory (`Job::trajectory`, the one the optimiser plans on) and
//! refuses, with an error located at the job key and line (exit code 2), a job
//! - whose tool never meets the stock (at `path.program`, else `path.start_mm`);
//! - whose cut is deeper than the flute length (`tool.flute_length_mm`: the stock reaches the shank);
//! - whose cut is deeper than the band the cutter slices (`cutting.sliced_height_mm`, or its default
//!   [`crate::setup::default_sliced_height`]): the material above the band would make no force.
//!
//! Otherwise it returns the nominal engagement ([`crate::engagement`]) that the cutter reports in the
//! handshake, from which the optimiser takes its common station range [s_in, s_out]. Reads the job; knows
//! nothing of IPC.

use job::{Job, JobError, JobSource};
use trajectory::Trajectory;

use crate::engagement::{find, Engagement};
use crate::setup::sliced_height;

/// What the check of a job found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JobCheck {
    /// Where the nominal tool meets the initial stock.
    pub engagement: Engagement,
    /// Number of path abscissae s the engagement was sampled at (bisection refinements of the ends not counted).
    pub checked_samples: u64,
}

/// Check `job` (read from `src`) before any simulation (see the module doc).
pub fn check_job(job: &Job, src: &JobSource) -> Result<JobCheck, JobError> {
    let traj = job.trajectory(src)?;
    check_stock(job, src, &traj)
}

/// The engagement of `job` along `traj` as a job check: the errors of the module doc ([`JobError::Invalid`]).
fn check_stock(job: &Job, src: &JobSource, traj: &Trajectory) -> Result<JobCheck, JobError> {
    let mm = |v: f64| v * 1e3;
    let Some(found) = find(job, traj) else {
        let key = job.path_key(true);
        let (lo, hi) = traj.path.bounding_box();
        return Err(JobError::invalid(
            src,
            key,
            "(the tool never meets the stock)",
            format!(
                "a path on which the D{} tool meets the stock box {:?}–{:?} mm (the path spans \
                 [{:.3}, {:.3}, {:.3}]–[{:.3}, {:.3}, {:.3}] mm)",
                job.tool.diameter_mm,
                job.stock.min_mm,
                job.stock.max_mm,
                mm(lo.x),
                mm(lo.y),
                mm(lo.z),
                mm(hi.x),
                mm(hi.y),
                mm(hi.z)
            ),
        ));
    };
    let e = found.engagement;
    let depth = e.max_depth_m;
    let flute = job.tool.flute_length_mm * 1e-3;
    let tol = 1e-9;
    if depth > flute + tol {
        return Err(JobError::invalid(
            src,
            "tool.flute_length_mm",
            job.tool.flute_length_mm,
            format!(
                "a flute length ≥ the engaged depth {:.4} mm (the stock reaches {:.4} mm up the tool at s = {:.2} mm)",
                mm(depth),
                mm(depth),
                mm(found.s_deepest)
            ),
        ));
    }
    let band = sliced_height(job);
    if depth > band + tol {
        let value = match job.cutting.sliced_height_mm {
            Some(h) => format!("{h}"),
            None => format!("(default {:.4})", mm(band)),
        };
        return Err(JobError::invalid(
            src,
            "cutting.sliced_height_mm",
            value,
            format!(
                "a sliced height ≥ the engaged depth {:.4} mm (at s = {:.2} mm): cutting.sliced_height_mm = {:.4} mm \
                 would leave the cut outside the band where the cutter computes forces",
                mm(depth),
                mm(found.s_deepest),
                mm(band)
            ),
        ));
    }
    Ok(JobCheck {
        engagement: e,
        checked_samples: found.samples,
    })
}
