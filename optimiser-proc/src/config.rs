//! The resolved settings of one `optimiser-proc run`, built once from the command line and the job before
//! anything runs: which stages, the mirroring and metrics settings (the job's `[compensation]` section), the
//! feedrate stage's settings (CLI), the moving-average windows. Nothing is patched later.

use job::{Job, Stage};

use crate::workflow::optimised::FeedrateParams;
use crate::workflow::WorkflowParams;

/// Settings of a workflow run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSettings {
    /// Stages, metrics and mirroring.
    pub workflow: WorkflowParams,
    /// Feedrate stage (its window is the first of [`Self::windows`]; its troubled-area threshold the metrics'
    /// threshold).
    pub feedrate: FeedrateParams,
    /// Moving-average windows (s): one is the feedrate stage's; several run the window-size study.
    pub windows: Vec<f64>,
}

impl RunSettings {
    /// Settings for `job` up to stage `until`: `windows` (s, at least one), feed `bounds` (fractions of the
    /// nominal feed), the Nelder–Mead budget and the cycle-time weight of the objective.
    pub fn new(
        job: &Job,
        until: Stage,
        windows: &[f64],
        bounds: [f64; 2],
        max_evaluations: usize,
        cycle_time_weight: f64,
    ) -> Self {
        let mut workflow = WorkflowParams::from_job(job);
        workflow.compensate = until >= Stage::Compensated;
        workflow.optimise = until >= Stage::Optimised;
        let mut feedrate = FeedrateParams {
            bounds,
            cycle_time_weight,
            ..Default::default()
        };
        feedrate.nelder_mead.max_evaluations = max_evaluations;
        feedrate.troubled.threshold = workflow.metrics.threshold_m;
        if let Some(w) = windows.first() {
            feedrate.window = *w;
        }
        Self {
            workflow,
            feedrate,
            windows: windows.to_vec(),
        }
    }

    /// Most co-simulations the stages may run (the mirroring and the Nelder–Mead search stop earlier when they
    /// no longer improve): the size of the progress bar.
    pub fn most_runs(&self) -> usize {
        let (w, f) = (&self.workflow, &self.feedrate);
        let per_window = if w.optimise {
            // Each evaluation: its run, then the re-compensation (the ILC's line search may take two
            // co-simulations per iteration).
            let recompensation = match w.compensation.method {
                crate::compensation::CompensationMethod::Mirror => f.recompensation_iterations,
                crate::compensation::CompensationMethod::Ilc => 2 * f.recompensation_iterations,
            };
            f.nelder_mead.max_evaluations * (1 + recompensation)
        } else {
            0
        };
        let mirroring = if w.compensate {
            // ILC may try up to two co-simulations per accepted iteration (line search).
            match w.compensation.method {
                crate::compensation::CompensationMethod::Mirror => w.compensation.max_iterations,
                crate::compensation::CompensationMethod::Ilc => 2 * w.compensation.max_iterations,
            }
        } else {
            0
        };
        1 + mirroring + self.windows.len().max(1) * per_window
    }
}
