//! One co-simulation of a trajectory: its setpoints generated as the robot's window needs them and its records
//! written to disk as the steps arrive ([`RunSink`]), in memory only the error samples. A run starts at the
//! reference's last checkpoint before its first changed setpoint when there is one ([`super::resim`]), and it
//! goes in pieces — consecutive `RunStart`s that continue the peers' state (`reset` = 0), bit for bit an
//! unbroken run (`tests/tests/checkpoint.rs`) — so that between two pieces it can
//! - save a checkpoint of the peers' state (a step of [`RunPlan::save`]);
//! - stop: a line-search trial is stopped as soon as the accumulated error (Eq. 7) over the stations it has
//!   passed reaches the error it must beat ([`RunPlan::stop_at_mm2`],
//!   [`crate::sections::accumulated_lower_bound`]): whatever its remaining steps, it would be rejected. The
//!   decision is the one the whole run gives, exactly; what is lost is the rest of its records (its run CSV
//!   ends there). The feedrate stage's re-compensation uses nothing but the metrics of its trials: they stop
//!   ([`Workflow::trial`]). The compensation stage's ILC identifies its model from every run whole: its
//!   trials stop resumable ([`Workflow::trial_resumable`]: the peers' state saved at the stop), and a stopped
//!   trial is run to its end ([`Workflow::complete`], bit for bit its whole run) only when a later trial is
//!   accepted or the feedrate stage needs the model — when the line search rejects every step, the rest of
//!   its trials is never run;
//! - save a checkpoint at the first setpoint that differs from the reference's, for the next runs that differ
//!   no earlier ([`resim::Reference::lazy`]);
//! - splice the rest of the reference where the run has rejoined it ([`resim::Join`]).
//!
//! `--full-runs` turns the checkpoints, the stops and the splices off.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use ipc_types::Transport;
use nalgebra::Vector3;
use trajectory::Trajectory;

use job::Stage;

use crate::metrics::ErrorSample;
use crate::record::{RunFiles, RunSink};

use super::summary::RunLog;
use super::{io_err, resim, summary, Simulated, StageError, Workflow, SCRATCH};

/// What a run may do besides running to its end.
#[derive(Debug, Clone, Default)]
pub(super) struct RunPlan {
    /// Stop once the accumulated error of the stations passed reaches this (mm²).
    pub stop_at_mm2: Option<f64>,
    /// Checkpoints to save on the way: (step, id), the state that starts `step`.
    pub save: Vec<(usize, u64)>,
    /// Stop where the run has rejoined its reference and splice the reference's rest ([`resim::Join`]).
    pub splice: bool,
    /// On a stop, save the peers' state under this checkpoint id, so that the run can be completed later
    /// ([`Pending`]); without checkpoints in the peers such a run does not stop.
    pub suspend: Option<u64>,
}

/// Where a run was stopped before its end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Stopped {
    /// The accumulated error over the stations passed (mm²), ≥ the bound.
    pub lower_bound_mm2: f64,
    /// The stop: the first step of the stop grid ([`StopScan`]) before which the stations hold the bound.
    pub step: usize,
    /// Commanded abscissa of the step before it (m).
    pub s_m: f64,
}

/// The stop test of a trial, at fixed steps — multiples of `grid`, whichever step the run started from and
/// wherever its pieces end — so that where a trial stops does not depend on the checkpoint it started from,
/// its pieces, nor on `--full-runs` (where it is found after the whole run).
pub(super) struct StopScan {
    grid: usize,
    next: usize,
    steps: usize,
    /// The step and the stations' sum of the last [`StopScan::predict`].
    last: Option<(usize, f64)>,
}

impl StopScan {
    /// The stop grid of a run of `steps` steps: about [`PIECES`] pieces of at least [`MIN_PIECE`] steps.
    pub fn new(steps: usize) -> Self {
        let grid = (steps / PIECES).max(MIN_PIECE);
        Self {
            grid,
            next: grid,
            steps,
            last: None,
        }
    }

