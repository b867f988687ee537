//! The offline correction workflow of the paper's Fig. 1, stage by stage, each stage one or more
//! co-simulations over the same process set:
//!
//! 1. `initial` — the CAM trajectory as is;
//! 2. `compensated` — iterative mirroring of the path nodes ([`crate::compensation`]) until the accumulated
//!    error (Eq. 7) stops improving;
//! 3. `optimised` — feedrate optimisation in troubled areas (see `Workflow::optimised`).
//!
//! Re-simulation from checkpoints (a design, not implemented): every objective evaluation of the feedrate stage
//! changes the trajectory only inside the troubled sections and after them, so a run could start from the state
//! just before the first section instead of from the beginning. What exists: runs are independent `RunStart`
//! commands; the cutter honours their `reset` flag (1 = fresh stock; the robot always restarts at the first
//! setpoint's equilibrium); each run numbers its steps from 0 with times n·dt; both models keep their whole
//! state in a `Data`-style struct (robot: joint and flexible DOF state of the generalised-α integrator; cutter:
//! the tri-dexel grids), so a copy is a state snapshot. What a checkpoint needs on top: a `Snapshot{step}` /
//! `Restore{id}` pair of control messages that make robot-proc and cutter-proc copy and restore that state, a
//! `RunStart` field giving the first step index (so that steps and times continue those of the checkpoint), the
//! robot honouring `reset = 0`, and `Workflow::simulate` starting the setpoint stream at the checkpoint's step
//! and splicing the records before it from the reference run.
//!
//! After every stage the results folder is brought up to date — one CSV per stage run, `summary.json` with
//! `stages.<name>` metrics and gains and the Table 2 gains, the figures of the stages so far — so a later
//! failure keeps what earlier stages wrote. Every run is evaluated on the same stations: the job's nominal
//! engagement range ([`crate::metrics`], "Common station range").

use std::path::{Path, PathBuf};
use std::time::Instant;

use ipc_types::job::{Job, JobError, JobSource};
use ipc_types::{CosimError, Transport};
use serde::Serialize;
use trajectory::Trajectory;

use crate::compensation::{mirror, CompensationParams};
use crate::cosim::Cosim;
use crate::metrics::{
    stage_metrics_in, ErrorSample, Gains, MetricsError, MetricsParams, StageMetrics,
};
use crate::plan::{job_trajectory, plan_from, Plan};
use crate::reach::check_reachable;
use crate::record::{records, run_csv, write_file, StepRecord};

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
    Metrics { stage: String, source: MetricsError },
    /// An output could not be written.
    #[error("cannot write {path}: {message}")]
    Io { path: PathBuf, message: String },
    /// The feedrate stage could not be set up or run (troubled areas, Nelder–Mead).
    #[error("feedrate stage: {0}")]
    Feedrate(String),
}

impl StageError {
    /// Exit code of the binary for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            StageError::Job(_) => ipc_types::exit_code::BAD_INPUT,
            StageError::Cosim(c) => c.exit_code(),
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
}

impl WorkflowParams {
    /// Defaults overridden by the job's `[compensation]` section.
    pub fn from_job(job: &Job) -> Self {
        let mut metrics = MetricsParams::default();
        let mut compensation = CompensationParams::default();
        if let Some(c) = &job.compensation {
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
        }
    }
}

/// One simulated trajectory with its results.
#[derive(Debug, Clone)]
pub struct Simulated {
    /// The trajectory (path with node displacements, profile with overlays).
    pub trajectory: Trajectory,
    /// Its setpoints.
    pub plan: Plan,
    /// Per-step records.
    pub records: Vec<StepRecord>,
    /// Metrics.
    pub metrics: StageMetrics,
}

