//! Stage 2 of the paper's Fig. 1: path compensation by iterative mirroring (the "path modification" step, its
//! ref. \[24\]) — each iteration moves the path nodes against the error of the previous run
//! ([`crate::compensation::mirror`]) and co-simulates again, until the accumulated error (Eq. 7) stops improving;
//! the best iterate is the compensated stage. The same loop, restricted to the troubled sections, re-compensates
//! the path inside every objective evaluation of the feedrate stage (§2.2, Fig. 2).

use ipc_types::Transport;
use job::Stage;

use crate::compensation::{mirror, mirror_in};
use crate::record::run_csv;

use super::{Simulated, StageError, Workflow};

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
        let mut last_recs = best.records.clone();
        let mut traj = best.trajectory.clone();
        for it in 1..=max_iterations {
            match sections {
                Some(sec) => mirror_in(&mut traj, &last_recs, &p, sec)?,
                None => mirror(&mut traj, &last_recs, &p)?,
            }
            let sim = self.simulate(&traj, stage, it)?;
            self.write_out(
                &format!("run_{}_{it:02}.csv", stage.name()),
                &run_csv(&sim.records),
            )?;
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

    /// Stage 2: path compensation by mirroring, from the initial run.
    pub fn compensated(&mut self, initial: &Simulated) -> Result<Simulated, StageError> {
        let n = self.params.compensation.max_iterations;
        let ranges = self.compensation_ranges(&initial.trajectory);
        let first_run = self.summary.runs.len();
        let best =
            self.compensate_from(initial.clone(), Stage::Compensated, n, ranges.as_deref())?;
        let tried: Vec<(usize, f64, f64)> = self.summary.runs[first_run..]
            .iter()
            .map(|r| (r.iteration, r.accumulated_error_mm2, r.cord_error_um))
            .collect();
        let (a0, c0) = (
            initial.metrics.accumulated_error_mm2,
            initial.metrics.cord_error_um,
        );
        let list = tried
            .iter()
            .map(|(k, a, c)| format!("#{k} {a:.5} mm² / {c:.1} µm"))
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
                .find(|(_, a, _)| *a == best.metrics.accumulated_error_mm2)
                .map_or(0, |t| t.0);
            self.set_status(
                Stage::Compensated,
                "improved",
                format!(
                    "best iterate #{k}: accumulated error {a0:.5} → {:.5} mm², cord {c0:.1} → {:.1} µm (iterations: {list})",
                    best.metrics.accumulated_error_mm2, best.metrics.cord_error_um
                ),
            );
        } else {
            self.set_status(
                Stage::Compensated,
                "no improvement",
                format!(
                    "no mirroring iteration lowered the accumulated error of the initial run ({a0:.5} mm², cord \
                     {c0:.1} µm; iterations: {list}): the initial path is kept (a possible cause: an error \
                     dominated by the robot's vibration rather than its static deflection, which mirroring does not \
                     correct)"
                ),
            );
        }
        self.finish_stage(Stage::Compensated, &best)?;
        Ok(best)
    }
}