    /// The grid step half way to where the stations' sum over `samples` (the run's first steps) is expected to
    /// reach `bound` (mm²), at its growth since the last call: a piece of the run may end there, so that a run
    /// that stops ends near where it stops instead of at the next fixed boundary. At least the next grid step
    /// not checked yet; `None` on the first call and while the sum does not grow. Only where the run's pieces
    /// end depends on it, never where it stops ([`StopScan::scan`] covers every grid step).
    pub fn predict(
        &mut self,
        samples: &[ErrorSample],
        bound: f64,
        params: &crate::metrics::MetricsParams,
        sections: Option<&[crate::sections::CutSection]>,
    ) -> Option<usize> {
        let at = samples.len();
        let lb = crate::sections::accumulated_lower_bound(samples, params, sections);
        let (a0, l0) = self.last.replace((at, lb))?;
        if at <= a0 || lb <= l0 || lb >= bound {
            return None;
        }
        // Half the way to the crossing at that growth (the growth of a rejected trial's error changes along the
        // cut): the pieces then halve toward the stop, about log₂ of its distance in grid steps of them.
        let rate = (lb - l0) / (at - a0) as f64;
        let half = ((bound - lb) / rate / 2.0).ceil();
        let k = if half < self.steps as f64 {
            at + half as usize
        } else {
            self.steps
        };
        Some(
            (k.div_ceil(self.grid) * self.grid)
                .max(self.next)
                .min(self.steps),
        )
    }

    /// The first grid step not checked yet, up to the end of `samples` (the run's first steps), before which
    /// the stations hold `bound` (mm², [`crate::sections::accumulated_lower_bound`]).
    pub fn scan(
        &mut self,
        samples: &[ErrorSample],
        bound: f64,
        params: &crate::metrics::MetricsParams,
        sections: Option<&[crate::sections::CutSection]>,
    ) -> Option<Stopped> {
        // The grid steps not checked yet: next, next + grid, …, up to the samples' end.
        let end = samples.len().min(self.steps.saturating_sub(1));
        if self.next > end {
            return None;
        }
        let count = (end - self.next) / self.grid + 1;
        let at = |i: usize| self.next + i * self.grid;
        let lb =
            |k: usize| crate::sections::accumulated_lower_bound(&samples[..k], params, sections);
        // The bound only grows with the steps (the passed stations are a prefix of the final ones, their
        // values fixed, each adds a square): below it at the last grid step, below it at every earlier one;
        // else the first grid step that holds it is found by bisection — the step a check of each would find.
        let last = at(count - 1);
        let lb_last = lb(last);
        if lb_last < bound {
            self.next = last + self.grid;
            return None;
        }
        let (mut lo, mut hi, mut lb_hi) = (0, count - 1, lb_last);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            let v = lb(at(mid));
            if v >= bound {
                (hi, lb_hi) = (mid, v);
            } else {
                lo = mid + 1;
            }
        }
        let k = at(hi);
        self.next = k + self.grid;
        Some(Stopped {
            lower_bound_mm2: lb_hi,
            step: k,
            s_m: samples[k - 1].s,
        })
    }
}

/// What a co-simulation produced: its error samples, its files, its number of steps, its wall time (s) and
/// where it was stopped early, if it was.
pub(super) struct RunOutput {
    pub samples: Vec<ErrorSample>,
    pub files: RunFiles,
    pub steps: usize,
    pub wall_s: f64,
    /// The steps co-simulated (the rest copied from a reference or never run).
    pub steps_run: usize,
    pub stopped: Option<Stopped>,
    /// Where it rejoined its reference (commanded abscissa, m), the rest spliced from the reference.
    pub joined: Option<f64>,
}

/// A line-search trial: run to its end, or stopped once it could no longer beat its bound.
pub enum Trial {
    /// Run to its end, with its metrics.
    Done(Box<Simulated>),
    /// Stopped (or, with `--full-runs`, run to its end and found no better where it would have stopped): its
    /// samples up to the stop and its files.
    Stopped {
        samples: Vec<ErrorSample>,
        files: Arc<RunFiles>,
    },
    /// Stopped as `Stopped`, its run kept resumable ([`Workflow::trial_resumable`]): completed by
    /// [`Workflow::complete`] only if its whole run is needed.
    Suspended(Box<Pending>),
    /// Run to its end although it would have stopped (a helper set's run, or `--full-runs`), logged as the
    /// stopped run is: its whole samples and files.
    Rejected {
        samples: Vec<ErrorSample>,
        files: RunFiles,
        /// The step where it would have stopped.
        stop: usize,
    },
}

