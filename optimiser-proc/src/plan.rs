//! Setpoints of a job: the commanded TCP motion sampled at dt from the trajectory formalism of paper §2.2
//! (`trajectory` crate: Hermite path through SE(3) nodes, jerk-limited LSPB speed profile in s, Eq. 5), with the
//! nominal (CAM) position at each step's commanded abscissa — the reference of the error e = nominal − actual.
//! The trajectory is the job's nominal one (`job::Job::trajectory`: its straight pass or its G-code program
//! placed in the world by the program frame).

use ipc_types::{Header, Machine, Role, Setpoint, SpindleMode};
use nalgebra::Vector3;
use trajectory::{BlockSpan, SetpointSample, Spindle, Trajectory, TrajectoryError};

/// Commanded setpoints and the nominal positions they were derived from.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Setpoints, one per step (step index n, time n·dt).
    pub setpoints: Vec<Setpoint>,
    /// Nominal TCP position at each step's commanded abscissa (m, world) — the error reference.
    pub nominal: Vec<Vector3<f64>>,
    /// Time step (s).
    pub dt: f64,
}

impl Plan {
    /// The setpoints as CSV (`ipc_types::csv` setpoint columns, one row per step): the input of
    /// `robot-proc standalone`, and the `corrected_setpoints.csv` of the export.
    pub fn setpoints_csv(&self) -> String {
        let mut csv = String::from(ipc_types::csv::SETPOINT_COLUMNS);
        csv.push('\n');
        for sp in &self.setpoints {
            csv.push_str(&ipc_types::csv::setpoint_row(sp));
            csv.push('\n');
        }
        csv
    }
}

/// The machine state of a block: its tool (0 before any M6), its spindle sense and programmed speed. A program
/// that never starts the spindle (`program_spindle` false) runs at the job's spindle speed.
pub fn machine_of(b: &BlockSpan, program_spindle: bool) -> Machine {
    let spindle = match (program_spindle, b.spindle) {
        (false, _) => SpindleMode::JobDefault,
        (true, Spindle::Cw) => SpindleMode::Clockwise,
        (true, Spindle::Ccw) => SpindleMode::CounterClockwise,
        (true, Spindle::Off) => SpindleMode::Stopped,
    };
    Machine {
        tool: b.tool.unwrap_or(0),
        spindle: spindle as u32,
        spindle_speed: b.spindle_speed.unwrap_or(0.0),
    }
}

/// Encode one trajectory sample as a setpoint of step `n` under `machine`.
fn setpoint(n: u64, s: &SetpointSample, machine: Machine) -> Setpoint {
    let (position, orientation) = job::pose_to_wire(&s.pose);
    Setpoint {
        header: Header::new(Role::Optimiser, 0, n, s.t),
        position,
        orientation,
        linear_velocity: s.linear_velocity.into(),
        angular_velocity: s.angular_velocity.into(),
        linear_acceleration: s.linear_acceleration.into(),
        angular_acceleration: s.angular_acceleration.into(),
        s: s.s,
        feed: s.s_dot,
        machine,
    }
}

/// The setpoints of a trajectory at dt with the nominal position of each, generated as they are needed: a run
/// of any length streams them in bounded memory ([`crate::cosim::Cosim::run_streamed`]). [`plan_from`] is the
/// same sequence collected.
pub fn stream(
    traj: &Trajectory,
    dt: f64,
) -> Result<impl ExactSizeIterator<Item = (Setpoint, Vector3<f64>)> + '_, TrajectoryError> {
    let path = &traj.path;
    let program_spindle = path.block_spans().iter().any(|b| b.spindle != Spindle::Off);
    let samples = trajectory::setpoints(path, &traj.profile, dt)?;
    Ok(samples.enumerate().map(move |(n, s)| {
        (
            setpoint(n as u64, &s, machine_of(path.span_at(s.s), program_spindle)),
            traj.nominal_position_at(s.s),
        )
    }))
}

/// Sample a trajectory at dt into a plan.
pub fn plan_from(traj: &Trajectory, dt: f64) -> Result<Plan, TrajectoryError> {
    let (setpoints, nominal) = stream(traj, dt)?.unzip();
    Ok(Plan {
        setpoints,
        nominal,
        dt,
    })
}
