//! The figures of the stages finished so far (error along s, error distribution, speed profile, spindle torque
//! and power: [`crate::plots`]), drawn after every stage on a thread of their own while the workflow goes on
//! ([`Figures`]): the next co-simulation does not wait for them. A finished stage is kept for its figures as
//! what they draw ([`StageFigure`]: its error curve thinned to at most [`MAX_PLOT_POINTS`], its histogram, its
//! speed profile and run files), not as its samples: a long program's earlier stages hold a few hundred kB
//! each, not 48 B a step.
//!
//! Each stage's figures hold every stage before it, so a stage that ends while the figures of the previous one
//! are still being drawn supersedes them: that drawing stops at its next figure and the new one starts (the
//! files are then those of the last stage). The figures are complete on disk before the report reads them
//! ([`Figures::finish`]), before the workflow returns, and when it fails (the drop of [`Figures`] waits for
//! them), so a failed stage keeps the figures of the stages before it.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use job::Stage;

use crate::metrics::ErrorSample;
use crate::plots::SpindleSeries;
use crate::sections::CutSection;

use super::{io_err, Simulated, StageError, MAX_READ_ROWS};
use crate::metrics::Histogram;
use crate::record::RunFiles;

/// Points of one curve of a figure at most (a long run's curve keeps the largest value of each run of k
/// consecutive points): about 16 per pixel column of the figures, so the PNG is drawn as from every point.
const MAX_PLOT_POINTS: usize = 20_000;

/// The spindle series of the finished stages' runs, by run CSV: each read back once for all the figures
/// drawn after the stages ([`crate::plots::read_spindle_series`]).
type SpindleCache = Arc<Mutex<Vec<(PathBuf, Arc<SpindleSeries>)>>>;

/// What the figures draw of a finished stage.
pub(super) struct StageFigure {
    stage: Stage,
    /// The error ‖e‖ along s over the stations ([`error_curve`]), thinned to at most [`MAX_PLOT_POINTS`].
    error: Vec<(f64, f64)>,
    histogram: Histogram,
    /// The speed profile of its run.
    profile: trajectory::SpeedProfile,
    /// The steps of its run.
    steps: usize,
    /// Its run files (the spindle figures read its run CSV).
    files: Arc<RunFiles>,
}

impl StageFigure {
    /// What the figures need of `sim`, the run of `stage`, its error curve over the stations of `sections`.
    pub fn new(stage: Stage, sim: &Simulated, sections: Option<&[CutSection]>) -> Self {
        Self {
            stage,
            error: error_curve(&sim.samples, sections, MAX_PLOT_POINTS),
            histogram: sim.metrics.histogram.clone(),
            profile: sim.trajectory.profile.clone(),
            steps: sim.samples.len(),
            files: sim.files.clone(),
        }
    }

    /// The stage it shows.
    pub fn stage(&self) -> Stage {
        self.stage
    }
}

/// What the figures of the stages finished so far are drawn from.
pub(super) struct Input {
    /// The stages finished so far, in order.
    pub finished: Vec<Arc<StageFigure>>,
    /// The results folder.
    pub out: PathBuf,
    /// The error threshold (m), drawn on the error figure.
    pub threshold: f64,
    /// The time step (s).
    pub dt: f64,
}

/// A drawing of the figures: its stop flag and its thread.
type Drawing = (Arc<AtomicBool>, JoinHandle<Result<(), StageError>>);

/// The figures being drawn, at most one set at a time (module doc).
#[derive(Default)]
pub(super) struct Figures {
    running: Option<Drawing>,
    spindle: SpindleCache,
}

impl Figures {
    /// Start drawing the figures of `input` on a thread, once those being drawn have stopped (they are
    /// superseded). Returns the files the figures are written to. An error of the superseded drawing is
    /// returned here.
    pub fn submit(&mut self, input: Input) -> Result<Vec<PathBuf>, StageError> {
        if let Some((stop, _)) = &self.running {
            stop.store(true, Ordering::SeqCst);
        }
        self.finish()?;
        let files = files(&input.out);
        let stop = Arc::new(AtomicBool::new(false));
        let (flag, cache) = (stop.clone(), self.spindle.clone());
        let thread = std::thread::Builder::new()
            .name("figures".into())
            .spawn(move || draw(&input, &flag, &cache))
            .map_err(|e| StageError::Sets(format!("cannot start the figures' thread: {e}")))?;
        self.running = Some((stop, thread));
        Ok(files)
    }

    /// Wait until the figures being drawn are on disk.
    pub fn finish(&mut self) -> Result<(), StageError> {
        match self.running.take() {
            Some((_, thread)) => thread
                .join()
                .unwrap_or_else(|e| std::panic::resume_unwind(e)),
            None => Ok(()),
        }
    }
}

impl Drop for Figures {
    fn drop(&mut self) {
        // (A failed workflow keeps the figures of its finished stages: they are completed, not stopped.)
        if let Some((_, thread)) = self.running.take() {
            let _ = thread.join();
        }
    }
}

/// The files of the figures in `out`: `<stem>.svg` and `<stem>.png` of every figure of
/// [`crate::outputs::report::PLOTTED`].
fn files(out: &Path) -> Vec<PathBuf> {
    crate::outputs::report::PLOTTED
        .iter()
        .flat_map(|(stem, _)| ["svg", "png"].map(|e| out.join(format!("{stem}.{e}"))))
        .collect()
}

