//! Stage 1 of the paper's Fig. 1: the initial run — the CAM trajectory as is, co-simulated once. Its records
//! give the reference error of every gain (Table 2) and the start of the path compensation. The common station
//! range of the accumulated error (Eq. 7) of every run is fixed here: the nominal engagement that cutter-proc
//! reported in the handshake.

use ipc_types::Transport;
use job::Stage;
use trajectory::Trajectory;

use super::{Simulated, StageError, Workflow};

impl<T: Transport> Workflow<'_, T> {
    /// Stage 1: the trajectory as the CAM gave it. Fixes the common station range to the nominal engagement
    /// of `traj` (the tool meeting the initial stock) for this and every later run.
    pub fn initial(&mut self, traj: &Trajectory) -> Result<Simulated, StageError> {
        self.station_range = self.cosim.engagement().map(|e| (e[0], e[1]));
        self.summary.station_range_mm = self.station_range.map(|(a, b)| [a * 1e3, b * 1e3]);
        let sim = self.simulate(traj, Stage::Initial, 0)?;
        self.finish_stage(Stage::Initial, &sim)?;
        Ok(sim)
    }
}
