//! IPC adapter between the robot library and the co-simulation contract (`ipc-types`): message ↔ library
//! conversions (setpoint → [`TcpCommand`], milling force → [`Wrench`], [`TcpSample`] → `TcpState`), the per-run
//! step loop of paper §2.1's strong explicit coupling (publish TcpState_n, wait for F_n and Setpoint_{n+1},
//! integrate t_n → t_{n+1}) and the standalone loop over setpoint and force records.

use crate::tool_length::{command_at_tcp, state_at_tip, wrench_at_tcp, ToolLengths};
use ipc_types::{
    Control, CosimError, Endpoint, Message, MillingForce, ReadyReport, Role, Setpoint, StepLoop,
    TcpState, Transport,
};
use nalgebra::Vector3;

use crate::error::RobotError;
use crate::sim::{RobotSimulator, TcpCommand, TcpSample, Wrench};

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

/// Decode a setpoint.
pub fn command(sp: &Setpoint) -> TcpCommand {
    TcpCommand {
        pose: job::pose_from_wire(&sp.position, &sp.orientation),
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

/// Encode a TCP sample (header filled by the caller), with the machine state of the step's setpoint
/// forwarded to the cutter.
pub fn tcp_state(
    header: ipc_types::Header,
    s: &TcpSample,
    machine: ipc_types::Machine,
) -> TcpState {
    let (position, orientation) = job::pose_to_wire(&s.pose);
    TcpState {
        header,
        position,
        orientation,
        linear_velocity: s.linear_velocity.into(),
        angular_velocity: s.angular_velocity.into(),
        machine,
    }
}

/// The robot side of the lock-step protocol around a model.
pub struct RobotLoop {
    /// The model being driven.
    pub model: Box<dyn RobotSimulator>,
    /// Newton iterations summed over the last run (logged at debug level at the end of each run).
    pub newton_iterations: u64,
    /// Path samples the robot's own check of the job covered ([`crate::checks::check_reach`]), sent with the
    /// Ready answer to the optimiser's handshake (0: not checked).
    pub checked_samples: u64,
    /// The model's static gravity sag along the job's path [min ‖δ‖, max ‖δ‖, max drift] (m), sent with the
    /// Ready answer ([`crate::gravity::job_gravity_sag`]); `None` for a model without one.
    pub gravity_sag: Option<[f64; 3]>,
    /// Length offsets of the job's tools ([`crate::tool_length`]): the model's TCP is moved to the active
    /// tool's tip.
    pub tool_lengths: ToolLengths,
    /// Where the last run left the robot (what a run with `reset` = 0 continues from).
    resume: Option<Resume>,
    /// How the robot's steps follow the cutter's forces.
    pub coupling: Coupling,
    /// Saved states by checkpoint id ([`ipc_types::ControlKind::Save`]).
    checkpoints: std::collections::BTreeMap<u64, (Box<dyn RobotSimulator>, Option<Resume>)>,
}

/// How the robot's steps follow the cutter's milling forces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Coupling {
    /// Strong explicit coupling (the paper's): step n → n+1 under the force of step n, computed by the cutter
    /// from the TCP pose of step n; robot and cutter take turns.
    #[default]
    Strong,
    /// Jacobi coupling: step n → n+1 under the force of step n − 1, so the robot integrates step n + 1 while
    /// the cutter computes the force of step n (both at once, on two cores); the force acts one step later.
    Jacobi,
}

/// What continuing a run needs besides the model's own state: the last TCP sample and tool offset, the
/// milling force applied over the first step of the continued run (the last one; with the Jacobi coupling the
/// one before it, and the last one is `next_force`, applied over the second step), as in an unbroken run, and
/// the step it ended at.
#[derive(Debug, Clone, Copy)]
struct Resume {
    sample: TcpSample,
    dz: f64,
    force: MillingForce,
    next_force: Option<MillingForce>,
    dt: f64,
    next_step: u64,
}

impl RobotLoop {
    /// Wrap a model (no check of the job reported).
    pub fn new(model: Box<dyn RobotSimulator>) -> Self {
        Self::with_check(model, 0)
    }

    /// Wrap a model whose job passed the robot's check over `checked_samples` path samples.
    pub fn with_check(model: Box<dyn RobotSimulator>, checked_samples: u64) -> Self {
        Self {
            model,
            newton_iterations: 0,
            checked_samples,
            gravity_sag: None,
            tool_lengths: ToolLengths::default(),
            resume: None,
            coupling: Coupling::Strong,
            checkpoints: Default::default(),
        }
    }

    /// One step t_n → t_{n+1}: integrate toward setpoint `sp` under the force `f` of t_n, from `sample` with
    /// the tool offset `dz`; a tool of another length restarts the model at rest at the new command. Returns
    /// the new sample and offset.
    fn advance(
        &mut self,
        sp: &Setpoint,
        f: &MillingForce,
        sample: &TcpSample,
        dz: f64,
        dt: f64,
        step: u64,
    ) -> Result<(TcpSample, f64), NodeError> {
        let w = wrench_at_tcp(&wrench(f), sample, dz);
        let next_dz = self.tool_lengths.offset(&sp.machine);
        let cmd = command_at_tcp(&command(sp), next_dz);
        let stepped = if next_dz == dz {
            self.model.step(&cmd, &w)
        } else {
            self.model.start(&cmd, dt)
        };
        let s = stepped.map_err(|source| NodeError::Model { step, source })?;
        self.newton_iterations += self.model.stats().newton_iterations as u64;
        Ok((s, next_dz))
    }
}

impl StepLoop for RobotLoop {
    type Error = NodeError;

    fn run<T: Transport>(
        &mut self,
        ep: &mut Endpoint<T>,
        start: &Control,
    ) -> Result<u64, NodeError> {
        let (steps, dt, k0) = (start.steps, start.dt, start.header.step);
        self.newton_iterations = 0;
        if steps == 0 {
            return Ok(0);
        }
        let sp = ep.recv_setpoint(k0)?;
        // Jacobi: the force applied over the next step (of the step before the current one).
        let mut lagged = MillingForce::default();
        let (mut sample, mut dz) = match (start.reset, self.resume.take()) {
            (0, Some(r)) if r.next_step == k0 && r.dt == dt => {
                lagged = r.next_force.unwrap_or(r.force);
                self.advance(&sp, &r.force, &r.sample, r.dz, dt, k0)?
            }
            (0, r) => {
                return Err(NodeError::Cosim(CosimError::Protocol {
                    peer: Role::Optimiser,
                    step: k0,
                    reason: match r {
                        Some(r) => format!(
                            "a run continuing at step {k0} with dt = {dt} s, but the robot's state is that of \
                             step {} with dt = {} s",
                            r.next_step, r.dt
                        ),
                        None => format!("a run continuing at step {k0}, but the robot has no state to continue"),
                    },
                }))
            }
            _ => {
                let dz = self.tool_lengths.offset(&sp.machine);
                let s = self
                    .model
                    .start(&command_at_tcp(&command(&sp), dz), dt)
                    .map_err(|source| NodeError::Model { step: k0, source })?;
                (s, dz)
            }
        };
        let last = k0 + steps - 1;
        let msg = Message::Tcp(tcp_state(
            ep.header(k0, sp.header.time),
            &state_at_tip(&sample, dz),
            sp.machine,
        ));
        ep.send_step(&msg, Role::Cutter, k0, steps == 1)?;
        let jacobi = self.coupling == Coupling::Jacobi;
        for n in k0..last {
            let f = if jacobi { lagged } else { ep.recv_force(n)? };
            let sp = ep.recv_setpoint(n + 1)?;
            (sample, dz) = self.advance(&sp, &f, &sample, dz, dt, n + 1)?;
            let msg = Message::Tcp(tcp_state(
                ep.header(n + 1, sp.header.time),
                &state_at_tip(&sample, dz),
                sp.machine,
            ));
            ep.send_step(&msg, Role::Cutter, n + 1, n + 1 == last)?;
            if jacobi {
                lagged = ep.recv_force(n)?;
            }
        }
        // The last force closes the lock-step of this run; a continued run applies it over its first step
        // (Jacobi: over its second, after the one before it).
        let force = ep.recv_force(last)?;
        self.resume = Some(if jacobi {
            Resume {
                sample,
                dz,
                force: lagged,
                next_force: Some(force),
                dt,
                next_step: last + 1,
            }
        } else {
            Resume {
                sample,
                dz,
                force,
                next_force: None,
                dt,
                next_step: last + 1,
            }
        });
        tracing::debug!(
            steps,
            newton_iterations = self.newton_iterations,
            "robot run done"
        );
        Ok(steps)
    }

    fn save(&mut self, id: u64) -> Result<(), String> {
        let model = self
            .model
            .snapshot()
            .ok_or_else(|| format!("the {} model cannot be copied", self.model.name()))?;
        self.checkpoints.insert(id, (model, self.resume));
        Ok(())
    }

    fn restore(&mut self, id: u64) -> Result<(), String> {
        let (model, resume) = self
            .checkpoints
            .get(&id)
            .ok_or_else(|| format!("no checkpoint {id} was saved"))?;
        self.model = model
            .snapshot()
            .ok_or_else(|| format!("the {} model cannot be copied", model.name()))?;
        self.resume = *resume;
        Ok(())
    }

    fn ready_report(&self) -> ReadyReport {
        ReadyReport {
            checked_samples: self.checked_samples,
            gravity_sag: self.gravity_sag,
            checkpoints: self.model.snapshot().is_some(),
            ..ReadyReport::default()
        }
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
    run_standalone_with(model, setpoints, forces, dt, &ToolLengths::default())
}

/// [`run_standalone`] with the tools' length offsets ([`crate::tool_length`]).
pub fn run_standalone_with(
    model: &mut dyn RobotSimulator,
    setpoints: &[Setpoint],
    forces: &[MillingForce],
    dt: f64,
    lengths: &ToolLengths,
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
    let mut last: Option<(TcpSample, f64)> = None;
    for (i, sp) in setpoints.iter().enumerate() {
        let step = i as u64;
        let h = ipc_types::Header::new(ipc_types::Role::Robot, 0, step, sp.header.time);
        let dz = lengths.offset(&sp.machine);
        let cmd = command_at_tcp(&command(sp), dz);
        let s = match last {
            Some((prev, prev_dz)) if prev_dz == dz => {
                model.step(&cmd, &wrench_at_tcp(&force_at(step - 1), &prev, dz))
            }
            _ => model.start(&cmd, dt),
        }
        .map_err(|source| NodeError::Model { step, source })?;
        last = Some((s, dz));
        out.push(tcp_state(h, &state_at_tip(&s, dz), sp.machine));
    }
    Ok(out)
}

impl ipc_types::process::PeerFailure for NodeError {
    fn cosim(&self) -> Option<&CosimError> {
        match self {
            NodeError::Cosim(c) => Some(c),
            _ => None,
        }
    }
}
