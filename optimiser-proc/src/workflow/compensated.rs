//! Stage 2 of the paper's Fig. 1: path compensation by iterative mirroring (the "path modification" step, its
//! ref. \[24\]) — each iteration moves the path nodes against the error of the previous run
//! ([`crate::compensation::mirror`]) and co-simulates again, until the accumulated error (Eq. 7) stops improving;
//! the best iterate is the compensated stage. The same loop, restricted to the troubled sections, re-compensates
//! the path inside every objective evaluation of the feedrate stage (§2.2, Fig. 2).

use ipc_types::Transport;
use job::Stage;

use nalgebra::Vector3;

use crate::compensation::{cut_range, mirror, mirror_in, CompensationMethod};
use crate::ilc::{self, Signals};
use crate::line_search::{self, LineSearch};

use crate::metrics::ErrorSample;

use super::runs::{Pending, Trial};
use super::{Simulated, StageError, Workflow};

/// Ridge of the norm-optimal update relative to the operator's mean squared column norm ([`crate::ilc`]).
const ILC_RHO: f64 = 1e-3;

/// Which trials of a line search may stop before their end ([`super::runs`]: as soon as the stations a trial
/// has passed already hold `best`'s accumulated error — the same decision as its whole run).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Shortcut {
    /// Every trial runs whole (its run is used whatever it gives).
    None,
    /// Every trial may stop, resumable ([`Workflow::trial_resumable`]): its rest is run only if its whole run
    /// is needed. A helper set's run is whole and judged the same way: the same trials, logs and results for
    /// any number of sets.
    Suspend,
    /// Every trial may stop or splice (only its metrics are used: the feedrate stage's re-compensation); no
    /// helper sets.
    All,
}

/// The shortest next step of the secant line search, as a fraction of the rejected one.
const SECANT_MIN: f64 = 0.125;

/// Most trials of one line search (α = 1 and two shorter steps, whichever rule).
const MAX_TRIALS: usize = 3;

/// The checkpoint ids of the stopped trials of one line search: this one less the trial's place in it.
const SUSPEND_ID: u64 = super::resim::LAZY_ID - 1;

/// What a line-search trial leaves for the identification: its whole run, or a stopped trial to complete.
enum Tried<'a> {
    /// Its trajectory and samples.
    Whole(&'a trajectory::Trajectory, &'a [ErrorSample]),
    /// Stopped, resumable.
    Pending(Box<Pending>),
}

/// A run's signals for the identification, or the stopped trial they will come from.
enum RunSignals {
    Ready(Signals),
    Pending(Box<Pending>),
}