/// Record of one co-simulation of the workflow.
#[derive(Debug, Clone, Serialize)]
pub struct RunLog {
    /// Stage it belongs to.
    pub stage: String,
    /// Index within the stage.
    pub iteration: usize,
    /// Cord error (µm).
    pub cord_error_um: f64,
    /// Accumulated error (mm²).
    pub accumulated_error_mm2: f64,
    /// Share of stations below the threshold.
    pub share_below_threshold: f64,
    /// Wall time of the co-simulation (s).
    pub wall_s: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Job file.
    pub job: String,
    /// Time step (s).
    pub dt_s: f64,
    /// Nominal feed (mm/s).
    pub feed_mm_s: f64,
    /// Error threshold (µm).
    pub threshold_um: f64,
    /// Station spacing of the accumulated error (mm).
    pub station_spacing_mm: f64,
    /// Common s-range of the accumulated-error stations, [s_in, s_out] (mm): the nominal engagement of the job.
    pub station_range_mm: Option<[f64; 2]>,
    /// Metrics per stage: `initial`, `compensated`, `optimised`.
    pub stages: std::collections::BTreeMap<String, StageMetrics>,
    /// Table 2 gains (fractions), once the stages exist.
    pub gains: Gains,
    /// Every co-simulation run.
    pub runs: Vec<RunLog>,
    /// Number of co-simulations.
    pub co_simulations: usize,
    /// Wall time so far (s).
    pub wall_s: f64,
    /// Feedrate stage details, once it ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub feedrate: Option<serde_json::Value>,
    /// Window-size study, when more than one window was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window_study: Option<Vec<WindowStudyRow>>,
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
    /// (`crate::engagement`), set by [`Self::initial`]; `None` = each run's own cutting interval.
    pub station_range: Option<(f64, f64)>,
    /// The stages finished so far, in order (for the figures drawn after each stage).
    finished: Vec<(String, Simulated)>,
    started: Instant,
    /// Called with a line of progress text after each co-simulation.
    pub on_run: Box<dyn FnMut(&RunLog) + 'a>,
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> StageError {
    StageError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Error samples of a run's records (error reference: the nominal path at the commanded s).
pub fn error_samples(recs: &[StepRecord]) -> Vec<ErrorSample> {
    recs.iter()
        .map(|r| ErrorSample {
            t: r.t,
            s: r.s,
            error: r.error(),
            in_cut: r.in_cut,
        })
        .collect()
}

/// Plan the job's nominal trajectory and check it before anything runs.
pub fn prepare_trajectory(job: &Job, src: &JobSource) -> Result<(Trajectory, Plan), JobError> {
    let traj = job_trajectory(job).map_err(|e| crate::plan::trajectory_job_error(job, src, e))?;
    let plan = plan_from(&traj, job.dt())
        .map_err(|e| JobError::invalid(src, "path", "(sampling)", e.to_string()))?;
    check_reachable(job, src, &plan, 50)?;
    crate::engagement::check_stock(job, src, &traj)?;
    Ok((traj, plan))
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
            stages: Default::default(),
            gains: Gains::default(),
            runs: Vec::new(),
            co_simulations: 0,
            wall_s: 0.0,
            feedrate: None,
            window_study: None,
        };
        Self {
            cosim,
            job,
            out: out.to_path_buf(),
            params,
            summary,
            station_range: None,
            finished: Vec::new(),
            started: Instant::now(),
            on_run: Box::new(|_| {}),
        }
    }

    /// Simulate a trajectory once and compute its metrics.
    pub fn simulate(
        &mut self,
        traj: &Trajectory,
        stage: &str,
        iteration: usize,
    ) -> Result<Simulated, StageError> {
        let plan = plan_from(traj, self.job.dt())?;
        let t0 = Instant::now();
        let trace = self.cosim.run(&plan.setpoints, plan.dt, |_| {})?;
        let wall_s = t0.elapsed().as_secs_f64();
        let recs = records(&plan, &trace);
        let cycle = (plan.setpoints.len().saturating_sub(1)) as f64 * plan.dt;
        let samples = error_samples(&recs);
        let metrics = stage_metrics_in(&samples, cycle, &self.params.metrics, self.station_range)
            .map_err(|source| StageError::Metrics {
            stage: stage.to_string(),
            source,
        })?;
        let log = RunLog {
            stage: stage.to_string(),
            iteration,
            cord_error_um: metrics.cord_error_um,
            accumulated_error_mm2: metrics.accumulated_error_mm2,
            share_below_threshold: metrics.share_below_threshold,
            wall_s,
        };
        (self.on_run)(&log);
        self.summary.runs.push(log);
        self.summary.co_simulations += 1;
        Ok(Simulated {
            trajectory: traj.clone(),
            plan,
            records: recs,
            metrics,
        })
    }

