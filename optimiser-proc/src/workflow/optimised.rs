//! Stage 3 of the paper's Fig. 1: feedrate optimisation in the troubled areas (§2.2, Fig. 2). The error of the
//! compensated run is moving-averaged and the path sections where it stays above the threshold are the troubled
//! areas ([`crate::feedrate::troubled`]); each gets one local LSPB speed level (an overlay of the profile,
//! Eq. 5), chosen by a bounded Nelder–Mead search ([`crate::feedrate::simplex`]) on the accumulated error
//! (Eq. 7) after re-compensating the sections at every evaluation — optionally weighted by the cycle time.
//! With the ILC compensation the re-compensation takes ILC steps with the compensation stage's identified model
//! on the nodes of the sections (± `recompensation_margin`), the error observed over the whole cutting section
//! (what a node moved in a section changes after it counts), each with a line search
//! (`Workflow::recompensate_ilc`); with mirroring it mirrors inside the sections.

use ipc_types::Transport;
use job::Stage;

use crate::feedrate::{
    centred_moving_average, minimise, troubled_sections, FeedrateError, NelderMeadParams,
    OptimiseError, TroubledAreaParams, TroubledSection,
};

use crate::compensation::CompensationMethod;

use super::summary::FeedrateReport;
use super::{Simulated, StageError, Workflow};

/// Feedrate stage settings (paper §2.2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedrateParams {
    /// Moving-average window of ‖e‖ in trajectory time (s). Default 0.1 (the paper's "50 to 300" studied range).
    pub window: f64,
    /// Troubled-area detection (threshold, padding, merging).
    pub troubled: TroubledAreaParams,
    /// Feed bounds as fractions of the nominal feed. Default [0.5, 1.5].
    pub bounds: [f64; 2],
    /// Re-compensation iterations inside each objective evaluation (paper Fig. 2): with the ILC (the default
    /// compensation) accepted ILC steps, each with its line search, with mirroring mirroring iterations. Default 2.
    pub recompensation_iterations: usize,
    /// Margin on both sides of each troubled section inside which the ILC re-compensation moves the nodes (m).
    /// Default 2e-3 (two node spacings).
    pub recompensation_margin: f64,
    /// Nelder–Mead settings (evaluation budget default 16).
    pub nelder_mead: NelderMeadParams,
    /// Weight w of the cycle time in the objective (–), default 0 as in the paper:
    /// f = e_acc · (1 + w · (T / T_compensated − 1)), T the cycle time of the evaluated trajectory.
    pub cycle_time_weight: f64,
}

impl Default for FeedrateParams {
    fn default() -> Self {
        let nelder_mead = NelderMeadParams {
            max_evaluations: 16,
            ..Default::default()
        };
        Self {
            window: 0.1,
            troubled: Default::default(),
            bounds: [0.5, 1.5],
            recompensation_iterations: 2,
            recompensation_margin: 2e-3,
            nelder_mead,
            cycle_time_weight: 0.0,
        }
    }
}

/// The ranges the troubled areas were looked for in (s, m) and the troubled areas found.
type Troubled = (Vec<(f64, f64)>, Vec<TroubledSection>);