impl<T: Transport> Workflow<'_, T> {
    /// Mirroring iterations from `start` (already simulated); returns the best iterate. `sections`, when given,
    /// restricts the node updates to those s-ranges. Each iterate's records go to `run_<stage>_<it>.csv`.
    pub(super) fn compensate_from(
        &mut self,
        start: Simulated,
        stage: Stage,
        max_iterations: usize,
        sections: Option<&[(f64, f64)]>,
    ) -> Result<Simulated, StageError> {
        let p = self.params.compensation;
        let mut best = start;
        let mut last_recs = best.samples.clone();
        let mut traj = best.trajectory.clone();
        let stride = ilc::stride(self.job.dt());
        for it in 1..=max_iterations {
            match (sections, &self.ilc_model) {
                // The ILC's model from the compensation stage (time-invariant: valid on another profile).
                (Some(sec), Some(fir)) if p.method == CompensationMethod::Ilc => {
                    let base: Vec<Vector3<f64>> = traj.path.node_displacements().to_vec();
                    let step = ilc::update(&traj, &last_recs, stride, fir, sec, ILC_RHO);
                    let step = fir.masked(&step, &vec![Vector3::zeros(); step.len()]);
                    ilc::apply(&mut traj, &base, &step, 1.0)?;
                }
                (Some(sec), _) => mirror_in(&mut traj, &last_recs, &p, sec)?,
                (None, _) => mirror(&mut traj, &last_recs, &p)?,
            }
            let sim = self.simulate(&traj, stage, it)?;
            self.keep_run(&sim.files, &format!("run_{}_{it:02}.csv", stage.name()))?;
            let improved = sim.metrics.accumulated_error_mm2
                < best.metrics.accumulated_error_mm2 * (1.0 - p.min_improvement);
            let better = sim.metrics.accumulated_error_mm2 < best.metrics.accumulated_error_mm2;
            last_recs = sim.samples.clone();
            if better {
                best = sim;
            }
            if !improved {
                break;
            }
        }
        Ok(best)
    }

    /// ILC iterations from `start` (already simulated) over the nodes of `ranges` (the run's cutting interval
    /// widened by the cut margin when `None`): each iteration tries δ + αΔδ with α = 1, ½, ¼ and keeps the first
    /// that lowers the accumulated error; Δδ is the norm-optimal step of the model identified from all runs so
    /// far, or the mirroring step before a model exists and on the axes it does not explain ([`crate::ilc`]).
    /// At most `max_iterations` accepted iterations and twice as many co-simulations. A model's trials stop as
    /// soon as they cannot be accepted and are completed only when their whole run is needed ([`Shortcut`]):
    /// the same results as whole runs, bit for bit.
    pub(super) fn compensate_ilc(
        &mut self,
        start: Simulated,
        stage: Stage,
        max_iterations: usize,
        ranges: Option<&[(f64, f64)]>,
    ) -> Result<Simulated, StageError> {
        let p = self.params.compensation;
        let ranges: Vec<(f64, f64)> = match ranges {
            Some(r) => r.to_vec(),
            None => cut_range(&start.samples)
                .map(|(a, b)| vec![(a - p.cut_margin, b + p.cut_margin)])
                .unwrap_or_default(),
        };
        if ranges.is_empty() {
            return Ok(start);
        }
        let stride = ilc::stride(self.job.dt());
        let n_taps = (ilc::MODEL_S / ilc::SAMPLE_S).round() as usize;
        let mut runs = vec![RunSignals::Ready(Signals::from_samples(
            &start.trajectory,
            &start.samples,
            stride,
        ))];
        let mut best = start;
        let (mut accepted, mut sims) = (0, 0);
        let budget = 2 * max_iterations;
        while accepted < max_iterations && sims < budget {
            let fir = ilc::identify(&self.ready(&mut runs)?, n_taps);
            let base: Vec<Vector3<f64>> = best.trajectory.path.node_displacements().to_vec();
            let mut mirrored = best.trajectory.clone();
            mirror_in(&mut mirrored, &best.samples, &p, &ranges)?;
            let mirror_step: Vec<Vector3<f64>> = mirrored
                .path
                .node_displacements()
                .iter()
                .zip(&base)
                .map(|(a, b)| a - b)
                .collect();
            let fir = fir.filter(ilc::Fir::usable);
            let from_model = fir.is_some();
            let step = match &fir {
                Some(f) => f.masked(
                    &ilc::update(&best.trajectory, &best.samples, stride, f, &ranges, ILC_RHO),
                    &mirror_step,
                ),
                None => mirror_step,
            };
            let before = best.metrics.accumulated_error_mm2;
            // A model's trials stop as soon as they cannot be accepted, resumable: the identification takes
            // the whole of every run, so a stopped trial is completed when a later one is accepted (or the
            // feedrate stage needs the model); if none is, nothing uses their rest. A failed mirroring step is
            // run whole: a model is identified from it first.
            let shortcut = if from_model {
                Shortcut::Suspend
            } else {
                Shortcut::None
            };
            let found = self.line_search(
                &best,
                &base,
                &step,
                stage,
                !from_model,
                shortcut,
                &mut sims,
                budget,
                |t| {
                    runs.push(match t {
                        Tried::Whole(traj, samples) => {
                            RunSignals::Ready(Signals::from_samples(traj, samples, stride))
                        }
                        Tried::Pending(p) => RunSignals::Pending(p),
                    });
                },
            )?;
            let improved = found.is_some();
            if let Some(sim) = found {
                best = sim;
            }
            if improved {
                accepted += 1;
                if best.metrics.accumulated_error_mm2 > before * (1.0 - p.min_improvement) {
                    break;
                }
            } else if from_model {
                break;
            }
        }
        // (The stopped trials are completed only when the feedrate stage will use the model.)
        self.ilc_model = if self.model_needed(&best)? {
            ilc::identify(&self.ready(&mut runs)?, n_taps).filter(ilc::Fir::usable)
        } else {
            None
        };
        Ok(best)
    }

    /// The pairs of consecutive runs of `runs` for the identification, every stopped trial among them run to
    /// its end first ([`Workflow::complete`]: bit for bit its whole run).
    fn ready<'r>(
        &mut self,
        runs: &'r mut [RunSignals],
    ) -> Result<Vec<(&'r Signals, &'r Signals)>, StageError> {
        for r in runs
            .iter_mut()
            .filter(|r| matches!(r, RunSignals::Pending(_)))
        {
            let empty = Signals {
                s: Vec::new(),
                u: Default::default(),
                y: Default::default(),
            };
            if let RunSignals::Pending(p) = std::mem::replace(r, RunSignals::Ready(empty)) {
                *r = RunSignals::Ready(self.complete(*p)?.0);
            }
        }
        let ready: Vec<&Signals> = runs
            .iter()
            .filter_map(|r| match r {
                RunSignals::Ready(s) => Some(s),
                RunSignals::Pending(_) => None,
            })
            .collect();
        Ok(ready.windows(2).map(|w| (w[0], w[1])).collect())
    }

    /// The line search of an ILC iteration: δ = `base` + α·`step` from `best`'s trajectory at α = 1, ½, ¼ (only
    /// α = 1 when `once`), each co-simulated as iteration `sims` + 1 of `stage` (its CSV kept) and passed to
    /// `tried` (its trajectory and samples), until one lowers `best`'s accumulated error or `sims` reaches
    /// `budget`. That run, or `None`. What may stop before its end: [`Shortcut`].
    #[allow(clippy::too_many_arguments)]
    fn line_search(
        &mut self,
        best: &Simulated,
        base: &[Vector3<f64>],
        step: &[Vector3<f64>],
        stage: Stage,
        once: bool,
        shortcut: Shortcut,
        sims: &mut usize,
        budget: usize,
        mut tried: impl FnMut(Tried<'_>),
    ) -> Result<Option<Simulated>, StageError> {
        let before = best.metrics.accumulated_error_mm2;
        let secant = !once && self.params.compensation.line_search == LineSearch::Secant;
        // Secant: each next α comes from the rejected trial before it ([`crate::line_search`]).
        let mut alphas: Vec<f64> = if once || secant {
            vec![1.0]
        } else {
            vec![1.0, 0.5, 0.25]
        };
        let stride = ilc::stride(self.job.dt());
        let mut best_signals: Option<Signals> = None;
        let all = shortcut == Shortcut::All;
        // With helper sets, the trials of a halving line search that runs them whole go several at a time
        // ([`super::sets`]); their results are taken in the order below, the ones never reached dropped. (A
        // secant step waits for the trial before it.)
        let helpers = match &self.helpers {
            Some(h) if !all && !secant => h.speculate(),
            _ => 0,
        };
        let mut next = 0;
        while next < alphas.len() && *sims < budget {
            let k = (alphas.len() - next).min(budget - *sims).min(1 + helpers);
            let mut trajs = Vec::with_capacity(k);
            for alpha in &alphas[next..next + k] {
                let mut traj = best.trajectory.clone();
                ilc::apply(&mut traj, base, step, *alpha)?;
                trajs.push(traj);
            }
            next += k;
            for (h, traj) in trajs.iter().enumerate().skip(1) {
                self.submit(h - 1, traj)?;
            }
            self.cosim.set_shared(k > 1);
            let first = match shortcut {
                Shortcut::Suspend => {
                    let id = SUSPEND_ID - (next - k) as u64;
                    self.trial_resumable(&trajs[0], stage, *sims + 1, before, id, stride)
                }
                _ => self.trial(&trajs[0], stage, *sims + 1, all.then_some(before), all),
            };
            self.cosim.set_shared(false);
            // (On a failure the helpers still running are cancelled with the workflow.)
            let mut first = Some(first?);
            for (j, traj) in trajs.iter().enumerate() {
                *sims += 1;
                let name = format!("run_{}_{:02}.csv", stage.name(), *sims);
                let trial = match first.take() {
                    Some(t) => t,
                    // A helper's run is whole: judged as the first set would have stopped it.
                    None => {
                        let run = self.collect(j - 1)?;
                        match shortcut {
                            Shortcut::Suspend => self.judge(traj, run, stage, *sims, before)?,
                            _ => Trial::Done(Box::new(self.evaluate(traj, run, stage, *sims)?)),
                        }
                    }
                };
                // (What the α = 1 step of a search of several steps gave decides the next search's helpers.)
                let rejected = match &trial {
                    Trial::Done(sim) => sim.metrics.accumulated_error_mm2 >= before,
                    _ => true,
                };
                let alpha1 = j == 0 && next == k && !once && !all;
                if let (Some(h), true) = (&mut self.helpers, alpha1) {
                    h.last_rejected_first = rejected;
                }
                if secant && rejected && alphas.len() < MAX_TRIALS {
                    let alpha = alphas[next - k + j];
                    let y0 = best_signals.get_or_insert_with(|| {
                        Signals::from_samples(&best.trajectory, &best.samples, stride)
                    });
                    alphas.push(alpha * self.secant_fraction(y0, traj, &trial, alpha, stride));
                }
                match trial {
                    Trial::Done(sim) => {
                        self.keep_run(&sim.files, &name)?;
                        tried(Tried::Whole(traj, &sim.samples));
                        if sim.metrics.accumulated_error_mm2 < before {
                            // The trials after this one are never reached.
                            for h in j..k - 1 {
                                self.cancel(h)?;
                            }
                            return Ok(Some(*sim));
                        }
                    }
                    Trial::Stopped { samples, files } => {
                        self.keep_run(&files, &name)?;
                        tried(Tried::Whole(traj, &samples));
                    }
                    // (Known to be rejected before its end: no CSV kept, whichever set ran it.)
                    Trial::Suspended(p) => tried(Tried::Pending(p)),
                    Trial::Rejected { samples, .. } => tried(Tried::Whole(traj, &samples)),
                }
            }
        }
        Ok(None)
    }

    /// The secant line search's next step after the rejected `trial` of α = `alpha` from the best run (its
    /// signals `y0`, every `stride`-th step), as a fraction of `alpha` ([`crate::line_search`]): the linear
    /// model's minimum, between ⅛ and ½; ½ where there is none (a trial that went far from linear: the search
    /// goes on as halving does).
    fn secant_fraction(
        &self,
        y0: &Signals,
        traj: &trajectory::Trajectory,
        trial: &Trial,
        alpha: f64,
        stride: usize,
    ) -> f64 {
        // (Up to where the trial stops: the same samples whether it ran in pieces, whole with `--full-runs` or
        // on a helper set.)
        let yt = match trial {
            Trial::Done(sim) => Signals::from_samples(traj, &sim.samples, stride),
            Trial::Stopped { samples, .. } => Signals::from_samples(traj, samples, stride),
            Trial::Rejected { samples, stop, .. } => {
                Signals::from_samples(traj, &samples[..*stop], stride)
            }
            Trial::Suspended(p) => {
                let mut y = p.signals().clone();
                y.truncate(p.stop_step().div_ceil(stride));
                y
            }
        };
        let p = line_search::predict(y0, &yt, self.station_range);
        tracing::debug!(
            "line search: α = {alpha} rejected; the secant predicts {}",
            p.map_or("nothing".into(), |p| format!(
                "α = {:.4} ({:.2} % lower)",
                alpha * p.fraction,
                100.0 * p.gain
            ))
        );
        p.map_or(0.5, |p| p.fraction.clamp(SECANT_MIN, 0.5))
    }

    /// Re-compensation inside one objective evaluation of the feedrate stage (paper §2.2, Fig. 2) with the ILC
    /// model identified by the compensation stage: only the nodes inside `nodes` (s-ranges, m) move, the error is
    /// observed over `observe` (the cutting sections' stations: a node moved in a section also changes the
    /// response after it, [`ilc::update_observed`]), and each step is tried at α = 1, ½, ¼ until the accumulated
    /// error decreases (as the compensation stage does). At most `max_iterations` accepted steps and twice as
    /// many co-simulations; the best run is returned (`start` when no step helps).
    pub(super) fn recompensate_ilc(
        &mut self,
        start: Simulated,
        stage: Stage,
        max_iterations: usize,
        nodes: &[(f64, f64)],
        observe: &[(f64, f64)],
        fir: &ilc::Fir,
    ) -> Result<Simulated, StageError> {
        let p = self.params.compensation;
        let stride = ilc::stride(self.job.dt());
        let mut best = start;
        let (mut accepted, mut sims) = (0, 0);
        let budget = 2 * max_iterations;
        while accepted < max_iterations && sims < budget {
            let base: Vec<Vector3<f64>> = best.trajectory.path.node_displacements().to_vec();
            let step = ilc::update_observed(
                &best.trajectory,
                &best.samples,
                stride,
                fir,
                nodes,
                observe,
                ILC_RHO,
            );
            let step = fir.masked(&step, &vec![Vector3::zeros(); step.len()]);
            let before = best.metrics.accumulated_error_mm2;
            match self.line_search(
                &best,
                &base,
                &step,
                stage,
                false,
                Shortcut::All,
                &mut sims,
                budget,
                |_| {},
            )? {
                Some(sim) => best = sim,
                None => break,
            }
            accepted += 1;
            if best.metrics.accumulated_error_mm2 > before * (1.0 - p.min_improvement) {
                break;
            }
        }
        Ok(best)
    }

    /// The s-ranges whose nodes the mirroring moves in a program of several passes: each cutting section's
    /// stations widened by the compensation's cut margin, never beyond its pass (the rapids and the air moves
    /// keep their nominal nodes). `None` for a single pass: the nodes near the run's cutting interval.
    fn compensation_ranges(&self, traj: &trajectory::Trajectory) -> Option<Vec<(f64, f64)>> {
        if traj.path.feed_runs().len() < 2 {
            return None;
        }
        let m = self.params.compensation.cut_margin;
        let secs = self.sections.as_ref()?;
        Some(
            secs.iter()
                .map(|c| {
                    let (a, b) = c.stations.unwrap_or(c.run);
                    ((a - m).max(c.run.0), (b + m).min(c.run.1))
                })
                .collect(),
        )
    }

    /// Stage 2: path compensation by mirroring, from the initial run. (Taken by value: its samples are freed
    /// once a better iterate replaces it, unless a splice may still need them, [`super::resim::Reference`].)
    pub fn compensated(&mut self, initial: Simulated) -> Result<Simulated, StageError> {
        let n = self.params.compensation.max_iterations;
        let ranges = self.compensation_ranges(&initial.trajectory);
        let first_run = self.summary.runs.len();
        let (a0, c0) = (
            initial.metrics.accumulated_error_mm2,
            initial.metrics.cord_error_um,
        );
        let best = match self.params.compensation.method {
            CompensationMethod::Mirror => {
                self.compensate_from(initial, Stage::Compensated, n, ranges.as_deref())?
            }
            CompensationMethod::Ilc => {
                // Its runs never splice: the reference keeps only what a restart copies.
                if let Some(r) = &mut self.reference {
                    r.trim();
                }
                self.compensate_ilc(initial, Stage::Compensated, n, ranges.as_deref())?
            }
        };
        let tried: Vec<(usize, f64, f64, Option<f64>)> = self.summary.runs[first_run..]
            .iter()
            .map(|r| {
                (
                    r.iteration,
                    r.accumulated_error_mm2,
                    r.cord_error_um,
                    r.stopped_at_mm,
                )
            })
            .collect();
        let list = tried
            .iter()
            .map(|(k, a, c, stop)| match stop {
                None => format!("#{k} {a:.5} mm² / {c:.1} µm"),
                Some(at) => format!("#{k} ≥ {a:.5} mm², stopped at s = {at:.1} mm"),
            })
            .collect::<Vec<_>>()
            .join(", ");
        if n == 0 {
            self.set_status(
                Stage::Compensated,
                "nothing to do",
                "compensation.max_iterations = 0: the initial path is kept".into(),
            );
        } else if best.metrics.accumulated_error_mm2 < a0 {
            let k = tried
                .iter()
                .find(|(_, a, _, stop)| stop.is_none() && *a == best.metrics.accumulated_error_mm2)
                .map_or(0, |t| t.0);
            self.set_status(
                Stage::Compensated,
                "improved",
                format!(
                    "{}{}: best iterate #{k}: accumulated error {a0:.5} → {:.5} mm², cord {c0:.1} → {:.1} µm (iterations: {list})",
                    self.params.compensation.method.name(),
                    match (self.params.compensation.method, self.params.compensation.line_search) {
                        (CompensationMethod::Ilc, LineSearch::Secant) => " (secant line search)",
                        _ => "",
                    },
                    best.metrics.accumulated_error_mm2,
                    best.metrics.cord_error_um
                ),
            );
        } else {
            self.set_status(
                Stage::Compensated,
                "no improvement",
                match self.params.compensation.method {
                    CompensationMethod::Mirror => format!(
                        "no mirroring iteration lowered the accumulated error of the initial run ({a0:.5} mm², \
                         cord {c0:.1} µm; iterations: {list}): the initial path is kept (a possible cause: an \
                         error dominated by the robot's vibration rather than its static deflection, which \
                         mirroring does not correct; try --compensation ilc)"
                    ),
                    CompensationMethod::Ilc => format!(
                        "no ILC step (mirroring first, then the identified model, each with a line search) \
                         lowered the accumulated error of the initial run ({a0:.5} mm², cord {c0:.1} µm; \
                         co-simulations: {list}): the initial path is kept"
                    ),
                },
            );
        }
        self.finish_stage(Stage::Compensated, &best)?;
        Ok(best)
    }
}
