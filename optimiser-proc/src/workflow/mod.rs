//! The offline correction workflow of the paper's Fig. 1 over one process set. Here: the [`Workflow`] (the
//! connection, the results folder, what was produced so far), its settings ([`WorkflowParams`]), its failures
//! ([`StageError`]) and the plumbing every stage shares — one co-simulation with its metrics, the record of a
//! finished stage (its CSV, `summary.json`, the figures). The stages follow, one file each, in the order of
//! Fig. 1, each stage one or more co-simulations over the same process set:
//!
//! 1. `initial` ([`Workflow::initial`]) — the CAM trajectory as is;
//! 2. `compensated` ([`Workflow::compensated`]) — iterative mirroring of the path nodes
//!    ([`crate::compensation`]) until the accumulated error (Eq. 7) stops improving;
//! 3. `optimised` ([`Workflow::optimised`], module [`optimised`]) — feedrate optimisation in troubled areas
//!    (§2.2, Fig. 2); with several moving-average windows, the window-size study of §3
//!    ([`Workflow::window_study`]) runs it once per window and keeps the best;
//!
//! then the corrected program of the last stage ([`Workflow::export`]: `corrected.nc`,
//! `corrected_setpoints.csv`). What `summary.json` holds, and the terminal tables, are in [`summary`].
//!
//! After every stage the results folder is brought up to date — one CSV per stage run, `summary.json` with
//! `stages.<name>` metrics and gains and the Table 2 gains, the figures of the stages so far (drawn on a thread
//! of their own while the next stage runs, [`figures`]) — so a later failure keeps what earlier stages wrote. Every run is evaluated on the same stations: the job's nominal
//! engagement range, reported by cutter-proc in the handshake ([`crate::metrics`], "Common station range").
//!
//! # Shorter runs
//! A co-simulation ([`runs`]) starts at the reference's last checkpoint before its first changed setpoint
//! ([`resim`]: the initial run saves one before the first node a compensation may move, the feedrate stage one
//! before each troubled area), and a line-search trial stops as soon as the stations it has passed hold the
//! error it must beat. `--full-runs` runs every co-simulation from the initial state to its end.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use ipc_types::{CosimError, Transport};
use job::{Job, JobError, JobSource, Stage};
use trajectory::Trajectory;

use crate::compensation::CompensationParams;
use crate::cosim::Cosim;
use crate::metrics::{ErrorSample, Gains, MetricsError, MetricsParams, StageMetrics};
use crate::plan::{plan_from, Plan};
use crate::record::{read_run_csv, write_file, RunFiles, StepRecord};
use crate::sections::{section_metrics, CutSection};

use summary::{RunLog, StageStatus, Summary};

mod compensated;
mod export;
mod figures;
mod initial;
pub mod manifest;
pub mod optimised;
pub mod resim;
pub mod runs;
pub mod sets;
pub mod summary;
mod window_study;

/// Failure of the workflow.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    /// The job is invalid (exit code 2).
    #[error(transparent)]
    Job(#[from] JobError),
    /// The co-simulation failed.
    #[error(transparent)]
    Cosim(#[from] CosimError),
    /// The trajectory could not be built or edited.
    #[error("trajectory: {0}")]
    Trajectory(#[from] trajectory::TrajectoryError),
    /// A metric could not be computed (e.g. the tool never cut).
    #[error("metrics of stage {stage}: {source}")]
    Metrics { stage: Stage, source: MetricsError },
    /// An output could not be written.
    #[error("cannot write {path}: {message}")]
    Io { path: PathBuf, message: String },
    /// The feedrate stage could not be set up or run (troubled areas, Nelder–Mead).
    #[error("feedrate stage: {0}")]
    Feedrate(String),
    /// A helper process set failed ([`sets`]).
    #[error("process set {set}: {source}")]
    Set {
        /// Its number and prefix.
        set: String,
        source: Box<StageError>,
    },
    /// The helper process sets could not be run.
    #[error("process sets: {0}")]
    Sets(String),
}

impl StageError {
    /// Exit code of the binary for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            StageError::Job(_) => ipc_types::exit_code::BAD_INPUT,
            StageError::Cosim(c) => c.exit_code(),
            StageError::Set { source, .. } => source.exit_code(),
            _ => ipc_types::exit_code::RUN_FAILED,
        }
    }
}

