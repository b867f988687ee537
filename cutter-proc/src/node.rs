//! IPC adapter between the cutting library and the co-simulation contract (`ipc-types`): message ↔ library
//! conversions, the per-run step loop of paper §2.1's strong explicit coupling (receive TcpState_n, compute F_n
//! and remove material, publish it) with the report of the job check in the handshake, and standalone mode
//! (the forces for a sequence of TCP-state messages, e.g. read from a pose CSV).

use ipc_types::{
    Control, CosimError, Endpoint, Header, Message, MillingForce, ReadyReport, Role, StepLoop,
    TcpState, Transport,
};
use nalgebra::Vector3;

use crate::checks::JobCheck;
use crate::engine::{CutResult, CutterEngine, EngineDiagnostics, ToolState};
use crate::error::CutterError;

/// Failure of the cutter process.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The engine failed at a step.
    #[error("cutting engine failed at step {step}: {source}")]
    Engine { step: u64, source: CutterError },
    /// Co-simulation failure (peer, protocol, interrupt).
    #[error(transparent)]
    Cosim(#[from] CosimError),
}

/// Decode a TCP state.
pub fn tool_state(m: &TcpState) -> ToolState {
    ToolState {
        time: m.header.time,
        pose: job::pose_from_wire(&m.position, &m.orientation),
        linear_velocity: Vector3::from(m.linear_velocity),
        angular_velocity: Vector3::from(m.angular_velocity),
        tool: m.machine.tool,
        spindle_speed: match m.machine.spindle() {
            ipc_types::SpindleMode::JobDefault => None,
            ipc_types::SpindleMode::Stopped => Some(0.0),
            // A programmed direction without an S word: the job's speed.
            _ if m.machine.spindle_speed == 0.0 => None,
            ipc_types::SpindleMode::Clockwise => Some(m.machine.spindle_speed),
            // Refused by the cutter's check of the job before any step (right-hand tools).
            ipc_types::SpindleMode::CounterClockwise => Some(-m.machine.spindle_speed),
        },
    }
}

/// Encode a cut result.
pub fn milling_force(header: Header, r: &CutResult) -> MillingForce {
    MillingForce {
        header,
        force: r.force.into(),
        moment: r.moment.into(),
        in_cut: r.in_cut as u32,
        _reserved: 0,
        max_chip_thickness: r.max_chip_thickness,
        removed_volume: r.removed_volume,
    }
}

/// The cutter side of the lock-step protocol around an engine, for a job that passed the cutter's check.
pub struct CutterLoop {
    /// The engine being driven.
    pub engine: Box<dyn CutterEngine>,
    /// What the check of the job found ([`crate::checks::check_job`]), reported with Ready.
    pub check: JobCheck,
    /// Saved engines by checkpoint id ([`ipc_types::ControlKind::Save`]).
    pub checkpoints: std::collections::BTreeMap<u64, Box<dyn CutterEngine>>,
    /// Whether the engine can be copied (asked once: a copy of the dexel stock is not free, and a helper set's
    /// keep-alive asks for the Ready report again every few minutes).
    copyable: std::cell::OnceCell<bool>,
}

impl CutterLoop {
    /// The loop around `engine` for a job whose check found `check`.
    pub fn new(engine: Box<dyn CutterEngine>, check: JobCheck) -> Self {
        Self {
            engine,
            check,
            checkpoints: Default::default(),
            copyable: std::cell::OnceCell::new(),
        }
    }
}

impl StepLoop for CutterLoop {
    type Error = NodeError;

    /// The checked samples and the nominal engagement [s_in, s_out, max depth] (m).
    fn ready_report(&self) -> ReadyReport {
        let e = self.check.engagement;
        ReadyReport {
            checked_samples: self.check.checked_samples,
            engagement: Some([e.s_in, e.s_out, e.max_depth_m]),
            checkpoints: *self
                .copyable
                .get_or_init(|| self.engine.snapshot().is_some()),
            ..ReadyReport::default()
        }
    }

    fn run<T: Transport>(
        &mut self,
        ep: &mut Endpoint<T>,
        start: &Control,
    ) -> Result<u64, NodeError> {
        if start.reset != 0 {
            self.engine.reset(start.dt);
        }
        let before = self.engine.diagnostics();
        // Steps numbered from the run's first (after a checkpoint: where the saved state ended).
        let k0 = start.header.step;
        for n in k0..k0 + start.steps {
            let tcp = ep.recv_tcp(n)?;
            let r = self
                .engine
                .step(&tool_state(&tcp))
                .map_err(|source| NodeError::Engine { step: n, source })?;
            let msg = Message::Force(milling_force(ep.header(n, tcp.header.time), &r));
            ep.send_step(&msg, Role::Robot, n, n + 1 == k0 + start.steps)?;
        }
        warn_diagnostics(self.engine.as_ref(), &before, start.steps);
        Ok(start.steps)
    }