/// The error curve (s, ‖e‖) of a run over the common station range of `sections` (the error of the path where
/// the tool meets the stock), else over its in-cut samples; thinned to at most `max` points: of each run of
/// k = ⌈n / max⌉ consecutive points, the one of largest value (the first of equal ones), so that the peaks stay
/// visible. Two passes over the samples, no copy of them.
fn error_curve(
    samples: &[ErrorSample],
    sections: Option<&[CutSection]>,
    max: usize,
) -> Vec<(f64, f64)> {
    let keep = |r: &&ErrorSample| match sections {
        Some(secs) => secs.iter().any(|c| match c.stations {
            Some((a, b)) => r.s >= a && r.s <= b,
            None => r.in_cut && r.s >= c.run.0 && r.s <= c.run.1,
        }),
        None => r.in_cut,
    };
    let n = samples.iter().filter(keep).count();
    let k = n.div_ceil(max.max(1)).max(1);
    let mut out = Vec::with_capacity(n.div_ceil(k));
    let (mut peak, mut m): (Option<(f64, f64)>, usize) = (None, 0);
    for p in samples.iter().filter(keep).map(|r| (r.s, r.error().norm())) {
        peak = Some(match peak {
            Some(a) => {
                if p.1 > a.1 {
                    p
                } else {
                    a
                }
            }
            None => p,
        });
        m += 1;
        if m == k {
            out.extend(peak.take());
            m = 0;
        }
    }
    out.extend(peak);
    out
}

/// Draw the figures of `input`: the error figures on a thread of their own while this one draws the others;
/// each figure is skipped once `stop` is raised.
fn draw(input: &Input, stop: &AtomicBool, cache: &SpindleCache) -> Result<(), StageError> {
    let sims = &input.finished;
    let hists: Vec<(&str, &Histogram)> = sims
        .iter()
        .map(|s| (s.stage.name(), &s.histogram))
        .collect();
    let (out, threshold) = (&input.out, input.threshold);
    let stopped = || stop.load(Ordering::SeqCst);
    std::thread::scope(|sc| {
        let first = sc.spawn(|| -> Result<(), StageError> {
            if stopped() {
                return Ok(());
            }
            let refs: Vec<(&str, &[(f64, f64)])> = sims
                .iter()
                .map(|s| (s.stage.name(), s.error.as_slice()))
                .collect();
            let stem = out.join("error_along_s");
            crate::plots::plot_error_along_s(&stem, &refs, threshold)
                .map_err(|e| io_err(&stem, e))?;
            if stopped() {
                return Ok(());
            }
            let stem = out.join("error_distribution");
            crate::plots::plot_distribution(&stem, &hists).map_err(|e| io_err(&stem, e))?;
            Ok(())
        });
        let rest = feed_and_spindle(input, &stopped, cache);
        first
            .join()
            .unwrap_or_else(|e| std::panic::resume_unwind(e))?;
        rest
    })
}

/// The speed profile and spindle load figures of the stages finished so far ([`draw`]).
fn feed_and_spindle(
    input: &Input,
    stopped: &dyn Fn() -> bool,
    cache: &SpindleCache,
) -> Result<(), StageError> {
    if stopped() {
        return Ok(());
    }
    let sims = &input.finished;
    let dt = input.dt;
    let feeds: Vec<(&str, Vec<(f64, f64)>)> = sims
        .iter()
        .map(|s| {
            // The profile at the run's steps (every k-th of a long run): s and ṡ as in its setpoints.
            let (profile, steps) = (&s.profile, s.steps);
            let k = steps.div_ceil(MAX_PLOT_POINTS).max(1);
            let pts = (0..steps)
                .step_by(k)
                .map(|i| {
                    let st = profile.eval(i as f64 * dt);
                    (st.s, st.s_dot)
                })
                .collect();
            (s.stage.name(), pts)
        })
        .collect();
    let refs: Vec<(&str, &[(f64, f64)])> = feeds.iter().map(|(n, p)| (*n, p.as_slice())).collect();
    let stem = input.out.join("speed_profile");
    crate::plots::plot_speed_profile(&stem, &refs).map_err(|e| io_err(&stem, e))?;
    if stopped() {
        return Ok(());
    }
    let mut runs = Vec::with_capacity(sims.len());
    for s in sims {
        let csv = &s.files.run_csv;
        let known = {
            let c = cache.lock().unwrap_or_else(|e| e.into_inner());
            c.iter().find(|(p, _)| p == csv).map(|(_, v)| v.clone())
        };
        let series = match known {
            Some(v) => v,
            None => {
                let v = Arc::new(
                    crate::plots::read_spindle_series(csv, MAX_READ_ROWS, MAX_PLOT_POINTS)
                        .map_err(|e| io_err(csv, e))?,
                );
                let mut c = cache.lock().unwrap_or_else(|e| e.into_inner());
                c.retain(|(p, _)| sims.iter().any(|s| s.files.run_csv == *p));
                c.push((csv.clone(), v.clone()));
                v
            }
        };
        runs.push((s.stage.name(), series));
    }
    let refs: Vec<(&str, &SpindleSeries)> = runs.iter().map(|(n, v)| (*n, &**v)).collect();
    crate::plots::plot_spindle_series(&input.out, &refs).map_err(|e| io_err(&input.out, e))?;
    Ok(())
}