/// Workflow settings (from the job's `[compensation]` section and the CLI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkflowParams {
    /// Metrics (station spacing, threshold, histogram bins).
    pub metrics: MetricsParams,
    /// Mirroring.
    pub compensation: CompensationParams,
    /// Run the compensation stage.
    pub compensate: bool,
    /// Run the feedrate stage.
    pub optimise: bool,
    /// The run CSVs keep every step where the tool cuts and every `record_every`-th step elsewhere (1: every
    /// step, the default).
    pub record_every: usize,
    /// Re-simulate from checkpoints where the peers keep them ([`resim`]; default true, `--full-runs` false).
    pub checkpoints: bool,
    /// Keep each stage's TCP states as `tcp_<stage>.csv` (default false, `--stage-parts`).
    pub stage_parts: bool,
}

impl WorkflowParams {
    /// Defaults overridden by the job's `[compensation]` section.
    pub fn from_job(job: &Job) -> Self {
        let mut metrics = MetricsParams::default();
        let mut compensation = CompensationParams::default();
        if let Some(c) = &job.compensation {
            if let Some(m) = c.method {
                compensation.method = m;
            }
            if let Some(v) = c.line_search {
                compensation.line_search = v;
            }
            if let Some(v) = c.max_iterations {
                compensation.max_iterations = v;
            }
            if let Some(v) = c.relaxation {
                compensation.relaxation = v;
            }
            if let Some(v) = c.station_spacing_mm {
                metrics.station_spacing_m = v * 1e-3;
            }
            if let Some(v) = c.threshold_um {
                metrics.threshold_m = v * 1e-6;
            }
        }
        Self {
            metrics,
            compensation,
            compensate: true,
            optimise: true,
            record_every: 1,
            checkpoints: true,
            stage_parts: false,
        }
    }
}

/// One simulated trajectory with its results. What a run keeps in memory is its error samples (48 B per step);
/// its whole records are on disk ([`Simulated::records`]), so clones are cheap and a long program fits.
#[derive(Debug, Clone)]
pub struct Simulated {
    /// The trajectory (path with node displacements, profile with overlays).
    pub trajectory: Trajectory,
    /// The error sample of every step (t, s, e, in cut): what the metrics, the compensation and the feedrate
    /// stage use.
    pub samples: Arc<Vec<ErrorSample>>,
    /// Metrics.
    pub metrics: StageMetrics,
    /// The run's CSV and TCP states on disk (removed with the last clone unless a stage kept them).
    pub files: Arc<RunFiles>,
}

/// Rows of a run CSV read back for figures and the report: every row up to this many, else every k-th.
pub const MAX_READ_ROWS: usize = 400_000;

impl Simulated {
    /// The run's records read back from its run CSV: every step the run CSV kept (every step, or with
    /// `--record-every` every cutting step and every N-th elsewhere).
    pub fn records(&self) -> Result<Vec<StepRecord>, StageError> {
        read_run_csv(&self.files.run_csv, usize::MAX).map_err(|e| StageError::Io {
            path: self.files.run_csv.clone(),
            message: e,
        })
    }

    /// The run's setpoints, planned again from its trajectory (the same values as the run's).
    pub fn plan(&self, dt: f64) -> Result<Plan, StageError> {
        Ok(plan_from(&self.trajectory, dt)?)
    }
}