    /// Record a finished stage: its CSV, the summary (with the gains of every stage so far) and the figures of
    /// the stages so far — all of it stays on disk if a later stage fails.
    pub fn finish_stage(&mut self, name: &str, sim: &Simulated) -> Result<(), StageError> {
        let csv = self.out.join(format!("run_{name}.csv"));
        write_file(&csv, &run_csv(&sim.records)).map_err(|e| io_err(&csv, e))?;
        self.summary
            .stages
            .insert(name.to_string(), sim.metrics.clone());
        let st = &mut self.summary.stages;
        let (i, c, o) = (
            st.get("initial").cloned(),
            st.get("compensated").cloned(),
            st.get("optimised").cloned(),
        );
        self.summary.gains = Gains::from_stages(i.as_ref(), c.as_ref(), o.as_ref());
        if let Some(m) = st.get_mut("compensated") {
            m.gains = Some(Gains::from_stages(i.as_ref(), c.as_ref(), None));
        }
        if let Some(m) = st.get_mut("optimised") {
            m.gains = Some(self.summary.gains);
        }
        self.finished.retain(|(n, _)| n != name);
        self.finished.push((name.to_string(), sim.clone()));
        self.write_summary()?;
        let refs: Vec<(&str, &Simulated)> =
            self.finished.iter().map(|(n, s)| (n.as_str(), s)).collect();
        self.plot(&refs)
    }

    /// Write `summary.json`.
    pub fn write_summary(&mut self) -> Result<(), StageError> {
        self.summary.wall_s = self.started.elapsed().as_secs_f64();
        let p = self.out.join("summary.json");
        let text = serde_json::to_string_pretty(&self.summary).map_err(|e| io_err(&p, e))?;
        write_file(&p, &text).map_err(|e| io_err(&p, e))
    }

    /// Stage 1: the trajectory as the CAM gave it. Fixes the common station range to the nominal engagement
    /// of `traj` (the tool meeting the initial stock) for this and every later run.
    pub fn initial(&mut self, traj: &Trajectory) -> Result<Simulated, StageError> {
        self.station_range =
            crate::engagement::nominal_engagement(self.job, traj).map(|e| (e.s_in, e.s_out));
        self.summary.station_range_mm = self.station_range.map(|(a, b)| [a * 1e3, b * 1e3]);
        let sim = self.simulate(traj, "initial", 0)?;
        self.finish_stage("initial", &sim)?;
        Ok(sim)
    }

    /// Mirroring iterations from `start` (already simulated); returns the best iterate. `sections`, when given,
    /// restricts the node updates to those s-ranges.
    pub fn compensate_from(
        &mut self,
        start: Simulated,
        stage: &str,
        max_iterations: usize,
        sections: Option<&[(f64, f64)]>,
    ) -> Result<Simulated, StageError> {
        let p = self.params.compensation;
        let mut best = start;
        let mut last_recs = best.records.clone();
        let mut traj = best.trajectory.clone();
        for it in 1..=max_iterations {
            match sections {
                Some(sec) => crate::compensation::mirror_in(&mut traj, &last_recs, &p, sec)?,
                None => mirror(&mut traj, &last_recs, &p)?,
            }
            let sim = self.simulate(&traj, stage, it)?;
            let csv = self.out.join(format!("run_{stage}_{it:02}.csv"));
            write_file(&csv, &run_csv(&sim.records)).map_err(|e| io_err(&csv, e))?;
            let improved = sim.metrics.accumulated_error_mm2
                < best.metrics.accumulated_error_mm2 * (1.0 - p.min_improvement);
            let better = sim.metrics.accumulated_error_mm2 < best.metrics.accumulated_error_mm2;
            last_recs = sim.records.clone();
            if better {
                best = sim;
            }
            if !improved {
                break;
            }
        }
        Ok(best)
    }

