//! The window-size study of the paper's §3: the feedrate stage (§2.2) run once per moving-average window of
//! the troubled-area detection (the paper studies 50 to 300 ms), tabulated in `window_study.csv` and
//! `summary.json` → `window_study`; the window with the lowest accumulated error (Eq. 7) becomes the
//! `optimised` stage.

use ipc_types::Transport;
use job::Stage;

use super::optimised::FeedrateParams;
use super::summary::{FeedrateReport, WindowStudyRow};
use super::{Simulated, StageError, Workflow};

/// Column names of `window_study.csv`.
const COLUMNS: &str =
    "window_ms,sections,cord_error_um,accumulated_error_mm2,share_below_threshold,cycle_time_s";

impl<T: Transport> Workflow<'_, T> {
    /// The feedrate stage for each window; the best (lowest accumulated error) becomes the `optimised` stage.
    pub fn window_study(
        &mut self,
        compensated: &Simulated,
        fp: &FeedrateParams,
        windows_s: &[f64],
    ) -> Result<(Simulated, Vec<WindowStudyRow>), StageError> {
        let mut rows = Vec::new();
        let mut best: Option<(Simulated, Option<FeedrateReport>)> = None;
        for &w in windows_s {
            let p = FeedrateParams { window: w, ..*fp };
            let sim = self.optimised(compensated, &p)?;
            let report = self.summary.feedrate.clone();
            let sections = report.as_ref().map_or(0, |r| r.sections.len());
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
        self.finish_stage(Stage::Optimised, &sim)?;
        let mut csv = format!("{COLUMNS}\n");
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
        self.write_out("window_study.csv", &csv)?;
        Ok((sim, rows))
    }
}