/// A trial stopped before its end and kept resumable: its trajectory, its files and its ILC signals
/// ([`crate::ilc::Signals`], every `stride`-th step: not the samples, 48 B a step) up to the stop, the peers'
/// state there saved under checkpoint `id`.
pub struct Pending {
    traj: Trajectory,
    signals: crate::ilc::Signals,
    stride: usize,
    at: usize,
    files: RunFiles,
    id: u64,
    steps: usize,
    /// Its stop step (`at` may be past it: the end of the piece the stop was found in).
    stop: usize,
}

impl Pending {
    /// The number of steps run before the stop.
    pub fn steps_run(&self) -> usize {
        self.at
    }

    /// Its ILC signals, up to the end of the piece it stopped in.
    pub fn signals(&self) -> &crate::ilc::Signals {
        &self.signals
    }

    /// The step it stopped at: the same whichever pieces, checkpoint or `--full-runs` ran it.
    pub fn stop_step(&self) -> usize {
        self.stop
    }
}

/// Setpoints with their nominal positions, from when each is sent until its step completes (the window ahead
/// of the robot).
pub(super) type Ahead =
    std::cell::RefCell<std::collections::VecDeque<(ipc_types::Setpoint, Vector3<f64>)>>;

/// Steps `at..end` of a run (one RunStart: from the initial state when `at` is 0, else continuing the peers'
/// state), drawn from `setpoints`, each recorded into `sink` as it completes.
pub(super) fn run_piece<T: Transport>(
    cosim: &mut crate::cosim::Cosim<T>,
    at: usize,
    end: usize,
    dt: f64,
    setpoints: &mut impl Iterator<Item = (ipc_types::Setpoint, Vector3<f64>)>,
    ahead: &Ahead,
    sink: &mut RunSink,
) -> Result<(), ipc_types::CosimError> {
    cosim.run_from(
        at as u64,
        at == 0,
        (end - at) as u64,
        dt,
        setpoints.by_ref().take(end - at).map(|(sp, nom)| {
            ahead.borrow_mut().push_back((sp, nom));
            sp
        }),
        |n, tcp, f| {
            if let Some((sp, nom)) = ahead.borrow_mut().pop_front() {
                sink.step(n as usize, &sp, &nom, tcp, f);
            }
        },
    )?;
    Ok(())
}

/// The fewest steps between a run's checkpoint and its first changed setpoint for a checkpoint there
/// ([`resim::Reference::lazy`]): a save costs a piece boundary and a copy of the peers' state, about as much
/// as a few steps.
pub(super) const LAZY_MIN: usize = 100;

/// The stop grid ([`StopScan`]): about this many grid steps per run, at least [`MIN_PIECE`] steps apart.
const PIECES: usize = 100;
const MIN_PIECE: usize = 500;
/// Fixed pieces of a run that may be stopped: about this many per run. Each boundary drains the robot's window
/// of setpoints; the stop test covers every grid step passed, so a stopped run ends at the first boundary after
/// its stop step. Between them the pieces end where the stop is expected ([`StopScan::predict`]: half way
/// there, each time), so that boundary is near the stop.
const STOP_PIECES: usize = 12;