    /// Stage 2: path compensation by mirroring.
    pub fn compensated(&mut self, initial: &Simulated) -> Result<Simulated, StageError> {
        let n = self.params.compensation.max_iterations;
        let best = self.compensate_from(initial.clone(), "compensated", n, None)?;
        self.finish_stage("compensated", &best)?;
        Ok(best)
    }

    /// Figures of the stages present: error along s and error distribution.
    pub fn plot(&self, sims: &[(&str, &Simulated)]) -> Result<(), StageError> {
        let series: Vec<(String, Vec<(f64, f64)>)> = sims
            .iter()
            .map(|(n, s)| {
                // Over the common station range (the error of the path where the tool meets the stock), else
                // the in-cut samples.
                let keep = |r: &StepRecord| match self.station_range {
                    Some((a, b)) => r.s >= a && r.s <= b,
                    None => r.in_cut,
                };
                let pts = s
                    .records
                    .iter()
                    .filter(|r| keep(r))
                    .map(|r| (r.s, r.error().norm()))
                    .collect();
                (n.to_string(), pts)
            })
            .collect();
        let refs: Vec<(&str, &[(f64, f64)])> = series
            .iter()
            .map(|(n, p)| (n.as_str(), p.as_slice()))
            .collect();
        let stem = self.out.join("error_along_s");
        crate::plots::plot_error_along_s(&stem, &refs, self.params.metrics.threshold_m)
            .map_err(|e| io_err(&stem, e))?;
        let hists: Vec<(&str, &crate::metrics::Histogram)> = sims
            .iter()
            .map(|(n, s)| (*n, &s.metrics.histogram))
            .collect();
        let stem = self.out.join("error_distribution");
        crate::plots::plot_distribution(&stem, &hists).map_err(|e| io_err(&stem, e))?;
        let feeds: Vec<(String, Vec<(f64, f64)>)> = sims
            .iter()
            .map(|(n, s)| {
                (
                    n.to_string(),
                    s.plan.setpoints.iter().map(|p| (p.s, p.feed)).collect(),
                )
            })
            .collect();
        let refs: Vec<(&str, &[(f64, f64)])> = feeds
            .iter()
            .map(|(n, p)| (n.as_str(), p.as_slice()))
            .collect();
        let stem = self.out.join("speed_profile");
        crate::plots::plot_speed_profile(&stem, &refs).map_err(|e| io_err(&stem, e))?;
        Ok(())
    }
}

/// Terminal table of the window-size study (one row per moving-average window), empty without a study.
pub fn window_study_table(s: &Summary) -> String {
    let Some(rows) = &s.window_study else {
        return String::new();
    };
    let mut t = format!(
        "{:<12} {:>9} {:>12} {:>18} {:>10} {:>10}\n",
        "window (ms)", "sections", "cord (µm)", "accumulated (mm²)", "< thr (%)", "cycle (s)"
    );
    for r in rows {
        t.push_str(&format!(
            "{:<12} {:>9} {:>12.1} {:>18.5} {:>10.1} {:>10.3}\n",
            r.window_ms,
            r.sections,
            r.cord_error_um,
            r.accumulated_error_mm2,
            r.share_below_threshold * 100.0,
            r.cycle_time_s
        ));
    }
    t
}

/// Terminal table of the stages (paper Table 2 style).
pub fn stages_table(s: &Summary) -> String {
    let mut t = String::new();
    t.push_str(&format!(
        "{:<12} {:>12} {:>16} {:>10} {:>12} {:>10}\n",
        "stage", "cord (µm)", "accumulated (mm²)", "RMS (µm)", "< thr (%)", "cycle (s)"
    ));
    for name in ["initial", "compensated", "optimised"] {
        if let Some(m) = s.stages.get(name) {
            t.push_str(&format!(
                "{:<12} {:>12.1} {:>16.5} {:>10.1} {:>12.1} {:>10.3}\n",
                name,
                m.cord_error_um,
                m.accumulated_error_mm2,
                m.rms_error_um,
                m.share_below_threshold * 100.0,
                m.cycle_time_s
            ));
        }
    }
    let g = &s.gains;
    let pct = |v: Option<f64>| {
        v.map(|x| format!("{:.2} %", x * 100.0))
            .unwrap_or_else(|| "—".into())
    };
    t.push_str(&format!(
        "gains (Table 2)  cord vs initial {}, vs compensated {}; accumulated vs initial {}, vs compensated {}\n",
        pct(g.cord_vs_initial),
        pct(g.cord_vs_compensated),
        pct(g.acc_vs_initial),
        pct(g.acc_vs_compensated)
    ));
    t.push_str(&format!(
        "co-simulations {}, wall time {:.1} s\n",
        s.co_simulations, s.wall_s
    ));
    t
}

