//! Stage 1 of the paper's Fig. 1: the initial run — the CAM trajectory as is, co-simulated once. Its records
//! give the reference error of every gain (Table 2) and the start of the path compensation. The common station
//! range of the accumulated error (Eq. 7) of every run is fixed here: the nominal engagement that cutter-proc
//! reported in the handshake, and the cutting sections (the machining passes with material, [`crate::sections`]):
//! in a program of several passes, the extent of each pass the initial run actually cut.

use ipc_types::Transport;
use job::Stage;
use nalgebra::Vector3;
use trajectory::Trajectory;

use crate::sections::{narrow_to_cut, nominal_sections};

use super::runs::RunPlan;
use super::{resim, Simulated, StageError, Workflow};

/// How far before the nominal engagement less the cut margin the first node a compensation moves may lie (m
/// of s): the deflected tool may meet the stock a little before its nominal engagement.
const ENTRY_SLACK: f64 = 0.5e-3;

/// The first step whose setpoint changes when the nodes of `traj` at s ≥ `s_from` (m) move: where the spline
/// segments those nodes shape begin (a displacement of each on every axis, [`resim::first_difference`]).
/// `None` when no node lies there.
fn first_shaped(traj: &Trajectory, s_from: f64, dt: f64) -> Result<Option<usize>, StageError> {
    let path = &traj.path;
    if !path.node_abscissae().iter().any(|s| *s >= s_from) {
        return Ok(None);
    }
    let moved: Vec<Vector3<f64>> = path
        .node_abscissae()
        .iter()
        .zip(path.node_displacements())
        .map(|(s, d)| if *s >= s_from { d.add_scalar(1e-6) } else { *d })
        .collect();
    let mut other = traj.clone();
    other.path.set_node_displacements(&moved)?;
    resim::first_difference(traj, &other, dt)
}

impl<T: Transport> Workflow<'_, T> {
    /// Stage 1: the trajectory as the CAM gave it. Fixes the common station range to the nominal engagement
    /// of `traj` (the tool meeting the initial stock) for this and every later run.
    pub fn initial(&mut self, traj: &Trajectory) -> Result<Simulated, StageError> {
        self.station_range = self.cosim.engagement().map(|e| (e[0], e[1]));
        self.summary.station_range_mm = self.station_range.map(|(a, b)| [a * 1e3, b * 1e3]);
        let nominal = nominal_sections(&traj.path, self.station_range, self.job.program.as_ref());
        // A checkpoint at the first setpoint that the first node a compensation may move shapes (the nominal
        // engagement less the cut margin and a slack): the later runs whose setpoints begin as this one's start
        // there ([`resim`]).
        let save = match self.station_range {
            Some((s_in, _)) => {
                let target = s_in - self.params.compensation.cut_margin - ENTRY_SLACK;
                // (Not worth a checkpoint within the first steps.)
                match first_shaped(traj, target, self.job.dt())? {
                    Some(k) if k >= super::runs::LAZY_MIN => vec![(k, 1)],
                    _ => Vec::new(),
                }
            }
            None => Vec::new(),
        };
        let plan = RunPlan {
            stop_at_mm2: None,
            save: save.clone(),
            splice: false,
            suspend: None,
        };
        let run = self.run_once(traj, &plan)?;
        self.summary.program_steps = run.steps;
        if nominal.len() > 1 {
            // Several passes: keep where the initial run cut (the stock carries over from pass to pass).
            let (kept, air) = narrow_to_cut(&nominal, &run.samples);
            if kept.is_empty() {
                return Err(StageError::Metrics {
                    stage: Stage::Initial,
                    source: crate::metrics::MetricsError::NoCuttingInterval,
                });
            }
            for a in &air {
                tracing::warn!(
                    "program lines {}–{}: the pass cuts no material in the initial run (air pass): not a \
                     cutting section",
                    a.lines.0,
                    a.lines.1
                );
            }
            self.summary.air_passes = air.iter().map(|a| [a.lines.0, a.lines.1]).collect();
            self.sections = Some(kept);
        } else {
            self.sections = Some(nominal);
        }
        let sim = self.evaluate(traj, run, Stage::Initial, 0)?;
        self.reference = None;
        if self.params.checkpoints && self.cosim.checkpoints() && !save.is_empty() {
            self.reference = Some(resim::Reference {
                total: sim.samples.len(),
                sim: sim.clone(),
                steps: save.iter().map(|(k, _)| *k).collect(),
                lazy: None,
            });
        }
        let n = sim.metrics.sections.len();
        self.set_status(
            Stage::Initial,
            "done",
            format!(
                "the program as given, {} cutting section{}{}",
                n,
                if n == 1 { "" } else { "s" },
                match self.summary.air_passes.len() {
                    0 => String::new(),
                    k => format!(", {k} air pass{}", if k == 1 { "" } else { "es" }),
                }
            ),
        );
        self.finish_stage(Stage::Initial, &sim)?;
        Ok(sim)
    }
}