impl<T: Transport> Workflow<'_, T> {
    /// The troubled areas of `compensated` (paper §2.2: where the moving-averaged error exceeds the threshold,
    /// inside the cutting sections and off the profile's transitions), with the ranges they were looked for in
    /// (each cutting section's stations, else the run's cutting range).
    pub(super) fn troubled(
        &self,
        compensated: &Simulated,
        fp: &FeedrateParams,
    ) -> Result<Troubled, StageError> {
        let recs = &compensated.samples;
        let t: Vec<f64> = recs.iter().map(|r| r.t).collect();
        let s: Vec<f64> = recs.iter().map(|r| r.s).collect();
        let e: Vec<f64> = recs.iter().map(|r| r.error().norm()).collect();
        let fe = |e: FeedrateError| StageError::Feedrate(e.to_string());
        let avg = centred_moving_average(&t, &e, fp.window).map_err(fe)?;
        // Sections only where the tool meets the stock (each cutting section's stations — the nominal
        // engagement inside each pass — else the compensated run's cutting range) and where the speed profile
        // has left the start ramp of the pass and not begun its stop ramp: an overlay cannot overlap those
        // transitions.
        let ranges: Vec<(f64, f64)> = match &self.sections {
            Some(secs) if !secs.is_empty() => secs
                .iter()
                .map(|c| {
                    c.stations
                        .or_else(|| {
                            let i = recs.partition_point(|r| r.s < c.run.0);
                            let j = recs.partition_point(|r| r.s <= c.run.1);
                            crate::compensation::cut_range(&recs[i..j.max(i)])
                        })
                        .unwrap_or((0.0, 0.0))
                })
                .collect(),
            _ => vec![self
                .station_range
                .or_else(|| crate::compensation::cut_range(recs))
                .unwrap_or((0.0, 0.0))],
        };
        // An overlay holds a plateau: take the parts of each range free of every transition of the profile
        // (the start and stop ramps of each pass, the stops inside it, the programmed feed changes).
        let tr = compensated.trajectory.profile.transitions();
        let mut sections = Vec::new();
        for &(a, b) in &ranges {
            let mut lo = a;
            for t in tr.iter().filter(|t| t.s_end > a && t.s_start < b) {
                if t.s_start > lo {
                    sections.extend(
                        troubled_sections(&s, &avg, [lo, t.s_start], &fp.troubled).map_err(fe)?,
                    );
                }
                lo = lo.max(t.s_end);
            }
            if lo < b {
                sections.extend(troubled_sections(&s, &avg, [lo, b], &fp.troubled).map_err(fe)?);
            }
        }
        Ok((ranges, sections))
    }

    /// Whether the feedrate stage will use the ILC model of the compensation stage when `best` ends that
    /// stage: when it runs ([`super::WorkflowParams::optimise`]) and one of its planned runs ([`Workflow::feedrate`])
    /// finds a troubled area on `best`. Without a plan, it may.
    pub(super) fn model_needed(&self, best: &Simulated) -> Result<bool, StageError> {
        if !self.params.optimise {
            return Ok(false);
        }
        if self.feedrate.is_empty() {
            return Ok(true);
        }
        for fp in &self.feedrate {
            if !self.troubled(best, fp)?.1.is_empty() {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// Stage 3: local LSPB levels on the troubled areas of the compensated run, chosen by bounded Nelder–Mead on
    /// the accumulated error after re-compensating the sections at each evaluation (paper Fig. 2). The report
    /// goes to `summary.feedrate`.
    pub fn optimised(
        &mut self,
        compensated: &Simulated,
        fp: &FeedrateParams,
    ) -> Result<Simulated, StageError> {
        let (ranges, sections) = self.troubled(compensated, fp)?;
        let v = self.job.feed_rate();
        let mut report = FeedrateReport {
            sections: sections
                .iter()
                .map(|x| (x.s_a * 1e3, x.s_b * 1e3, x.peak_error * 1e6))
                .collect(),
            levels_mm_s: Vec::new(),
            evaluations: Vec::new(),
            infeasible: 0,
            stop: String::new(),
            at_nominal_feed: None,
        };
        if sections.is_empty() {
            report.stop =
                "no troubled area: the moving-averaged error stays below the threshold".into();
            self.summary.feedrate = Some(report);
            self.set_status(
                Stage::Optimised,
                "nothing to do",
                format!(
                    "no troubled area: the moving-averaged error stays below {:.0} µm in every cutting section",
                    fp.troubled.threshold * 1e6
                ),
            );
            let sim = compensated.clone();
            self.finish_stage(Stage::Optimised, &sim)?;
            return Ok(sim);
        }
        let secs: Vec<(f64, f64)> = sections.iter().map(|x| (x.s_a, x.s_b)).collect();
        let n = secs.len();
        // The nodes the ILC re-compensation moves: each section and a margin on both sides, where an outside
        // overlay puts its blends and where the robot's lag carries the change of force.
        let widened: Vec<(f64, f64)> = secs
            .iter()
            .map(|(a, b)| (a - fp.recompensation_margin, b + fp.recompensation_margin))
            .collect();
        // Checkpoints of the compensated run a little before each troubled area and its margin: no evaluation
        // changes a setpoint earlier, so each re-simulates from there ([`super::resim`]).
        let at: Vec<usize> = widened
            .iter()
            .map(|(a, _)| {
                compensated
                    .samples
                    .partition_point(|r| r.s < a - super::resim::LEAD)
            })
            .collect();
        self.set_reference(compensated, &at)?;
        let lo = vec![fp.bounds[0] * v; n];
        let hi = vec![fp.bounds[1] * v; n];
        let x0 = vec![v; n];
        let penalty = compensated.metrics.accumulated_error_mm2 * 1e3 + 1.0;
        let mut best: Option<(f64, Simulated)> = None;
        let result = minimise(
            |levels: &[f64]| -> Result<(f64, f64), StageError> {
                let mut traj = compensated.trajectory.clone();
                // The level inside its section when both blends fit there, else held over the whole section
                // with its blends outside it (a short troubled area, e.g. the tool entry).
                let prof = &compensated.trajectory.profile;
                let overlays: Vec<trajectory::Overlay> = secs
                    .iter()
                    .zip(levels)
                    .map(|((sa, sb), l)| {
                        if prof.feasible_level(*sa, *sb, *l) == *l {
                            trajectory::Overlay::inside(*sa, *sb, *l)
                        } else {
                            trajectory::Overlay::outside(*sa, *sb, *l)
                        }
                    })
                    .collect();
                if traj.set_overlays(&overlays).is_err() {
                    // Section too short for the blends to this level: infeasible point.
                    return Ok((penalty, f64::NAN));
                }
                let k = self.summary.runs.len();
                let first = self.simulate(&traj, Stage::Optimised, k)?;
                let sim = match self.ilc_model.clone() {
                    Some(fir) if self.params.compensation.method == CompensationMethod::Ilc => self
                        .recompensate_ilc(
                            first,
                            Stage::Optimised,
                            fp.recompensation_iterations,
                            &widened,
                            &ranges,
                            &fir,
                        )?,
                    _ => self.compensate_from(
                        first,
                        Stage::Optimised,
                        fp.recompensation_iterations,
                        Some(&secs),
                    )?,
                };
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
        self.reference = None;
        let res = match result {
            Ok(r) => r,
            Err(OptimiseError::Objective { error, .. }) => return Err(error),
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
        // An infeasible level set is logged with the penalty as its value and NaN as its cord error.
        let feasible = |ev: &&crate::feedrate::Evaluation<f64>| ev.extra.is_finite();
        report.evaluations = res
            .log
            .iter()
            .map(|ev| {
                (
                    ev.x.iter().map(|x| x * 1e3).collect(),
                    feasible(&ev).then_some(ev.f),
                    ev.extra,
                )
            })
            .collect();
        report.infeasible = res.log.iter().filter(|ev| !feasible(ev)).count();
        report.stop = format!("{:?} after {} evaluations", res.stop, res.evaluations);
        let infeasible = report.infeasible;
        let evaluations = res.log.len();
        self.summary.feedrate = Some(report);
        // The compensated trajectory's objective is its accumulated error (cycle-time ratio 1).
        let a0 = compensated.metrics.accumulated_error_mm2;
        let f_best = best.as_ref().map_or(f64::INFINITY, |(f, _)| *f);
        let mut sim = best.map(|(_, s)| s).unwrap_or_else(|| compensated.clone());
        let a1 = sim.metrics.accumulated_error_mm2;
        let infeasible_note = match infeasible {
            0 => String::new(),
            k => format!(
                "; {k} of {evaluations} evaluations infeasible (the blends to those levels do not fit their \
                 troubled sections)"
            ),
        };
        if infeasible == evaluations {
            self.set_status(
                Stage::Optimised,
                "no improvement",
                format!(
                    "every evaluated level set was infeasible{infeasible_note}: the compensated trajectory is kept"
                ),
            );
        } else if f_best < a0 {
            self.set_status(
                Stage::Optimised,
                "improved",
                format!(
                    "{n} troubled area{}: accumulated error {a0:.5} → {a1:.5} mm², cord {:.1} → {:.1} µm, cycle \
                     {:.3} → {:.3} s{infeasible_note}",
                    if n == 1 { "" } else { "s" },
                    compensated.metrics.cord_error_um,
                    sim.metrics.cord_error_um,
                    compensated.metrics.cycle_time_s,
                    sim.metrics.cycle_time_s
                ),
            );
        } else {
            self.set_status(
                Stage::Optimised,
                "no improvement",
                format!(
                    "{n} troubled area{}: no level set lowered the objective below the compensated stage's \
                     accumulated error ({a0:.5} mm²; best {f_best:.5}, its accumulated error {a1:.5} mm²)\
                     {infeasible_note}: the compensated trajectory is kept",
                    if n == 1 { "" } else { "s" }
                ),
            );
            sim = compensated.clone();
        }
        self.finish_stage(Stage::Optimised, &sim)?;
        Ok(sim)
    }
}
