//! The optimiser's job workflow: plan the setpoints, check reachability, run the co-simulation, write the
//! per-run CSV and `summary.json`, and report. Later stages (path compensation, feedrate optimisation) build on
//! [`crate::cosim::Cosim::run`] with the same outputs.

use std::path::{Path, PathBuf};

use ipc_types::job::{Job, JobError, JobSource};
use ipc_types::{CosimError, Transport};
use serde::Serialize;

use crate::cosim::Cosim;
use crate::plan::Plan;
use crate::record::{records, run_csv, summarise, write_file, RunSummary};

/// Failure of the optimiser.
#[derive(Debug, thiserror::Error)]
pub enum WorkflowError {
    /// The job is invalid (exit code 2).
    #[error(transparent)]
    Job(#[from] JobError),
    /// The co-simulation failed.
    #[error(transparent)]
    Cosim(#[from] CosimError),
    /// An output could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl WorkflowError {
    /// Exit code of the binary for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            WorkflowError::Job(_) => ipc_types::exit_code::BAD_INPUT,
            WorkflowError::Cosim(c) => c.exit_code(),
            WorkflowError::Io { .. } => ipc_types::exit_code::RUN_FAILED,
        }
    }
}

/// Plan and validate a job before connecting to anything.
pub fn prepare(job: &Job, src: &JobSource) -> Result<Plan, JobError> {
    crate::stages::prepare_trajectory(job, src).map(|(_, plan)| plan)
}

/// `summary.json` of a single-run job.
#[derive(Debug, Clone, Serialize)]
pub struct JobSummary {
    /// Job file.
    pub job: String,
    /// Time step (s).
    pub dt_s: f64,
    /// Nominal feed (mm/s).
    pub feed_mm_s: f64,
    /// Metrics of the run.
    pub run: RunSummary,
    /// Wall time of the co-simulation run (s); machine-dependent, not a result.
    pub wall_s: f64,
    /// Wall time per step (µs).
    pub us_per_step: f64,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> WorkflowError + '_ {
    move |source| WorkflowError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Run the plan once and write `<out>/run_initial.csv` and `<out>/summary.json`.
pub fn run_single<T: Transport>(
    cosim: &mut Cosim<T>,
    job_file: &str,
    job: &Job,
    plan: &Plan,
    out: &Path,
    progress: impl FnMut(u64),
) -> Result<JobSummary, WorkflowError> {
    let t0 = std::time::Instant::now();
    let trace = cosim.run(&plan.setpoints, plan.dt, progress)?;
    let wall_s = t0.elapsed().as_secs_f64();
    let recs = records(plan, &trace);
    let csv_path = out.join("run_initial.csv");
    write_file(&csv_path, &run_csv(&recs)).map_err(io(&csv_path))?;
    let summary = JobSummary {
        job: job_file.to_string(),
        dt_s: plan.dt,
        feed_mm_s: job.feed_rate() * 1e3,
        run: summarise(&recs),
        wall_s,
        us_per_step: wall_s * 1e6 / plan.setpoints.len().max(1) as f64,
    };
    let json_path = out.join("summary.json");
    let text = serde_json::to_string_pretty(&summary).unwrap_or_default();
    write_file(&json_path, &text).map_err(io(&json_path))?;
    Ok(summary)
}

/// Human-readable summary table.
pub fn summary_table(s: &JobSummary) -> String {
    let r = &s.run;
    let fmt_t = |t: Option<f64>| {
        t.map(|v| format!("{v:.4} s"))
            .unwrap_or_else(|| "never".into())
    };
    format!(
        "job                 {}\nsteps               {} (dt = {} s, feed {:.2} mm/s)\ncutting interval    {} .. {}\ncord error (Eq. 6)  {:.2} µm\nRMS error (in cut)  {:.2} µm\nmax error (run)     {:.2} µm\nmax |F|             {:.1} N\nremoved volume      {:.1} mm³\nwall time           {:.3} s ({:.2} µs/step)\n",
        s.job, r.steps, s.dt_s, s.feed_mm_s, fmt_t(r.t_cut_start_s), fmt_t(r.t_cut_end_s), r.cord_error_um,
        r.rms_error_um, r.max_error_um, r.max_force_n, r.removed_volume_mm3, s.wall_s, s.us_per_step
    )
}