    fn save(&mut self, id: u64) -> Result<(), String> {
        let e = self
            .engine
            .snapshot()
            .ok_or_else(|| format!("the {} engine cannot be copied", self.engine.name()))?;
        self.checkpoints.insert(id, e);
        Ok(())
    }

    fn restore(&mut self, id: u64) -> Result<(), String> {
        let e = self
            .checkpoints
            .get(&id)
            .ok_or_else(|| format!("no checkpoint {id} was saved"))?;
        self.engine = e
            .snapshot()
            .ok_or_else(|| format!("the {} engine cannot be copied", e.name()))?;
        Ok(())
    }
}

/// Standalone mode: the forces for a sequence of tool states (from a pose CSV).
pub fn run_standalone(
    engine: &mut dyn CutterEngine,
    poses: &[TcpState],
    dt: f64,
) -> Result<Vec<MillingForce>, NodeError> {
    let mut forces = Vec::with_capacity(poses.len());
    run_standalone_each(engine, poses.iter().copied(), dt, |f| {
        forces.push(*f);
        true
    })?;
    Ok(forces)
}

/// [`run_standalone`] over a stream of tool states, each force passed to `sink` as it is computed (a long
/// run's poses are gigabytes: nothing is held); `sink` returns false to stop. Gives the number of steps run.
pub fn run_standalone_each(
    engine: &mut dyn CutterEngine,
    poses: impl Iterator<Item = TcpState>,
    dt: f64,
    mut sink: impl FnMut(&MillingForce) -> bool,
) -> Result<u64, NodeError> {
    engine.reset(dt);
    let mut n = 0u64;
    for p in poses {
        let step = p.header.step;
        let r = engine
            .step(&tool_state(&p))
            .map_err(|source| NodeError::Engine { step, source })?;
        n += 1;
        if !sink(&milling_force(
            Header::new(Role::Cutter, 0, step, p.header.time),
            &r,
        )) {
            break;
        }
    }
    warn_diagnostics(engine, &EngineDiagnostics::default(), n);
    Ok(n)
}

/// Log each diagnostic counter of `engine` that grew since `before` over a run of `steps` steps: situations
/// outside the engine's model whose forces are then unreliable. Deep-material hits are a warning when they are
/// more than one per 100 steps on average; fewer (isolated edge elements in a vibrating entry, a negligible
/// share of the millions of element evaluations of a run) are logged at debug level. Any volume removed above
/// the band is a warning. Returns the counters' growth.
pub fn warn_diagnostics(
    engine: &dyn CutterEngine,
    before: &EngineDiagnostics,
    steps: u64,
) -> EngineDiagnostics {
    let now = engine.diagnostics();
    let grown = EngineDiagnostics {
        deep_material_hits: now
            .deep_material_hits
            .saturating_sub(before.deep_material_hits),
        unsliced_removed_volume: (now.unsliced_removed_volume - before.unsliced_removed_volume)
            .max(0.0),
    };
    if grown.deep_material_hits > 0 && grown.deep_material_hits <= steps / 100 {
        tracing::debug!(
            engine = engine.name(),
            deep_material_hits = grown.deep_material_hits,
            steps,
            "a few edge elements met material deeper than the swept band (chip thickness clamped)"
        );
    } else if grown.deep_material_hits > 0 {
        tracing::warn!(
            engine = engine.name(),
            deep_material_hits = grown.deep_material_hits,
            "edge elements met material deeper than the swept band (tool started or jumped inside the \
             stock?): their chip thickness was clamped, the forces there are unreliable"
        );
    }
    if grown.unsliced_removed_volume > 0.0 {
        tracing::warn!(
            engine = engine.name(),
            unsliced_removed_volume_mm3 = grown.unsliced_removed_volume * 1e9,
            "material was removed above the sliced band without producing force: raise \
             cutting.sliced_height_mm to the largest axial depth of cut"
        );
    }
    grown
}

impl ipc_types::process::PeerFailure for NodeError {
    fn cosim(&self) -> Option<&CosimError> {
        match self {
            NodeError::Cosim(c) => Some(c),
            _ => None,
        }
    }
}
