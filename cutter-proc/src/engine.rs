//! The cutting-engine interface shared by every engine (analytic, tri-dexel).
//!
//! Strong explicit coupling (paper §2.1): at step n the engine receives the actual TCP state of the robot,
//! removes material (dexel engine) and returns the milling wrench F_n (Eqs. 2–4) that drives the robot's next step.
//!
//! Frames: the TCP frame sits at the tool tip centre, +z along the tool axis from the spindle toward the tip;
//! the spindle turns right-handed about +z_tcp. Outputs are in the world frame, SI units.

use nalgebra::{Isometry3, Vector3};

use crate::error::CutterError;

/// The state of the tool received from the robot at t_n.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolState {
    /// Simulation time t_n (s); the spindle angle is Ω·t_n (deterministic).
    pub time: f64,
    /// Actual pose `world_from_tcp`.
    pub pose: Isometry3<f64>,
    /// Actual linear velocity of the TCP (m/s, world).
    pub linear_velocity: Vector3<f64>,
    /// Actual angular velocity of the tool frame, spindle rotation excluded (rad/s, world).
    pub angular_velocity: Vector3<f64>,
    /// Active tool: the program's T number (0: the job's `[tool]`, before any tool change).
    pub tool: u32,
    /// Spindle speed the program commands (rad/s, clockwise; `Some(0.0)` stopped); `None`: the engine's own
    /// (the job's `cutting.spindle_speed_rpm`).
    pub spindle_speed: Option<f64>,
}

/// What an engine returns for one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CutResult {
    /// Force ON the tool by the workpiece (N, world).
    pub force: Vector3<f64>,
    /// Moment of that force about the TCP point (N·m, world).
    pub moment: Vector3<f64>,
    /// True when at least one edge element cuts material.
    pub in_cut: bool,
    /// Largest uncut chip thickness over the edge elements this step (m).
    pub max_chip_thickness: f64,
    /// Volume removed this step (m³); the analytic engine reports the kinematic removal rate × dt.
    pub removed_volume: f64,
}

/// Counters of situations outside an engine's model, accumulated since its last reset (all should stay 0).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EngineDiagnostics {
    /// Times an edge element met material deeper than the swept band inside the tool (dexel engine: a tool
    /// started or jumped inside the stock); its chip thickness was clamped to the band.
    pub deep_material_hits: u64,
    /// Volume removed above the sliced band (m³): material cut without producing any force (raise the sliced
    /// height).
    pub unsliced_removed_volume: f64,
}

impl EngineDiagnostics {
    /// Whether every counter is 0.
    pub fn is_clean(&self) -> bool {
        self.deep_material_hits == 0 && self.unsliced_removed_volume == 0.0
    }
}

/// A cutting engine.
pub trait CutterEngine: Send {
    /// Short name (`"analytic"`, `"dexel"`), for logs.
    fn name(&self) -> &'static str;
    /// Restore the initial stock and forget the previous pose (start of a new run); `dt` is the time step (s).
    fn reset(&mut self, dt: f64);
    /// Compute the milling wrench for the tool state at t_n (and remove material).
    fn step(&mut self, state: &ToolState) -> Result<CutResult, CutterError>;
    /// A copy of the engine with its complete state (the stock and its history, the last pose): a checkpoint
    /// that continues exactly as the original would. `None` for an engine that cannot be copied (the cutter
    /// process then declares no checkpoints).
    fn snapshot(&self) -> Option<Box<dyn CutterEngine>> {
        None
    }
    /// Counters of situations outside the engine's model since the last reset (default: none tracked).
    fn diagnostics(&self) -> EngineDiagnostics {
        EngineDiagnostics::default()
    }
    /// Export the machined workpiece as a binary STL surface in `frame` (the binary: mm in the job's program
    /// frame). Engines without a workpiece model say so.
    fn export_stl(
        &self,
        path: &std::path::Path,
        frame: &crate::dexel::stl::StlFrame,
    ) -> Result<(), CutterError> {
        let _ = frame;
        Err(CutterError::InvalidParameter {
            name: "stl export".into(),
            value: path.display().to_string(),
            reason: format!(
                "the {} engine has no workpiece model; use the dexel engine",
                self.name()
            ),
        })
    }
}
