//! The cutter's own check of a job, before the first step: what the cutting model needs of the job's geometry.
//! The cutter builds the job's nominal trajectory (`Job::trajectory`, the one the optimiser plans on) and
//! refuses, with an error located at the job key and line (exit code 2), a job
//! - whose tool never meets the stock (at `path.program`, else `path.start_mm`);
//! - whose cut is deeper than the flute length (`tool.flute_length_mm`: the stock reaches the shank);
//! - whose program runs a feed move with the spindle stopped or counter-clockwise (M4), at its program line;
//! - whose cut is deeper than the band the cutter slices (`cutting.sliced_height_mm`, or its default
//!   [`crate::setup::default_sliced_height`]): the material above the band would make no force.
//!
//! Otherwise it returns the nominal engagement ([`crate::engagement`]) that the cutter reports in the
//! handshake, from which the optimiser takes its common station range [s_in, s_out]. Reads the job; knows
//! nothing of IPC.

use job::{Job, JobError, JobSource};
use trajectory::Trajectory;

use crate::engagement::{find, Engagement};
use crate::error::{CutterError, MeshError};
use crate::setup::{job_stock, sliced_height};
use crate::stock::StockBox;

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
    check_spindle(job, &traj)?;
    let stock = job_stock(job).map_err(|e| stock_error(src, job, e))?;
    check_stock(job, src, &traj, &stock.bounds)
}

/// A stock that cannot be read as a job error: a located STL syntax error at the STL's line, any other mesh
/// fault (open edge, inside out, truncated file…) at `stock.stl`.
fn stock_error(src: &JobSource, job: &Job, e: CutterError) -> JobError {
    match e {
        CutterError::Mesh(m) => match *m {
            MeshError::Ascii {
                name,
                line,
                token,
                expected,
            } => JobError::Parse {
                file: name,
                line,
                message: format!("expected {expected}, found `{token}`"),
            },
            other => JobError::invalid(
                src,
                "stock.stl",
                format!("{:?}", job.stock.stl.as_deref().unwrap_or("")),
                format!("a closed, consistently oriented triangle mesh: {other}"),
            ),
        },
        other => JobError::invalid(src, "stock", "(stock)", other.to_string()),
    }
}

/// The spindle of every feed move the cutter simulates: clockwise (M3), or unprogrammed (the job's speed). A
/// feed move with the spindle stopped (before M3, after M5) or counter-clockwise (M4: the tools are
/// right-hand cutters, simulated turning clockwise only) is refused at its program line.
fn check_spindle(job: &Job, traj: &Trajectory) -> Result<(), JobError> {
    use trajectory::Spindle;
    let Some(program) = &job.program else {
        return Ok(());
    };
    let spans = traj.path.block_spans();
    if spans.iter().all(|b| b.spindle == Spindle::Off) {
        return Ok(());
    }
    for b in spans.iter().filter(|b| !b.rapid) {
        let why = match b.spindle {
            Spindle::Cw => continue,
            Spindle::Off => "with the spindle stopped (before M3 or after M5): the tool would crash into the stock",
            Spindle::Ccw => {
                "with the spindle counter-clockwise (M4): the simulated tools are right-hand cutters turning \
                 clockwise (M3)"
            }
        };
        return Err(JobError::Parse {
            file: program.file.clone(),
            line: b.line,
            message: format!("feed move {why}"),
        });
    }
    Ok(())
}

/// The engagement of `job` along `traj` as a job check: the errors of the module doc ([`JobError::Invalid`]).
fn check_stock(
    job: &Job,
    src: &JobSource,
    traj: &Trajectory,
    stock: &StockBox,
) -> Result<JobCheck, JobError> {
    let mm = |v: f64| v * 1e3;
    let Some(found) = find(job, stock, traj) else {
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
                stock.min.map(mm),
                stock.max.map(mm),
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
    let band = sliced_height(job, stock);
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
