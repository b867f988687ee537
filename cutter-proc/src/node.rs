//! Adapter between the cutting library and the co-simulation contract: engine construction from the job
//! file, message ↔ nalgebra conversions, and the per-run step loop of paper §2.1's strong explicit coupling:
//! receive TcpState_n, compute F_n (and remove material), publish it.

use ipc_types::job::{mm3, Job};
use ipc_types::{
    Control, CosimError, Endpoint, Header, Message, MillingForce, Role, StepLoop, TcpState,
    Transport,
};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use crate::analytic::AnalyticEngine;
use crate::dexel::{DexelEngine, DexelParameters};
use crate::stock::StockBox;
use crate::tool::{CuttingCoefficients, CuttingParameters, Tool};
use crate::{CutResult, CutterEngine, CutterError, EngineDiagnostics, ToolState};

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

/// Engines selectable from the CLI / job file.
pub const ENGINES: [&str; 2] = ["dexel", "analytic"];

/// Engine used when neither the CLI nor the job names one.
pub const DEFAULT_ENGINE: &str = "dexel";

/// Tool, coefficients and cutting parameters of a job.
pub fn case_from_job(
    job: &Job,
) -> Result<(Tool, CuttingCoefficients, CuttingParameters, StockBox), CutterError> {
    let t = &job.tool;
    let tool = Tool::from_mm_deg(t.diameter_mm, &t.pitch_deg, t.helix_deg, t.flute_length_mm)?;
    let c = &job.cutting;
    let [ktc, krc, kac] = c.shear_coefficients_mpa;
    let [kte, kre, kae] = c.edge_coefficients_n_per_mm;
    let coefficients = CuttingCoefficients::from_mpa_n_per_mm(ktc, krc, kac, kte, kre, kae);
    let parameters = CuttingParameters {
        spindle_speed: job.spindle_speed(),
        axial_slices: c.axial_slices,
        sliced_height: sliced_height(job),
    };
    parameters.validate(&tool)?;
    let stock = StockBox::new(mm3(job.stock.min_mm), mm3(job.stock.max_mm))?;
    Ok((tool, coefficients, parameters, stock))
}

/// Build the engine `name` ("dexel" or "analytic") for a job.
pub fn engine_from_job(job: &Job, name: &str) -> Result<Box<dyn CutterEngine>, CutterError> {
    let (tool, coefficients, parameters, stock) = case_from_job(job)?;
    match name {
        "analytic" => Ok(Box::new(AnalyticEngine::new(
            tool,
            coefficients,
            parameters,
            stock,
        )?)),
        "dexel" => dexel_from_job(job, tool, coefficients, parameters, stock),
        other => Err(CutterError::InvalidParameter {
            name: "cutting engine".into(),
            value: other.into(),
            reason: format!("allowed: {}", ENGINES.join(", ")),
        }),
    }
}

fn dexel_from_job(
    job: &Job,
    tool: Tool,
    coefficients: CuttingCoefficients,
    parameters: CuttingParameters,
    stock: StockBox,
) -> Result<Box<dyn CutterEngine>, CutterError> {
    let mut p = DexelParameters::default();
    if let Some(s) = job.cutting.dexel_spacing_mm {
        p.spacing = s * 1e-3;
    }
    Ok(Box::new(DexelEngine::new(
        tool,
        coefficients,
        parameters,
        stock,
        p,
    )?))
}

/// The sliced band height of a job (m): `cutting.sliced_height_mm`, else [`default_sliced_height`].
pub fn sliced_height(job: &Job) -> f64 {
    job.cutting
        .sliced_height_mm
        .map_or_else(|| default_sliced_height(job), |h| h * 1e-3)
}

/// Default height of the sliced band (m): the stock's largest extent above the tool tip along the tool axis
/// over the path points (`Job::path_points`: the straight pass's ends, or a program's feed moves), i.e. the
/// axial depth of cut at the deepest point of the path, plus 0.5 mm for deflection, within the flute length.
pub fn default_sliced_height(job: &Job) -> f64 {
    let axis = job.tool_axis();
    let (lo, hi) = (mm3(job.stock.min_mm), mm3(job.stock.max_mm));
    let mut ap: f64 = 0.0;
    for p in job.path_points() {
        for i in 0..8 {
            let c = [
                if i & 1 == 0 { lo[0] } else { hi[0] },
                if i & 2 == 0 { lo[1] } else { hi[1] },
                if i & 4 == 0 { lo[2] } else { hi[2] },
            ];
            // Height above the tip = along −axis (the axis points from the spindle to the tip).
            let h = -((c[0] - p[0]) * axis[0] + (c[1] - p[1]) * axis[1] + (c[2] - p[2]) * axis[2]);
            ap = ap.max(h);
        }
    }
    let flute = job.tool.flute_length_mm * 1e-3;
    (ap + 0.5e-3).clamp(0.1e-3, flute)
}

/// Decode a TCP state.
pub fn tool_state(m: &TcpState) -> ToolState {
    let o = m.orientation;
    let q = UnitQuaternion::from_quaternion(Quaternion::new(o[3], o[0], o[1], o[2]));
    ToolState {
        time: m.header.time,
        pose: Isometry3::from_parts(
            Translation3::new(m.position[0], m.position[1], m.position[2]),
            q,
        ),
        linear_velocity: Vector3::from(m.linear_velocity),
        angular_velocity: Vector3::from(m.angular_velocity),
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

/// The cutter side of the lock-step protocol around an engine.
pub struct CutterLoop {
    /// The engine being driven.
    pub engine: Box<dyn CutterEngine>,
}

impl StepLoop for CutterLoop {
    type Error = NodeError;

    fn run<T: Transport>(
        &mut self,
        ep: &mut Endpoint<T>,
        start: &Control,
    ) -> Result<u64, NodeError> {
        if start.reset != 0 {
            self.engine.reset(start.dt);
        }
        let before = self.engine.diagnostics();
        for n in 0..start.steps {
            let tcp = ep.recv_tcp(n)?;
            let r = self
                .engine
                .step(&tool_state(&tcp))
                .map_err(|source| NodeError::Engine { step: n, source })?;
            let msg = Message::Force(milling_force(ep.header(n, tcp.header.time), &r));
            ep.send_step(&msg, Role::Robot, n, n + 1 == start.steps)?;
        }
        warn_diagnostics(self.engine.as_ref(), &before, start.steps);
        Ok(start.steps)
    }
}

/// Standalone mode: the forces for a sequence of tool states (from a pose CSV).
pub fn run_standalone(
    engine: &mut dyn CutterEngine,
    poses: &[TcpState],
    dt: f64,
) -> Result<Vec<MillingForce>, NodeError> {
    engine.reset(dt);
    let forces = poses
        .iter()
        .map(|p| {
            let step = p.header.step;
            let r = engine
                .step(&tool_state(p))
                .map_err(|source| NodeError::Engine { step, source })?;
            Ok(milling_force(
                Header::new(Role::Cutter, 0, step, p.header.time),
                &r,
            ))
        })
        .collect::<Result<Vec<_>, NodeError>>()?;
    warn_diagnostics(engine, &EngineDiagnostics::default(), poses.len() as u64);
    Ok(forces)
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
