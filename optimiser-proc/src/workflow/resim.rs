//! Local re-simulation from checkpoints (the contract's `Control::Save` / `Restore`, [`crate::cosim`]): a run
//! whose setpoints equal those of a reference run up to step k₀ has, up to k₀, the reference's state and
//! records — the co-simulation is deterministic. So it is started from the reference's last checkpoint at or
//! before k₀ (restored in both peers) and its records before that step are copied from the reference's: the
//! result is bit for bit that of a run from the initial state (`tests/tests/resimulation.rs`), at the cost of
//! the steps after the checkpoint only.
//!
//! The feedrate stage's evaluations change the trajectory only from a little before the first troubled area
//! (its level's blend, the re-compensated nodes), so the stage saves checkpoints on the compensated trajectory
//! just before each troubled area ([`Workflow::set_reference`]) and every evaluation starts at the last one
//! before its first changed setpoint. A set whose peers do not declare checkpoints runs every co-simulation from
//! the initial state. What is not done: stopping a run where it has rejoined the reference after the change
//! (the feedrate levels shift every later step in time, so later steps never match bit for bit).

use std::path::PathBuf;

use ipc_types::Transport;
use trajectory::Trajectory;

use super::{io_err, Simulated, StageError, Workflow};

/// How far before the first node a later run may move the checkpoint is taken (m of s): before the spline
/// segments that node shapes, and before the blend of a feedrate overlay held outside a short troubled area.
pub const LEAD: f64 = 5e-3;

/// A run to re-simulate from: its trajectory, its samples and files, and the steps at which both peers hold
/// a checkpoint of its state (id = index + 1).
#[derive(Debug, Clone)]
pub struct Reference {
    /// The reference run.
    pub sim: Simulated,
    /// Steps (ascending) before which a checkpoint was saved: checkpoint `i + 1` holds the state that starts
    /// step `steps[i]`.
    pub steps: Vec<usize>,
}

/// The first step whose setpoint differs between the two trajectories at `dt` (`None`: the same setpoints and
/// the same number of them).
pub fn first_difference(
    a: &Trajectory,
    b: &Trajectory,
    dt: f64,
) -> Result<Option<usize>, StageError> {
    let (sa, sb) = (crate::plan::stream(a, dt)?, crate::plan::stream(b, dt)?);
    let (na, nb) = (sa.len(), sb.len());
    let k = sa.zip(sb).position(|((x, _), (y, _))| x != y);
    Ok(k.or((na != nb).then_some(na.min(nb))))
}

impl<T: Transport> Workflow<'_, T> {
    /// Make `sim` the reference of the next co-simulations: run its trajectory from the initial state up to the
    /// last of `steps`, saving a checkpoint before each (steps outside 1..N−1 are left out). Without peers that
    /// keep checkpoints, there is no reference and every run starts from the initial state.
    pub fn set_reference(&mut self, sim: &Simulated, steps: &[usize]) -> Result<(), StageError> {
        self.reference = None;
        let n = sim.samples.len();
        let mut at: Vec<usize> = steps
            .iter()
            .copied()
            .filter(|k| *k > 0 && *k + 1 < n)
            .collect();
        at.sort_unstable();
        at.dedup();
        if at.is_empty() || !self.params.checkpoints || !self.cosim.checkpoints() {
            return Ok(());
        }
        let dt = self.job.dt();
        let mut setpoints = crate::plan::stream(&sim.trajectory, dt)?.map(|(sp, _)| sp);
        let mut from = 0;
        for (i, k) in at.iter().enumerate() {
            let part = setpoints.by_ref().take(k - from);
            self.cosim.run_from(
                from as u64,
                from == 0,
                (k - from) as u64,
                dt,
                part,
                |_, _, _| {},
            )?;
            self.cosim.save(i as u64 + 1)?;
            from = *k;
        }
        tracing::debug!("reference run: checkpoints before steps {at:?}");
        self.reference = Some(Reference {
            sim: sim.clone(),
            steps: at,
        });
        Ok(())
    }

    /// Where a run of `traj` may start instead of step 0: the last checkpoint of the reference at or before
    /// the first setpoint that differs from the reference's — its step, its id, and the reference.
    pub fn resume_point(
        &self,
        traj: &Trajectory,
    ) -> Result<Option<(usize, u64, Reference)>, StageError> {
        let Some(r) = &self.reference else {
            return Ok(None);
        };
        let k0 = first_difference(&r.sim.trajectory, traj, self.job.dt())?
            .unwrap_or(r.sim.samples.len());
        Ok(r.steps
            .iter()
            .enumerate()
            .rev()
            .find(|(_, k)| **k <= k0)
            .map(|(i, k)| (*k, i as u64 + 1, r.clone())))
    }
}

/// The error of copying a reference's files.
pub(super) fn copy_err((path, e): (PathBuf, std::io::Error)) -> StageError {
    io_err(&path, e)
}
