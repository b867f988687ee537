//! Adapter between the robot library and the co-simulation contract: message ↔ nalgebra conversions, model
//! construction from the job file, and the per-run step loop of paper §2.1's strong explicit coupling:
//! publish TcpState_n, wait for F_n and Setpoint_{n+1}, integrate t_n → t_{n+1}.

use std::path::Path;

use ipc_types::job::Job;
use ipc_types::{
    Control, CosimError, Endpoint, Message, MillingForce, Role, Setpoint, StepLoop, TcpState,
    Transport,
};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use crate::kinematics::Kinematics;
use crate::rigid::RigidRobot;
use crate::{RobotError, RobotSimulator, TcpCommand, TcpSample, Wrench};

/// Failure of the robot process.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The robot model failed (unreachable pose, integration failure…) at a step.
    #[error("robot model failed at step {step}: {source}")]
    Model { step: u64, source: RobotError },
    /// Co-simulation failure (peer, protocol, interrupt).
    #[error(transparent)]
    Cosim(#[from] CosimError),
}

/// Robot models selectable from the CLI / job file.
pub const MODELS: [&str; 2] = ["flexible", "rigid"];

/// Model used when neither the CLI nor the job names one.
pub const DEFAULT_MODEL: &str = "flexible";

/// Convert a message position/orientation pair to an isometry (the quaternion is re-normalised).
pub fn isometry(position: &[f64; 3], orientation: &[f64; 4]) -> Isometry3<f64> {
    let q = Quaternion::new(
        orientation[3],
        orientation[0],
        orientation[1],
        orientation[2],
    );
    Isometry3::from_parts(
        Translation3::new(position[0], position[1], position[2]),
        UnitQuaternion::from_quaternion(q),
    )
}

/// Decode a setpoint.
pub fn command(sp: &Setpoint) -> TcpCommand {
    TcpCommand {
        pose: isometry(&sp.position, &sp.orientation),
        linear_velocity: Vector3::from(sp.linear_velocity),
        angular_velocity: Vector3::from(sp.angular_velocity),
        linear_acceleration: Vector3::from(sp.linear_acceleration),
        angular_acceleration: Vector3::from(sp.angular_acceleration),
    }
}

/// Decode a milling force.
pub fn wrench(f: &MillingForce) -> Wrench {
    Wrench {
        force: Vector3::from(f.force),
        moment: Vector3::from(f.moment),
    }
}

/// Encode a TCP sample (header filled by the caller).
pub fn tcp_state(header: ipc_types::Header, s: &TcpSample) -> TcpState {
    let q = s.pose.rotation.coords;
    TcpState {
        header,
        position: s.pose.translation.vector.into(),
        orientation: [q[0], q[1], q[2], q[3]],
        linear_velocity: s.linear_velocity.into(),
        angular_velocity: s.angular_velocity.into(),
    }
}

/// The TX200 placed as the job says.
pub fn kinematics_from_job(job: &Job) -> Kinematics {
    let r = &job.robot;
    let p = ipc_types::job::mm3(r.base_position_mm);
    let d = r.base_rpy_deg.map(f64::to_radians);
    let world_from_base = Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_euler_angles(d[0], d[1], d[2]),
    );
    let t = ipc_types::job::mm3(r.tool_offset_mm);
    let flange_from_tcp = Isometry3::translation(t[0], t[1], t[2]);
    Kinematics::tx200(world_from_base, flange_from_tcp)
}

/// Reference joint configuration of the job (rad).
pub fn reference_configuration(job: &Job) -> [f64; 6] {
    job.robot.reference_configuration_deg.map(f64::to_radians)
}

/// Build the robot model `name` ("rigid" or "flexible") for a job, the flexible one from the bundled
/// `models/tx200.toml`.
pub fn model_from_job(job: &Job, name: &str) -> Result<Box<dyn RobotSimulator>, RobotError> {
    model_from_job_with(job, name, None)
}

/// Build the robot model `name` ("rigid" or "flexible") for a job; the flexible model is read from
/// `model_file` when given (bundled `models/tx200.toml` otherwise). The rigid model ignores `model_file`.
///
/// Placement always comes from the job: the model file's `base` and `payload.tcp_*` entries are replaced by
/// the job's `robot.base_*` and `robot.tool_offset_mm`, and its `home_deg` by the job's reference
/// configuration (see [`flexible_model_from_job_with`]).
pub fn model_from_job_with(
    job: &Job,
    name: &str,
    model_file: Option<&Path>,
) -> Result<Box<dyn RobotSimulator>, RobotError> {
    let kin = kinematics_from_job(job);
    let q_ref = reference_configuration(job);
    match name {
        "rigid" => Ok(Box::new(RigidRobot::with_reference(kin, q_ref)?)),
        "flexible" => flexible_from_job(job, model_file),
        other => Err(RobotError::InvalidParameter {
            name: "robot model".into(),
            value: other.into(),
            reason: format!("allowed: {}", MODELS.join(", ")),
        }),
    }
}

/// The robot side of the lock-step protocol around a model.
pub struct RobotLoop {
    /// The model being driven.
    pub model: Box<dyn RobotSimulator>,
    /// Newton iterations summed over the last run (logged at debug level at the end of each run).
    pub newton_iterations: u64,
}

impl RobotLoop {
    /// Wrap a model.
    pub fn new(model: Box<dyn RobotSimulator>) -> Self {
        Self {
            model,
            newton_iterations: 0,
        }
    }
}

impl StepLoop for RobotLoop {
    type Error = NodeError;