/// Feedrate stage settings (paper §2.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedrateParams {
    /// Moving-average window of ‖e‖ in trajectory time (s). Default 0.1 (the paper's "50 to 300" studied range).
    pub window: f64,
    /// Troubled-area detection (threshold, padding, merging).
    pub troubled: crate::feedrate::TroubledAreaParams,
    /// Feed bounds as fractions of the nominal feed. Default [0.5, 1.5].
    pub bounds: [f64; 2],
    /// Mirroring iterations inside each objective evaluation (re-compensation of the sections). Default 2.
    pub recompensation_iterations: usize,
    /// Nelder–Mead settings (evaluation budget default 16).
    pub nelder_mead: crate::feedrate::NelderMeadParams,
    /// Weight w of the cycle time in the objective (–), default 0 as in the paper:
    /// f = e_acc · (1 + w · (T / T_compensated − 1)), T the cycle time of the evaluated trajectory.
    pub cycle_time_weight: f64,
}

impl Default for FeedrateParams {
    fn default() -> Self {
        let nelder_mead = crate::feedrate::NelderMeadParams {
            max_evaluations: 16,
            ..Default::default()
        };
        Self {
            window: 0.1,
            troubled: Default::default(),
            bounds: [0.5, 1.5],
            recompensation_iterations: 2,
            nelder_mead,
            cycle_time_weight: 0.0,
        }
    }
}

/// What the feedrate stage found and chose (`summary.json` → `feedrate`).
#[derive(Debug, Clone, Serialize)]
pub struct FeedrateReport {
    /// Troubled sections (s in mm, peak error in µm).
    pub sections: Vec<(f64, f64, f64)>,
    /// Chosen speed levels (mm/s), one per section.
    pub levels_mm_s: Vec<f64>,
    /// Every objective evaluation: levels (mm/s), accumulated error (mm²), cord error (µm).
    pub evaluations: Vec<(Vec<f64>, f64, f64)>,
    /// Why the optimiser stopped ("no troubled area" when none was above the threshold).
    pub stop: String,
    /// The evaluation with every level at the nominal feed — the re-compensation of the sections alone, without
    /// any speed change: (accumulated error mm², cord error µm). The gain of the speed change itself is the
    /// optimised stage against this baseline.
    pub at_nominal_feed: Option<(f64, f64)>,
}

