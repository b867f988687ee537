//! Export of the corrected program — the result of the paper's offline correction (Fig. 1, "corrected
//! trajectory" sent to the robot): the path of the last stage with its compensated node positions and the feed
//! of its final speed profile (path compensation plus the feedrate update of §2.2), as G-code (`corrected.nc`)
//! and as the commanded TCP pose at every time step (`corrected_setpoints.csv`).

use ipc_types::Transport;
use job::Stage;

use super::{Simulated, StageError, Workflow};

/// Distance of the clearance points of a straight-path job back along the tool axis (m).
const CLEARANCE: f64 = 5e-3;

impl<T: Transport> Workflow<'_, T> {
    /// A clearance point [`CLEARANCE`] back along the tool axis from a world point (m), in the output frame
    /// (mm).
    fn clearance_mm(&self, w: [f64; 3], out_mm: &dyn Fn([f64; 3]) -> [f64; 3]) -> [f64; 3] {
        let a = self.job.tool_axis();
        out_mm(std::array::from_fn(|i| w[i] - CLEARANCE * a[i]))
    }

    /// Export the corrected program of the final stage `stage` — what goes to the robot:
    /// - `corrected.nc`: G-code, one `G1` per path node at its compensated position, with the feed F of the final
    ///   speed profile over the section ending at that node (mm, mm/min); the rapids between passes as one `G0`
    ///   to the end of each rapid block. For a job given as a G-code program
    ///   it is written in that program's frame (`path.program_origin_mm`, `program_rpy_deg`) with the program's
    ///   own rapids before and after the pass, so that it replaces the original program one for one; for a
    ///   straight-path job, in the job's world frame, approached and left along the tool axis 5 mm above the
    ///   first and last nodes.
    /// - `corrected_setpoints.csv`: the commanded TCP pose at every time step (world frame, `ipc_types::csv`
    ///   setpoint columns).
    pub fn export(&mut self, stage: Stage, sim: &Simulated) -> Result<(), StageError> {
        let traj = &sim.trajectory;
        let path = &self.job.path;
        let program = self.job.program.as_ref();
        // World (m) → output frame (mm).
        let out_mm = |w: [f64; 3]| -> [f64; 3] {
            let p = if program.is_some() {
                self.job.program_point(w)
            } else {
                w
            };
            p.map(|c| c * 1e3)
        };
        let xyz = |p: [f64; 3]| format!("X{:.4} Y{:.4} Z{:.4}", p[0], p[1], p[2]);
        let mut g = String::new();
        g.push_str(&format!(
            "(corrected program of {}, stage {stage}: compensated path, final feed)\n",
            self.summary.job
        ));
        match (program, &path.program) {
            (Some(_), Some(name)) => {
                let o = path.program_origin_mm.unwrap_or([0.0; 3]);
                let r = path.program_rpy_deg.unwrap_or([0.0; 3]);
                g.push_str(&format!(
                    "(frame of {name}: origin {:.4} {:.4} {:.4} mm, rpy {} {} {} deg in the world)\n",
                    o[0], o[1], o[2], r[0], r[1], r[2]
                ));
            }
            _ => g.push_str("(world frame of the job)\n"),
        }
        g.push_str("G21 G90 G17 G94\n");
        let nodes = traj.path.nodes();
        let s_nodes = traj.path.node_abscissae();
        let node_mm = |i: usize| out_mm(nodes[i].translation.vector.into());
        // The program's rapids (program frame, mm) before the first and after the last feed move.
        let ends_mm = |blocks: &[trajectory::MotionBlock]| -> Vec<[f64; 3]> {
            blocks
                .iter()
                .map(|b| <[f64; 3]>::from(b.end).map(|c| c * 1e3))
                .collect()
        };
        let pos = |w: nalgebra::Isometry3<f64>| w.translation.vector.into();
        let (rapids_before, rapids_after) = match program {
            Some(p) => {
                let first_feed = p.blocks.iter().position(|b| b.is_feed()).unwrap_or(0);
                let last_feed = p.blocks.iter().rposition(|b| b.is_feed()).unwrap_or(0);
                (
                    ends_mm(&p.blocks[..first_feed]),
                    ends_mm(&p.blocks[last_feed + 1..]),
                )
            }
            None => (
                vec![self.clearance_mm(pos(nodes[0]), &out_mm)],
                vec![self.clearance_mm(pos(nodes[nodes.len() - 1]), &out_mm)],
            ),
        };
        for p in &rapids_before {
            g.push_str(&format!("G0 {}\n", xyz(*p)));
        }
        let start = node_mm(0);
        let at_start = |p: &[f64; 3]| (0..3).all(|i| (p[i] - start[i]).abs() < 5e-5);
        if !rapids_before.last().is_some_and(at_start) {
            g.push_str(&format!("G0 {}\n", xyz(start)));
        }
        for i in 1..nodes.len() {
            let sm = 0.5 * (s_nodes[i - 1] + s_nodes[i]);
            if traj.path.is_rapid_at(sm) {
                // A rapid between passes: one G0 to its end (its inner nodes are on the straight line, and
                // the nodes of a rapid are never moved).
                if i + 1 == nodes.len()
                    || !traj.path.is_rapid_at(0.5 * (s_nodes[i] + s_nodes[i + 1]))
                    || traj.path.stops().contains(&s_nodes[i])
                {
                    g.push_str(&format!("G0 {}\n", xyz(node_mm(i))));
                }
                continue;
            }
            // Feed of the section ending at this node: the profile's speed in the middle of the section.
            let fm = traj.profile.speed_at(sm) * 60e3;
            g.push_str(&format!("G1 {} F{:.1}\n", xyz(node_mm(i)), fm.max(1.0)));
        }
        for p in &rapids_after {
            g.push_str(&format!("G0 {}\n", xyz(*p)));
        }
        g.push_str("M30\n");
        self.write_out("corrected.nc", &g)?;
        self.write_out("corrected_setpoints.csv", &sim.plan.setpoints_csv())
    }
}