/// The workflow's state: the connection, the results folder and what was produced so far.
pub struct Workflow<'a, T: Transport> {
    /// The co-simulation.
    pub cosim: &'a mut Cosim<T>,
    /// The job.
    pub job: &'a Job,
    /// Results folder.
    pub out: PathBuf,
    /// Settings.
    pub params: WorkflowParams,
    /// Summary written after each stage.
    pub summary: Summary,
    /// Common s-range (m) of the accumulated-error stations of every run: the job's nominal engagement
    /// (reported by cutter-proc, [`Cosim::engagement`]), set by [`Self::initial`]; `None` = each run's own
    /// cutting interval.
    pub station_range: Option<(f64, f64)>,
    /// The cutting sections (machining passes with material) every run is evaluated on
    /// ([`crate::sections`]), fixed by [`Self::initial`]; `None` before it.
    pub sections: Option<Vec<CutSection>>,
    /// The command-to-TCP model the ILC identified in the compensation stage ([`crate::ilc`]): the feedrate
    /// stage re-compensates its sections with it.
    pub ilc_model: Option<crate::ilc::Fir>,
    /// What the figures draw of the stages finished so far, in order ([`figures::StageFigure`]: not their
    /// samples).
    finished: Vec<Arc<figures::StageFigure>>,
    started: Instant,
    /// Names of the files this run wrote into `out` (listed in its manifest).
    written: BTreeSet<String>,
    /// Called with a line of progress text after each co-simulation.
    pub on_run: Box<dyn FnMut(&RunLog) + 'a>,
    /// Number of the next co-simulation (names its scratch files).
    next_run: u64,
    /// The run later runs start from when their setpoints begin as its do ([`resim`]).
    pub reference: Option<resim::Reference>,
    /// Helper process sets (`--jobs N`, [`sets`]): none by default.
    pub helpers: Option<sets::HelperSets>,
    /// The figures of the stages finished so far, drawn on a thread of their own ([`figures`]).
    figures: figures::Figures,
    /// The feedrate stage runs that follow the compensation (one per moving-average window): with them the
    /// compensation stage knows whether its ILC model will be used ([`Self::model_needed`]). Empty: unknown.
    pub feedrate: Vec<optimised::FeedrateParams>,
}

/// The scratch folder of the runs' files inside the results folder.
const SCRATCH: &str = ".runs";