impl<'a, T: Transport> Workflow<'a, T> {
    /// Stage 3: local LSPB levels on the troubled areas of the compensated run, chosen by bounded Nelder–Mead on
    /// the accumulated error after re-compensating the sections at each evaluation (paper Fig. 2).
    pub fn optimised(
        &mut self,
        compensated: &Simulated,
        fp: &FeedrateParams,
    ) -> Result<Simulated, StageError> {
        let recs = &compensated.records;
        let t: Vec<f64> = recs.iter().map(|r| r.t).collect();
        let s: Vec<f64> = recs.iter().map(|r| r.s).collect();
        let e: Vec<f64> = recs.iter().map(|r| r.error().norm()).collect();
        let fe = |e: crate::feedrate::FeedrateError| StageError::Feedrate(e.to_string());
        let avg = crate::feedrate::centred_moving_average(&t, &e, fp.window).map_err(fe)?;
        // Sections only where the tool meets the stock (the common station range, i.e. the nominal engagement,
        // else the compensated run's cutting range) and where the speed profile has left its start ramp and not
        // begun its stop ramp: an overlay cannot overlap those transitions.
        let (a, b) = self
            .station_range
            .or_else(|| crate::compensation::cut_range(recs))
            .unwrap_or((0.0, 0.0));
        let tr = compensated.trajectory.profile.transitions();
        let ramp_end = tr.iter().find(|t| t.v_from == 0.0).map_or(a, |t| t.s_end);
        let ramp_start = tr
            .iter()
            .rev()
            .find(|t| t.v_to == 0.0)
            .map_or(b, |t| t.s_start);
        let (a, b) = (a.max(ramp_end), b.min(ramp_start));
        let sections =
            crate::feedrate::troubled_sections(&s, &avg, [a, b], &fp.troubled).map_err(fe)?;
        let v = self.job.feed_rate();
        let mut report = FeedrateReport {
            sections: sections
                .iter()
                .map(|x| (x.s_a * 1e3, x.s_b * 1e3, x.peak_error * 1e6))
                .collect(),
            levels_mm_s: Vec::new(),
            evaluations: Vec::new(),
            stop: String::new(),
            at_nominal_feed: None,
        };
        if sections.is_empty() {
            report.stop =
                "no troubled area: the moving-averaged error stays below the threshold".into();
            self.summary.feedrate = serde_json::to_value(&report).ok();
            let sim = compensated.clone();
            self.finish_stage("optimised", &sim)?;
            return Ok(sim);
        }
        let secs: Vec<(f64, f64)> = sections.iter().map(|x| (x.s_a, x.s_b)).collect();
        let n = secs.len();
        let lo = vec![fp.bounds[0] * v; n];
        let hi = vec![fp.bounds[1] * v; n];
        let x0 = vec![v; n];
        let penalty = compensated.metrics.accumulated_error_mm2 * 1e3 + 1.0;
        let mut best: Option<(f64, Simulated)> = None;
        let result = crate::feedrate::minimise(
            |levels: &[f64]| -> Result<(f64, f64), StageError> {
                let mut traj = compensated.trajectory.clone();
                let overlays: Vec<trajectory::Overlay> = secs
                    .iter()
                    .zip(levels)
                    .map(|((sa, sb), l)| trajectory::Overlay::inside(*sa, *sb, *l))
                    .collect();
                if traj.set_overlays(&overlays).is_err() {
                    // Section too short for the blends to this level: infeasible point.
                    return Ok((penalty, f64::NAN));
                }
                let k = self.summary.runs.len();
                let first = self.simulate(&traj, "optimised", k)?;
                let sim = self.compensate_from(
                    first,
                    "optimised",
                    fp.recompensation_iterations,
                    Some(&secs),
                )?;
                let t_ratio =
                    sim.metrics.cycle_time_s / compensated.metrics.cycle_time_s.max(1e-12);
                let f = sim.metrics.accumulated_error_mm2
                    * (1.0 + fp.cycle_time_weight * (t_ratio - 1.0));
                let cord = sim.metrics.cord_error_um;
                if best.as_ref().is_none_or(|(bf, _)| f < *bf) {
                    best = Some((f, sim));
                }
                Ok((f, cord))
            },
            &x0,
            &lo,
            &hi,
            &fp.nelder_mead,
        );
        let res = match result {
            Ok(r) => r,
            Err(crate::feedrate::OptimiseError::Objective { error, .. }) => return Err(error),
            Err(e) => return Err(StageError::Feedrate(format!("{e:?}"))),
        };
        // (Not reported when the nominal levels were infeasible: the logged value is then the penalty.)
        report.at_nominal_feed = res
            .log
            .iter()
            .find(|ev| ev.x == x0 && ev.extra.is_finite())
            .map(|ev| (ev.f, ev.extra));
        // No feasible point at all: the compensated trajectory stays, at the nominal feed.
        let chosen = if best.is_some() { &res.x_best } else { &x0 };
        report.levels_mm_s = chosen.iter().map(|x| x * 1e3).collect();
        report.evaluations = res
            .log
            .iter()
            .map(|ev| (ev.x.iter().map(|x| x * 1e3).collect(), ev.f, ev.extra))
            .collect();
        report.stop = format!("{:?} after {} evaluations", res.stop, res.evaluations);
        self.summary.feedrate = serde_json::to_value(&report).ok();
        let sim = best.map(|(_, s)| s).unwrap_or_else(|| compensated.clone());
        self.finish_stage("optimised", &sim)?;
        Ok(sim)
    }
}