    fn run<T: Transport>(
        &mut self,
        ep: &mut Endpoint<T>,
        start: &Control,
    ) -> Result<u64, NodeError> {
        let (steps, dt) = (start.steps, start.dt);
        self.newton_iterations = 0;
        if steps == 0 {
            return Ok(0);
        }
        let sp = ep.recv_setpoint(0)?;
        let mut sample = self
            .model
            .start(&command(&sp), dt)
            .map_err(|source| NodeError::Model { step: 0, source })?;
        let msg = Message::Tcp(tcp_state(ep.header(0, sp.header.time), &sample));
        ep.send_step(&msg, Role::Cutter, 0, steps == 1)?;
        for n in 0..steps - 1 {
            let f = ep.recv_force(n)?;
            let sp = ep.recv_setpoint(n + 1)?;
            sample = self
                .model
                .step(&command(&sp), &wrench(&f))
                .map_err(|source| NodeError::Model {
                    step: n + 1,
                    source,
                })?;
            self.newton_iterations += self.model.stats().newton_iterations as u64;
            let msg = Message::Tcp(tcp_state(ep.header(n + 1, sp.header.time), &sample));
            ep.send_step(&msg, Role::Cutter, n + 1, n + 2 == steps)?;
        }
        // The last force closes the lock-step of this run.
        ep.recv_force(steps - 1)?;
        tracing::debug!(
            steps,
            newton_iterations = self.newton_iterations,
            "robot run done"
        );
        Ok(steps)
    }
}

/// Standalone mode: drive `model` from setpoints with the wrenches of `forces` (matched by step; zero when
/// absent), return the TCP states.
pub fn run_standalone(
    model: &mut dyn RobotSimulator,
    setpoints: &[Setpoint],
    forces: &[MillingForce],
    dt: f64,
) -> Result<Vec<TcpState>, NodeError> {
    let mut out = Vec::with_capacity(setpoints.len());
    let zero = Wrench::default();
    // Row `step` of a file written by cutter-proc holds step `step`; other files are searched.
    let force_at = |step: u64| {
        usize::try_from(step)
            .ok()
            .and_then(|i| forces.get(i))
            .filter(|f| f.header.step == step)
            .or_else(|| forces.iter().find(|f| f.header.step == step))
            .map(wrench)
            .unwrap_or(zero)
    };
    for (i, sp) in setpoints.iter().enumerate() {
        let step = i as u64;
        let h = ipc_types::Header::new(ipc_types::Role::Robot, 0, step, sp.header.time);
        let s = if i == 0 {
            model.start(&command(sp), dt)
        } else {
            model.step(&command(sp), &force_at(step - 1))
        }
        .map_err(|source| NodeError::Model { step, source })?;
        out.push(tcp_state(h, &s));
    }
    Ok(out)
}

/// The flexible TX200 model (bundled `models/tx200.toml`) placed as the job says.
pub fn flexible_model_from_job(job: &Job) -> Result<crate::flexible::FlexibleModel, RobotError> {
    flexible_model_from_job_with(job, None)
}

/// The flexible model of `model_file` (bundled `models/tx200.toml` when `None`) placed as the job says:
/// `world_from_base` and `flange_from_tcp` come from the job's kinematics (`robot.base_position_mm`,
/// `robot.base_rpy_deg`, `robot.tool_offset_mm`) composed with the file's `base` (floor mount → MDH frame 0) and
/// `home` is the job's reference configuration, replacing the file's `payload.tcp_*` and `home_deg`. Everything else (MDH table, inertias, payload mass,
/// joint and beam stiffness/damping, gravity) is the file's.
pub fn flexible_model_from_job_with(
    job: &Job,
    model_file: Option<&Path>,
) -> Result<crate::flexible::FlexibleModel, RobotError> {
    let kin = kinematics_from_job(job);
    let mut m = match model_file {
        None => crate::flexible::FlexibleModel::tx200_default()?,
        Some(p) => crate::flexible::FlexibleModel::from_file(p).map_err(|e| in_file(p, e))?,
    };
    // The file's `[base]` places MDH frame 0 relative to the floor mount (the TX200's 642 mm shoulder height);
    // the job places the floor mount in the world.
    m.world_from_base = kin.world_from_base() * m.world_from_base;
    m.flange_from_tcp = *kin.flange_from_tcp();
    m.home = nalgebra::Vector6::from(reference_configuration(job));
    Ok(m)
}

/// Name the model file in a validation error that does not carry it (parse and I/O errors already do).
fn in_file(path: &Path, e: RobotError) -> RobotError {
    match e {
        RobotError::InvalidParameter {
            name,
            value,
            reason,
        } => RobotError::InvalidParameter {
            name: format!("{}: {name}", path.display()),
            value,
            reason,
        },
        other => other,
    }
}

/// The flexible robot (model of `model_file`, bundled TX200 when `None`) placed as the job says, behind the
/// controller's static gravity calibration.
fn flexible_from_job(
    job: &Job,
    model_file: Option<&Path>,
) -> Result<Box<dyn RobotSimulator>, RobotError> {
    let m = flexible_model_from_job_with(job, model_file)?;
    let params = m.integrator;
    let robot = crate::flexible::FlexibleRobot::new(m, params)?;
    Ok(Box::new(crate::gravity::GravityCalibrated::new(Box::new(
        robot,
    ))))
}

impl ipc_types::process::PeerFailure for NodeError {
    fn cosim(&self) -> Option<&CosimError> {
        match self {
            NodeError::Cosim(c) => Some(c),
            _ => None,
        }
    }
}