fn io_err(path: &Path, e: impl std::fmt::Display) -> StageError {
    StageError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// The job's nominal trajectory and its setpoints. What the job means for the robot (reach) and the cutter
/// (engagement) is checked by those processes, which report in the handshake.
pub fn prepare_trajectory(job: &Job, src: &JobSource) -> Result<(Trajectory, Plan), JobError> {
    let traj = checked_trajectory(job, src)?;
    let plan = plan_from(&traj, job.dt())
        .map_err(|e| JobError::invalid(src, "path", "(sampling)", e.to_string()))?;
    Ok((traj, plan))
}

/// The job's nominal trajectory, checked to sample at the job's time step as [`prepare_trajectory`] does, but
/// not sampled (a long program's plan takes 240 B per step: the runs generate their setpoints as they go).
pub fn checked_trajectory(job: &Job, src: &JobSource) -> Result<Trajectory, JobError> {
    let traj = job.trajectory(src)?;
    // The stream checks the time step and the profile (what sampling would refuse) before yielding anything.
    let _ = crate::plan::stream(&traj, job.dt())
        .map_err(|e| JobError::invalid(src, "path", "(sampling)", e.to_string()))?;
    Ok(traj)
}

impl<'a, T: Transport> Workflow<'a, T> {
    /// A workflow writing into `out`.
    pub fn new(
        cosim: &'a mut Cosim<T>,
        job_file: &str,
        job: &'a Job,
        out: &Path,
        params: WorkflowParams,
    ) -> Self {
        let summary = Summary {
            job: job_file.to_string(),
            dt_s: job.dt(),
            feed_mm_s: job.feed_rate() * 1e3,
            threshold_um: params.metrics.threshold_m * 1e6,
            station_spacing_mm: params.metrics.station_spacing_m * 1e3,
            station_range_mm: None,
            gravity: summary::gravity_report(job, cosim.reports()[0].gravity_sag),
            air_passes: Vec::new(),
            statuses: Default::default(),
            stages: Default::default(),
            gains: Gains::default(),
            runs: Vec::new(),
            co_simulations: 0,
            wall_s: 0.0,
            other_steps: 0,
            program_steps: 0,
            feedrate: None,
            window_study: None,
        };
        // The folder holds one run's files only: remove what a previous run of this tool wrote there.
        manifest::remove_previous(out);
        let _ = std::fs::remove_dir_all(out.join(SCRATCH));
        Self {
            cosim,
            job,
            out: out.to_path_buf(),
            params,
            summary,
            station_range: None,
            sections: None,
            ilc_model: None,
            finished: Vec::new(),
            started: Instant::now(),
            written: BTreeSet::new(),
            on_run: Box::new(|_| {}),
            next_run: 1,
            reference: None,
            helpers: None,
            figures: Default::default(),
            feedrate: Vec::new(),
        }
    }

    /// Co-simulate `traj` once as a run of `stage` (from the reference's checkpoint when it applies,
    /// [`resim`]) and compute its metrics.
    pub fn run_trajectory(
        &mut self,
        traj: &Trajectory,
        stage: Stage,
        iteration: usize,
    ) -> Result<Simulated, StageError> {
        self.simulate(traj, stage, iteration)
    }

    /// Simulate a trajectory once and compute its metrics.
    fn simulate(
        &mut self,
        traj: &Trajectory,
        stage: Stage,
        iteration: usize,
    ) -> Result<Simulated, StageError> {
        let plan = runs::RunPlan {
            splice: true,
            ..Default::default()
        };
        let run = self.run_once(traj, &plan)?;
        self.evaluate(traj, run, stage, iteration)
    }

    /// The metrics of a run on the workflow's sections, logged as one co-simulation of `stage`.
    fn evaluate(
        &mut self,
        traj: &Trajectory,
        run: runs::RunOutput,
        stage: Stage,
        iteration: usize,
    ) -> Result<Simulated, StageError> {
        let cycle = (run.steps.saturating_sub(1)) as f64 * self.job.dt();
        let metrics = section_metrics(
            &run.samples,
            cycle,
            &self.params.metrics,
            self.sections.as_deref(),
        )
        .map_err(|source| StageError::Metrics { stage, source })?;
        tracing::debug!(rss_mb = ?summary::rss_mb(), peak_rss_mb = ?summary::peak_rss_mb(), "metrics done");
        let log = RunLog {
            stage,
            iteration,
            cord_error_um: metrics.cord_error_um,
            accumulated_error_mm2: metrics.accumulated_error_mm2,
            share_below_threshold: metrics.share_below_threshold,
            wall_s: run.wall_s,
            steps_run: run.steps_run,
            stopped_at_mm: None,
            joined_at_mm: run.joined.map(|s| s * 1e3),
        };
        (self.on_run)(&log);
        self.summary.runs.push(log);
        self.summary.co_simulations += 1;
        Ok(Simulated {
            trajectory: traj.clone(),
            samples: Arc::new(run.samples),
            metrics,
            files: Arc::new(run.files),
        })
    }

    /// Keep the run CSV of `files` (a run's) in the results folder as `name` (listed in the manifest).
    fn keep_run(&mut self, files: &RunFiles, name: &str) -> Result<(), StageError> {
        let to = self.out.join(name);
        RunFiles::keep_as(&files.run_csv, &to).map_err(|e| io_err(&to, e))?;
        self.written.insert(name.to_string());
        Ok(())
    }

    /// Record a finished stage: its CSV, the summary (with the gains of every stage so far) and the figures of
    /// the stages so far — all of it stays on disk if a later stage fails.
    fn finish_stage(&mut self, stage: Stage, sim: &Simulated) -> Result<(), StageError> {
        let name = stage.name();
        self.keep_run(&sim.files, &format!("run_{name}.csv"))?;
        if self.params.stage_parts {
            let to = self.out.join(format!("tcp_{name}.csv"));
            RunFiles::keep_as(&sim.files.tcp_csv, &to).map_err(|e| io_err(&to, e))?;
            self.wrote(&[&to]);
        }
        let mut metrics = sim.metrics.clone();
        metrics.vibration = crate::vibration::vibration(&sim.samples);
        if let Some(v) = metrics.vibration.filter(|v| v.growing) {
            tracing::warn!(
                "{name}: the vibration grows while cutting ({:.1} → {:.1} µm RMS, σ = {:.1} /s): possible \
                 regenerative chatter (robot-proc analyse --lobes gives the stability limit)",
                v.first_rms_um,
                v.last_rms_um,
                v.growth_per_s
            );
        }
        self.summary.stages.insert(name.to_string(), metrics);
        let st = &mut self.summary.stages;
        let (i, c, o) = (
            st.get(Stage::Initial.name()).cloned(),
            st.get(Stage::Compensated.name()).cloned(),
            st.get(Stage::Optimised.name()).cloned(),
        );
        self.summary.gains = Gains::from_stages(i.as_ref(), c.as_ref(), o.as_ref());
        if let Some(m) = st.get_mut(Stage::Compensated.name()) {
            m.gains = Some(Gains::from_stages(i.as_ref(), c.as_ref(), None));
        }
        if let Some(m) = st.get_mut(Stage::Optimised.name()) {
            m.gains = Some(self.summary.gains);
        }
        self.finished.retain(|f| f.stage() != stage);
        let fig = figures::StageFigure::new(stage, sim, self.sections.as_deref());
        self.finished.push(Arc::new(fig));
        // (Drawn on a thread of their own: the next co-simulation does not wait for them, [`figures`].)
        let files = self.figures.submit(figures::Input {
            finished: self.finished.clone(),
            out: self.out.clone(),
            threshold: self.params.metrics.threshold_m,
            dt: self.job.dt(),
        })?;
        let files: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
        self.wrote(&files);
        self.write_summary()
    }

    /// Wait until the figures of the finished stages are on disk ([`figures`]).
    pub fn finish_figures(&mut self) -> Result<(), StageError> {
        self.figures.finish()?;
        tracing::debug!(rss_mb = ?summary::rss_mb(), peak_rss_mb = ?summary::peak_rss_mb(), "figures drawn");
        Ok(())
    }

    /// Record what became of a stage (written with the summary).
    fn set_status(&mut self, stage: Stage, status: &'static str, reason: String) {
        self.summary
            .statuses
            .insert(stage.name().to_string(), StageStatus { status, reason });
    }

    /// Write `name` into the results folder and list it in the manifest.
    fn write_out(&mut self, name: &str, text: &str) -> Result<(), StageError> {
        let p = self.out.join(name);
        write_file(&p, text).map_err(|e| io_err(&p, e))?;
        self.written.insert(name.to_string());
        Ok(())
    }

    /// List files written by a helper (figures) in the manifest.
    fn wrote(&mut self, paths: &[&Path]) {
        for p in paths {
            if let Some(n) = p.file_name() {
                self.written.insert(n.to_string_lossy().into_owned());
            }
        }
    }

    /// Write `summary.json`, `timings.json` (with the wall time so far) and the manifest of the files written so far.
    pub fn write_summary(&mut self) -> Result<(), StageError> {
        self.summary.wall_s = self.started.elapsed().as_secs_f64();
        let p = self.out.join("summary.json");
        self.summary.write(&p).map_err(|e| io_err(&p, e))?;
        self.written.insert("summary.json".to_string());
        let t = self.summary.timings_json().map_err(|e| io_err(&p, e))?;
        self.write_out("timings.json", &t)?;
        let m = self.out.join(manifest::MANIFEST);
        manifest::write(&self.out, &self.written).map_err(|e| io_err(&m, e))
    }
}