/// One row of the window-size study (paper §3).
#[derive(Debug, Clone, Serialize)]
pub struct WindowStudyRow {
    /// Moving-average window (ms of trajectory time).
    pub window_ms: f64,
    /// Troubled sections found.
    pub sections: usize,
    /// Cord error after the feedrate stage (µm).
    pub cord_error_um: f64,
    /// Accumulated error after the feedrate stage (mm²).
    pub accumulated_error_mm2: f64,
    /// Share of stations below the threshold.
    pub share_below_threshold: f64,
    /// Cycle time (s).
    pub cycle_time_s: f64,
}

impl<'a, T: Transport> Workflow<'a, T> {
    /// The feedrate stage for each window; the best (lowest accumulated error) becomes the `optimised` stage.
    pub fn window_study(
        &mut self,
        compensated: &Simulated,
        fp: &FeedrateParams,
        windows_s: &[f64],
    ) -> Result<(Simulated, Vec<WindowStudyRow>), StageError> {
        let mut rows = Vec::new();
        let mut best: Option<(Simulated, Option<serde_json::Value>)> = None;
        for &w in windows_s {
            let p = FeedrateParams { window: w, ..*fp };
            let sim = self.optimised(compensated, &p)?;
            let report = self.summary.feedrate.clone();
            let sections = report
                .as_ref()
                .and_then(|r| r["sections"].as_array().map(|a| a.len()))
                .unwrap_or(0);
            rows.push(WindowStudyRow {
                window_ms: w * 1e3,
                sections,
                cord_error_um: sim.metrics.cord_error_um,
                accumulated_error_mm2: sim.metrics.accumulated_error_mm2,
                share_below_threshold: sim.metrics.share_below_threshold,
                cycle_time_s: sim.metrics.cycle_time_s,
            });
            if best.as_ref().is_none_or(|(b, _)| {
                sim.metrics.accumulated_error_mm2 < b.metrics.accumulated_error_mm2
            }) {
                best = Some((sim, report));
            }
        }
        let (sim, report) = best.ok_or_else(|| {
            StageError::Feedrate("the window study needs at least one window".into())
        })?;
        self.summary.feedrate = report;
        self.summary.window_study = Some(rows.clone());
        self.finish_stage("optimised", &sim)?;
        let mut csv = String::from("window_ms,sections,cord_error_um,accumulated_error_mm2,share_below_threshold,cycle_time_s\n");
        for r in &rows {
            csv.push_str(&format!(
                "{},{},{},{},{},{}\n",
                r.window_ms,
                r.sections,
                r.cord_error_um,
                r.accumulated_error_mm2,
                r.share_below_threshold,
                r.cycle_time_s
            ));
        }
        let p = self.out.join("window_study.csv");
        write_file(&p, &csv).map_err(|e| io_err(&p, e))?;
        Ok((sim, rows))
    }

    /// A clearance point 5 mm back along the tool axis from a world point (m), in the output frame (mm).
    fn clearance_mm(&self, w: [f64; 3], out_mm: &dyn Fn([f64; 3]) -> [f64; 3]) -> [f64; 3] {
        let a = self.job.tool_axis();
        out_mm(std::array::from_fn(|i| w[i] - 5e-3 * a[i]))
    }