impl<T: Transport> Workflow<'_, T> {
    /// Co-simulate `traj` once (module doc).
    pub(super) fn run_once(
        &mut self,
        traj: &Trajectory,
        plan: &RunPlan,
    ) -> Result<RunOutput, StageError> {
        let dt = self.job.dt();
        let mut setpoints = crate::plan::stream(traj, dt)?;
        let steps = setpoints.len();
        let files = RunFiles::new(&self.out.join(SCRATCH), self.next_run);
        self.next_run += 1;
        let io = |(path, e): (PathBuf, std::io::Error)| io_err(&path, e);
        let mut sink = RunSink::create(
            files,
            steps,
            self.params.record_every,
            self.job.spindle_speed(),
        )
        .map_err(io)?;
        // From the reference's last checkpoint before the first setpoint that differs from its, with its records
        // up to there ([`resim`]); else from the initial state.
        let resume = self.resume_point(traj)?;
        let (first, k0) = match &resume {
            Some((c, id, r, k0)) => {
                sink.prefill(&r.sim.samples, &r.sim.files, *c, r.total)
                    .map_err(resim::copy_err)?;
                self.cosim.restore(*id)?;
                (*c, Some(*k0))
            }
            None => (0, None),
        };
        if first > 0 {
            setpoints.nth(first - 1);
        }
        let shortcuts = self.params.checkpoints;
        // Far enough after the checkpoint, the first setpoint that differs from the reference's gets a
        // checkpoint of its own for the next runs ([`resim::Reference::lazy`]).
        let lazy = k0.filter(|k| {
            *k >= first + LAZY_MIN
                && *k < steps
                && self.reference.as_ref().is_some_and(|r| r.lazy != Some(*k))
        });
        let save: Vec<(usize, u64)> = if shortcuts && self.cosim.checkpoints() {
            plan.save.clone()
        } else {
            Vec::new()
        };
        let resumable = plan.suspend.is_none() || self.cosim.checkpoints();
        let stop_at = plan.stop_at_mm2.filter(|_| shortcuts && resumable);
        let mut ends: Vec<usize> = save.iter().map(|(k, _)| *k).chain(lazy).collect();
        let mut scan = StopScan::new(steps);
        if stop_at.is_some() {
            let piece = (steps / STOP_PIECES).max(scan.grid);
            ends.extend((piece..steps).step_by(piece));
        }
        // Where the setpoints become the reference's again (shifted in time): from one rejoin window after it,
        // the run is checked at every piece for having rejoined the reference ([`resim::Join`]).
        let join = match (shortcuts && plan.splice, &self.reference) {
            (true, Some(_)) => self.join_point(traj)?,
            _ => None,
        };
        let window = ((resim::REJOIN_WINDOW / dt).ceil() as usize).max(1);
        if let Some(j) = &join {
            let piece = (steps / PIECES).max(MIN_PIECE).min(window);
            ends.extend((j.from.max(first) + window..steps).step_by(piece));
        }
        let (radius, length) = self.tool_size();
        ends.retain(|k| *k > first && *k < steps);
        ends.push(steps);
        ends.sort_unstable();
        ends.dedup();
        // Each setpoint with its nominal position, from when it is sent until its step completes (the window
        // ahead of the robot).
        let ahead: Ahead = std::cell::RefCell::new(std::collections::VecDeque::with_capacity(512));
        tracing::debug!(first, "co-simulation starts");
        let t0 = Instant::now();
        let (mut at, mut stopped, mut joined) = (first, None, None);
        // No splice before this step of the reference: the last of a later cut through the re-simulated part.
        let mut blocked_until: Option<usize> = None;
        // The ends predicted for a stop ([`StopScan::predict`]), between the fixed ones: no splice is looked for
        // there, so that where a run rejoins its reference does not depend on them.
        let mut predicted: Vec<usize> = Vec::new();
        if let Some(bound) = stop_at {
            let sections = self.sections.as_deref();
            scan.predict(sink.samples(), bound, &self.params.metrics, sections);
        }
        let mut next_end = 0;
        while next_end < ends.len() {
            let end = ends[next_end];
            next_end += 1;
            run_piece(self.cosim, at, end, dt, &mut setpoints, &ahead, &mut sink)?;
            at = end;
            for (_, id) in save.iter().filter(|(k, _)| *k == at) {
                self.cosim.save(*id)?;
            }
            if lazy == Some(at) {
                self.cosim.save(resim::LAZY_ID)?;
                if let (Some(r), Some(prefix)) = (&mut self.reference, sink.samples().get(..at)) {
                    r.extend(prefix);
                }
                tracing::debug!(step = at, "checkpoint at the first changed setpoint");
            }
            if let Some(bound) = stop_at {
                let sections = self.sections.as_deref();
                if let Some(st) = scan.scan(sink.samples(), bound, &self.params.metrics, sections) {
                    tracing::debug!(
                        step = st.step,
                        s_m = st.s_m,
                        bound,
                        "stopped: no better than the bound"
                    );
                    stopped = Some(st);
                    break;
                }
                let m = &self.params.metrics;
                if let Some(k) = scan.predict(sink.samples(), bound, m, sections) {
                    if k > at && ends.get(next_end).is_some_and(|e| k < *e) {
                        ends.insert(next_end, k);
                        predicted.push(k);
                    }
                }
            }
            if let Some(j) = join.as_ref().filter(|j| {
                at < steps && at >= j.from.max(first) + window && !predicted.contains(&at)
            }) {
                let recent = &sink.samples()[at - window..at];
                let (t_last, s_m) = (recent[window - 1].t, recent[window - 1].s);
                let j0 = j.splice_from(t_last);
                // Nothing is measured after the splice when neither run cuts from here and every station is
                // passed: then only the air records could differ.
                let cut_remains = recent.iter().any(|x| x.in_cut)
                    || j.last_cut.is_some_and(|k| k >= j0)
                    || s_m <= self.last_station();
                let tolerance = if cut_remains {
                    resim::REJOIN_TOLERANCE
                } else {
                    resim::AIR_TOLERANCE
                };
                // A later cut is spliced only without a time shift: the spindle angle is Ω·t, so a shifted
                // reference meets the stock with its teeth at other angles than the run would.
                let blocked =
                    blocked_until.is_some_and(|k| j0 <= k) || (cut_remains && j.shift != 0.0);
                let candidate = !blocked && j.rejoined(recent, tolerance);
                if candidate && cut_remains {
                    // (Checked once per later cut through the re-simulated part, not at every piece.)
                    blocked_until = j.cuts_again(&sink.samples()[first..at], j0, radius, length);
                }
                if candidate && blocked_until.is_none_or(|k| j0 > k) {
                    let r = &j.reference.sim;
                    sink.splice(&r.samples, &r.files, j0, j.shift)
                        .map_err(resim::copy_err)?;
                    tracing::debug!(
                        step = at,
                        s_m,
                        j0,
                        shift = j.shift,
                        "rejoined the reference"
                    );
                    joined = Some(s_m);
                    break;
                }
            }
        }
        if let (Some(_), Some(id)) = (stopped, plan.suspend) {
            self.cosim.save(id)?;
        }
        let wall_s = t0.elapsed().as_secs_f64();
        let (samples, files) = sink.finish().map_err(io)?;
        tracing::debug!(
            steps,
            rss_mb = ?summary::rss_mb(),
            peak_rss_mb = ?summary::peak_rss_mb(),
            "co-simulation done"
        );
        Ok(RunOutput {
            samples,
            files,
            steps,
            wall_s,
            steps_run: at - first,
            stopped,
            joined,
        })
    }

    /// The abscissa of the last station of Eq. 7 (m): the end of the last section's stations, of the common
    /// station range, else −∞ (the stations are then the run's own cutting interval).
    fn last_station(&self) -> f64 {
        match &self.sections {
            Some(secs) if !secs.is_empty() => secs
                .iter()
                .map(|c| c.stations.unwrap_or(c.run).1)
                .fold(f64::NEG_INFINITY, f64::max),
            _ => self.station_range.map_or(f64::NEG_INFINITY, |r| r.1),
        }
    }

    /// The largest radius and flute length of the job's tools (m).
    fn tool_size(&self) -> (f64, f64) {
        let t = &self.job.tool;
        let (r, l) = self
            .job
            .tools
            .iter()
            .fold((t.diameter_mm / 2.0, t.flute_length_mm), |(r, l), e| {
                (r.max(e.diameter_mm / 2.0), l.max(e.flute_length_mm))
            });
        (r * 1e-3, l * 1e-3)
    }

    /// Co-simulate `traj` as iteration `iteration` of `stage`, stopped as soon as it can no longer end with an
    /// accumulated error below `bound_mm2` when given (module doc), and where it rejoins the reference if
    /// `splice`. A stopped run is logged with the figures of its part.
    pub fn trial(
        &mut self,
        traj: &Trajectory,
        stage: Stage,
        iteration: usize,
        bound_mm2: Option<f64>,
        splice: bool,
    ) -> Result<Trial, StageError> {
        let plan = RunPlan {
            stop_at_mm2: bound_mm2,
            save: Vec::new(),
            splice,
            suspend: None,
        };
        let run = self.run_once(traj, &plan)?;
        let Some(stop) = run.stopped else {
            let steps = run.steps;
            let sim = self.evaluate(traj, run, stage, iteration)?;
            // With `--full-runs` the whole run: where it would have stopped. (A run in pieces was checked at
            // every grid step already.)
            let Some(bound) = bound_mm2.filter(|_| !self.params.checkpoints) else {
                return Ok(Trial::Done(Box::new(sim)));
            };
            let m = &self.params.metrics;
            let sections = self.sections.as_deref();
            return Ok(
                match StopScan::new(steps).scan(&sim.samples, bound, m, sections) {
                    Some(st) => Trial::Stopped {
                        samples: sim.samples[..st.step].to_vec(),
                        files: sim.files,
                    },
                    None => Trial::Done(Box::new(sim)),
                },
            );
        };
        let mut samples = run.samples;
        samples.truncate(stop.step);
        self.log_stopped(
            &samples,
            &stop,
            stage,
            iteration,
            (run.wall_s, run.steps_run),
        );
        Ok(Trial::Stopped {
            samples,
            files: Arc::new(run.files),
        })
    }

    /// A trial of which more than the metrics may be used (the ILC's identification takes every run whole):
    /// stopped as [`Self::trial`] stops it (no splice), the peers' state saved under checkpoint `id`, so that
    /// it is completed — bit for bit the whole run — only if its whole run is needed ([`Self::complete`]).
    /// Without checkpoints (`--full-runs`, or peers that keep none) it runs to its end and is judged as if it
    /// had stopped ([`Self::judge`]): the same log, the same decision.
    #[allow(clippy::too_many_arguments)]
    pub fn trial_resumable(
        &mut self,
        traj: &Trajectory,
        stage: Stage,
        iteration: usize,
        bound_mm2: f64,
        id: u64,
        stride: usize,
    ) -> Result<Trial, StageError> {
        let plan = RunPlan {
            stop_at_mm2: Some(bound_mm2),
            save: Vec::new(),
            splice: false,
            suspend: Some(id),
        };
        let run = self.run_once(traj, &plan)?;
        let Some(stop) = run.stopped else {
            // A run that could stop was checked at every grid step as it went ([`StopScan::scan`]): judged
            // already, the same scan again would find no stop.
            if self.params.checkpoints && self.cosim.checkpoints() {
                let sim = self.evaluate(traj, run, stage, iteration)?;
                return Ok(Trial::Done(Box::new(sim)));
            }
            return self.judge(traj, run, stage, iteration, bound_mm2);
        };
        self.log_stopped(
            &run.samples[..stop.step],
            &stop,
            stage,
            iteration,
            (run.wall_s, run.steps_run),
        );
        Ok(Trial::Suspended(Box::new(Pending {
            traj: traj.clone(),
            signals: crate::ilc::Signals::from_samples(traj, &run.samples, stride),
            stride,
            at: run.samples.len(),
            files: run.files,
            id,
            steps: run.steps,
            stop: stop.step,
        })))
    }

    /// A whole run of a trial that [`Self::trial_resumable`] would have stopped against `bound_mm2`: logged as
    /// that stopped run (at the same grid step, with the same lower bound) and [`Trial::Rejected`] when it
    /// would have stopped, else its metrics ([`Trial::Done`]).
    pub(super) fn judge(
        &mut self,
        traj: &Trajectory,
        run: RunOutput,
        stage: Stage,
        iteration: usize,
        bound_mm2: f64,
    ) -> Result<Trial, StageError> {
        let m = &self.params.metrics;
        let sections = self.sections.as_deref();
        match StopScan::new(run.steps).scan(&run.samples, bound_mm2, m, sections) {
            Some(st) => {
                let cost = (run.wall_s, run.steps_run);
                self.log_stopped(&run.samples[..st.step], &st, stage, iteration, cost);
                Ok(Trial::Rejected {
                    samples: run.samples,
                    files: run.files,
                    stop: st.step,
                })
            }
            None => Ok(Trial::Done(Box::new(
                self.evaluate(traj, run, stage, iteration)?,
            ))),
        }
    }

    /// Run a [`Trial::Suspended`] trial to its end: its ILC signals and files, bit for bit those of its whole
    /// run.
    pub fn complete(&mut self, p: Pending) -> Result<(crate::ilc::Signals, RunFiles), StageError> {
        let dt = self.job.dt();
        let at = p.at;
        let mut setpoints = crate::plan::stream(&p.traj, dt)?;
        if at > 0 {
            setpoints.nth(at - 1);
        }
        let io = |(path, e): (PathBuf, std::io::Error)| io_err(&path, e);
        let mut sink = RunSink::resume(
            p.files,
            p.steps.saturating_sub(at),
            p.steps,
            self.params.record_every,
            self.job.spindle_speed(),
        )
        .map_err(io)?;
        self.cosim.restore(p.id)?;
        let ahead: Ahead = std::cell::RefCell::new(std::collections::VecDeque::with_capacity(512));
        run_piece(
            self.cosim,
            at,
            p.steps,
            dt,
            &mut setpoints,
            &ahead,
            &mut sink,
        )?;
        tracing::debug!(from = at, steps = p.steps, "stopped trial completed");
        self.summary.other_steps += p.steps - at;
        let (rest, files) = sink.finish().map_err(io)?;
        let mut signals = p.signals;
        signals.append(crate::ilc::Signals::from_samples_at(
            &p.traj, &rest, at, p.stride,
        ));
        Ok((signals, files))
    }

    /// Log a trial stopped at `stop` (its `samples` up to there) as one co-simulation of `stage` that took
    /// `cost` (wall time in s, steps co-simulated).
    fn log_stopped(
        &mut self,
        samples: &[ErrorSample],
        stop: &Stopped,
        stage: Stage,
        iteration: usize,
        cost: (f64, usize),
    ) {
        let m = &self.params.metrics;
        let passed = crate::sections::passed_stations(samples, m, self.sections.as_deref());
        let below = passed.iter().filter(|e| **e < m.threshold_m).count();
        let log = RunLog {
            stage,
            iteration,
            cord_error_um: crate::metrics::cord_error(samples).map_or(0.0, |p| p.error_m * 1e6),
            accumulated_error_mm2: stop.lower_bound_mm2,
            share_below_threshold: below as f64 / passed.len().max(1) as f64,
            wall_s: cost.0,
            steps_run: cost.1,
            stopped_at_mm: Some(stop.s_m * 1e3),
            joined_at_mm: None,
        };
        (self.on_run)(&log);
        self.summary.runs.push(log);
        self.summary.co_simulations += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::{ErrorSample, MetricsParams};
    use crate::sections::{accumulated_lower_bound, CutSection};
    use nalgebra::Vector3;

    /// Two passes with air between them, the error growing along each.
    fn samples(n: usize) -> Vec<ErrorSample> {
        (0..n)
            .map(|i| {
                let s = i as f64 * 2e-5;
                let in_cut = (s > 0.01 && s < 0.08) || (s > 0.1 && s < 0.18);
                let e = 1e-5 * (1.0 + (i as f64 * 0.01).sin().abs()) * (1.0 + s * 20.0);
                ErrorSample {
                    t: i as f64 * 1e-4,
                    s,
                    error: Vector3::new(e, -0.5 * e, 0.0),
                    in_cut,
                }
            })
            .collect()
    }

    /// Where checking every grid step stops a run, and the bound there.
    fn every_grid_step(
        x: &[ErrorSample],
        steps: usize,
        bound: f64,
        p: &MetricsParams,
        secs: Option<&[CutSection]>,
    ) -> Option<(usize, f64)> {
        let grid = (steps / PIECES).max(MIN_PIECE);
        (1..)
            .map(|m| m * grid)
            .take_while(|&k| k <= x.len() && k < steps)
            .map(|k| (k, accumulated_lower_bound(&x[..k], p, secs)))
            .find(|&(_, lb)| lb >= bound)
    }

    /// The scan by bisection stops where a check of every grid step stops, in one call or piece by piece,
    /// with the job's sections or the run's own cutting interval.
    #[test]
    fn stop_scan_finds_the_first_grid_step_over_the_bound() {
        let n = 10_000;
        let x = samples(n);
        let p = MetricsParams::default();
        let secs = [
            CutSection {
                run: (0.0, 0.09),
                stations: Some((0.012, 0.078)),
                lines: (1, 1),
                n: [None, None],
            },
            CutSection {
                run: (0.09, 0.2),
                stations: None,
                lines: (2, 2),
                n: [None, None],
            },
        ];
        for secs in [None, Some(&secs[..])] {
            let total = accumulated_lower_bound(&x, &p, secs);
            assert!(total > 0.0);
            for frac in [0.0, 0.1, 0.37, 0.5, 0.8, 0.99, 1.5] {
                let bound = frac * total;
                let want = every_grid_step(&x, n, bound, &p, secs);
                let got = StopScan::new(n).scan(&x, bound, &p, secs);
                assert_eq!(got.map(|s| (s.step, s.lower_bound_mm2)), want, "{frac}");
                // Piece by piece, as a run grows.
                let mut scan = StopScan::new(n);
                let stop = (1..=n / 700)
                    .map(|m| (m * 700).min(n))
                    .find_map(|k| scan.scan(&x[..k], bound, &p, secs));
                assert_eq!(
                    stop.map(|s| (s.step, s.lower_bound_mm2)),
                    want,
                    "pieces {frac}"
                );
                if let Some(s) = stop {
                    assert_eq!(s.s_m, x[s.step - 1].s);
                }
            }
        }
    }
}
