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

    /// Stage 2: path compensation by mirroring, from the initial run.
    pub fn compensated(&mut self, initial: &Simulated) -> Result<Simulated, StageError> {
        let n = self.params.compensation.max_iterations;
        let best = self.compensate_from(initial.clone(), Stage::Compensated, n, None)?;
        self.finish_stage(Stage::Compensated, &best)?;
        Ok(best)
    }
}