    /// Export the corrected program of the final stage `stage` — what goes to the robot:
    /// - `corrected.nc`: G-code, one `G1` per path node at its compensated position, with the feed F of the final
    ///   speed profile over the section ending at that node (mm, mm/min). For a job given as a G-code program
    ///   it is written in that program's frame (`path.program_origin_mm`, `program_rpy_deg`) with the program's
    ///   own rapids before and after the pass, so that it replaces the original program one for one; for a
    ///   straight-path job, in the job's world frame, approached and left along the tool axis 5 mm above the
    ///   first and last nodes.
    /// - `corrected_setpoints.csv`: the commanded TCP pose at every time step (world frame, `ipc_types::csv`
    ///   setpoint columns).
    pub fn export(&self, stage: &str, sim: &Simulated) -> Result<(), StageError> {
        let traj = &sim.trajectory;
        let path = &self.job.path;
        let program = path.program.as_ref().and(path.parsed_program.as_ref());
        // World (m) → output frame (mm).
        let out_mm = |w: [f64; 3]| -> [f64; 3] {
            let p = if program.is_some() {
                path.program_from_world(w)
            } else {
                w
            };
            p.map(|c| c * 1e3)
        };
        let xyz = |p: [f64; 3]| format!("X{:.4} Y{:.4} Z{:.4}", p[0], p[1], p[2]);
        let mut g = String::new();
        g.push_str(&format!(
            "(corrected program of {}, stage {stage}: compensated path, final feed)\n",
            self.summary.job
        ));
        match (program, &path.program) {
            (Some(_), Some(name)) => {
                let o = path.program_origin_mm.unwrap_or([0.0; 3]);
                let r = path.program_rpy_deg.unwrap_or([0.0; 3]);
                g.push_str(&format!(
                    "(frame of {name}: origin {:.4} {:.4} {:.4} mm, rpy {} {} {} deg in the world)\n",
                    o[0], o[1], o[2], r[0], r[1], r[2]
                ));
            }
            _ => g.push_str("(world frame of the job)\n"),
        }
        g.push_str("G21 G90 G17 G94\n");
        let nodes = traj.path.nodes();
        let s_nodes = traj.path.node_abscissae();
        let node_mm = |i: usize| out_mm(nodes[i].translation.vector.into());
        // The program's rapids (program frame, mm) before the first and after the last feed move.
        let ends_mm = |blocks: &[trajectory::MotionBlock]| -> Vec<[f64; 3]> {
            blocks
                .iter()
                .map(|b| <[f64; 3]>::from(b.end).map(|c| c * 1e3))
                .collect()
        };
        let pos = |w: nalgebra::Isometry3<f64>| w.translation.vector.into();
        let (rapids_before, rapids_after) = match program {
            Some(p) => {
                let first_feed = p.blocks.iter().position(|b| b.is_feed()).unwrap_or(0);
                let last_feed = p.blocks.iter().rposition(|b| b.is_feed()).unwrap_or(0);
                (
                    ends_mm(&p.blocks[..first_feed]),
                    ends_mm(&p.blocks[last_feed + 1..]),
                )
            }
            None => (
                vec![self.clearance_mm(pos(nodes[0]), &out_mm)],
                vec![self.clearance_mm(pos(nodes[nodes.len() - 1]), &out_mm)],
            ),
        };
        for p in &rapids_before {
            g.push_str(&format!("G0 {}\n", xyz(*p)));
        }
        let start = node_mm(0);
        let at_start = |p: &[f64; 3]| (0..3).all(|i| (p[i] - start[i]).abs() < 5e-5);
        if !rapids_before.last().is_some_and(at_start) {
            g.push_str(&format!("G0 {}\n", xyz(start)));
        }
        for i in 1..nodes.len() {
            // Feed of the section ending at this node: the profile's speed in the middle of the section.
            let sm = 0.5 * (s_nodes[i - 1] + s_nodes[i]);
            let fm = traj.profile.speed_at(sm) * 60e3;
            g.push_str(&format!("G1 {} F{:.1}\n", xyz(node_mm(i)), fm.max(1.0)));
        }
        for p in &rapids_after {
            g.push_str(&format!("G0 {}\n", xyz(*p)));
        }
        g.push_str("M30\n");
        let p = self.out.join("corrected.nc");
        write_file(&p, &g).map_err(|e| io_err(&p, e))?;
        let mut csv = String::from(ipc_types::csv::SETPOINT_COLUMNS);
        csv.push('\n');
        for sp in &sim.plan.setpoints {
            csv.push_str(&ipc_types::csv::setpoint_row(sp));
            csv.push('\n');
        }
        let p = self.out.join("corrected_setpoints.csv");
        write_file(&p, &csv).map_err(|e| io_err(&p, e))
    }
}
