//! Tri-dexel cutting engine: the engine type, its parameters and its per-step [`CutterEngine`] implementation
//! (paper §2.1, Eqs. 2–4; the dexel chip extraction of ref. 23): each step reads the uncut chip thickness from the
//! dexels at the current pose ([`chips`](super::chips)), sums the forces of the shared mechanistic model over the
//! edge elements (Eqs. 2–4), then removes the material swept by the edges from the previous pose to the current
//! one ([`removal`](super::removal)).
//!
//! The method and its accuracy are documented with the code that implements it: material removal per step in
//! [`removal`](super::removal), chip thickness per edge element in [`chips`](super::chips).
//!
//! # Supported motions
//! The tool axis must be within 20° of a world axis (vertical or horizontal milling, with small tilts); at most
//! [`MAX_SUBSTEPS`] sub-steps per step. Material deeper than the band inside the tool (a tool started inside
//! the stock) is not removed and is counted by [`DexelEngine::deep_material_hits`]. Only the peripheral edges
//! are modelled (Eq. 2): the end face neither cuts nor produces force, so plunging and ramping are not
//! supported (the tip plane bounds the removal: the floor is left exactly at the tip). The tool body is the
//! fluted cylinder; the shank does not remove material. Material above the sliced band is removed without force
//! and reported by [`DexelEngine::unsliced_removed_volume`].

use std::f64::consts::PI;

use nalgebra::{Isometry3, Translation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::analytic::check_state;
use crate::engine::{CutResult, CutterEngine, EngineDiagnostics, ToolState};
use crate::error::CutterError;
use crate::mechanistic::{MechanisticModel, WrenchSum};
use crate::stock::StockBox;
use crate::tool::{CuttingCoefficients, CuttingParameters, Tool};

use super::frame::Frame;
use super::grid::TriDexel;
use super::mesh::TriangleMesh;

/// Largest number of removal sub-steps per step.
pub const MAX_SUBSTEPS: usize = 256;
const MAX_TILT_COS: f64 = 0.939_692_620_785_908_4; // cos 20°

/// Parameters of the tri-dexel engine.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DexelParameters {
    /// Nominal dexel spacing (m), the same on the three axes (adjusted per axis to tile the stock exactly).
    /// Default 0.2e-3 (0.2 mm). Study (`tests/dexel_convergence.rs`, paper's case, straight half-immersion
    /// up-milling pass; run `spacing_study` for the figures at 0.8 … 0.05 mm): at 0.2 mm the chip RMS error vs
    /// f_z·sin φ is 0.54 % of f_z and the mean force 0.42 % from the kinematic closed form (most of which is the
    /// second-order chip term the dexels capture), the removed volume exact; memory 32 bytes per ray (4.3 MB for
    /// the case's 60 × 50 × 22 mm stock at 0.2 mm, ×4 per halving of the spacing).
    pub spacing: f64,
    /// Largest spindle rotation per removal sub-step (rad). Default 10° (1 sub-step at 11 250 rpm, dt = 1e-4 s,
    /// i.e. 6.75° per step). The surface each flute leaves is placed at the pose of its passage (per-angle pose,
    /// [`removal`](super::removal)), so more sub-steps refine only the interpolation of a tilt.
    pub max_substep_angle: f64,
    /// Smallest width of the annular band next to the edges that is swept (m). Default 0.1e-3.
    pub min_band_width: f64,
    /// Chip thickness below which an edge element is taken as not cutting (m). Default 1e-6 (1 µm, 1 % of the
    /// case's f_z): it removes the spurious sub-micron contacts that the dexel surface (±|v|·dt/2M) produces where
    /// the edge grazes the previous tooth's surface (φ ≈ 0 in up-milling), which would otherwise carry a full
    /// edge force K_e·dS each.
    pub min_chip_thickness: f64,
}

impl Default for DexelParameters {
    fn default() -> Self {
        Self {
            spacing: 0.2e-3,
            max_substep_angle: 10f64.to_radians(),
            min_band_width: 0.1e-3,
            min_chip_thickness: 1e-6,
        }
    }
}

impl DexelParameters {
    /// Check the fields.
    pub fn validate(&self) -> Result<(), CutterError> {
        let bad = |name: &str, v: f64, r: &str| CutterError::InvalidParameter {
            name: format!("dexel.{name}"),
            value: v.to_string(),
            reason: r.into(),
        };
        if !(self.spacing.is_finite() && self.spacing > 0.0) {
            return Err(bad("spacing", self.spacing, "must be finite and > 0 (m)"));
        }
        if !(self.max_substep_angle.is_finite()
            && self.max_substep_angle > 0.0
            && self.max_substep_angle < 0.5 * PI)
        {
            return Err(bad(
                "max_substep_angle",
                self.max_substep_angle,
                "must be in (0, 90°) (rad)",
            ));
        }
        if !(self.min_band_width.is_finite() && self.min_band_width > 0.0) {
            return Err(bad(
                "min_band_width",
                self.min_band_width,
                "must be finite and > 0 (m)",
            ));
        }
        if !(self.min_chip_thickness.is_finite() && self.min_chip_thickness >= 0.0) {
            return Err(bad(
                "min_chip_thickness",
                self.min_chip_thickness,
                "must be finite and ≥ 0 (m)",
            ));
        }
        Ok(())
    }
}

/// Tri-dexel cutting engine.
#[derive(Debug, Clone)]
pub struct DexelEngine {
    pub(super) model: MechanisticModel,
    /// The tool table: (T number, model) of the tools a program may change to; the job's `[tool]` (T 0) is the
    /// model built with the engine.
    tools: Vec<(u32, MechanisticModel)>,
    /// T number of the active model.
    active_tool: u32,
    /// Spindle phase bookkeeping: the angle `phase0` (rad) at the time `t_change` (s) of the last speed change
    /// and the speed since (rad/s); the angle at t is phase0 + ω·(t − t_change) (= Ω·t without any change).
    phase0: f64,
    t_change: f64,
    omega: Option<f64>,
    pub(super) params: DexelParameters,
    pub(super) dexel: TriDexel,
    dt: f64,
    prev: Option<(f64, Isometry3<f64>)>,
    pub(super) chips: Vec<f64>,
    pub(super) angles: Vec<f64>,
    /// Fraction of each element's slice height in material, and the height above the tip of the middle of
    /// that part (m), from the last chip measurement.
    pub(super) fractions: Vec<f64>,
    pub(super) levers: Vec<f64>,
    pub(super) deep_hits: u64,
    pub(super) unsliced: f64,
}

/// Which world axis the tool axis is aligned with.
fn aligned_axis(axis: &Vector3<f64>, time: f64) -> Result<usize, CutterError> {
    let g = axis.iamax();
    if axis[g].abs() < MAX_TILT_COS {
        return Err(CutterError::InvalidInput {
            time,
            reason: format!(
                "tool axis {:?} is more than 20° from a world axis: the dexel engine supports vertical or horizontal \
                 tools with small tilts",
                axis.as_slice()
            ),
        });
    }
    Ok(g)
}

impl DexelEngine {
    /// Full box stock discretised at `dexel.spacing`; time step 1e-4 s until [`CutterEngine::reset`].
    pub fn new(
        tool: Tool,
        coefficients: CuttingCoefficients,
        parameters: CuttingParameters,
        stock: StockBox,
        dexel: DexelParameters,
    ) -> Result<Self, CutterError> {
        dexel.validate()?;
        let grid = TriDexel::new(stock, dexel.spacing)?;
        Self::with_workpiece(tool, coefficients, parameters, grid, dexel)
    }

    /// Closed mesh stock ([`TriDexel::from_mesh`]) discretised at `dexel.spacing`; [`CutterEngine::reset`]
    /// restores the mesh stock.
    pub fn from_mesh(
        tool: Tool,
        coefficients: CuttingCoefficients,
        parameters: CuttingParameters,
        mesh: &TriangleMesh,
        dexel: DexelParameters,
    ) -> Result<Self, CutterError> {
        dexel.validate()?;
        let grid = TriDexel::from_mesh(mesh, dexel.spacing)?;
        Self::with_workpiece(tool, coefficients, parameters, grid, dexel)
    }

    /// The engine over a given workpiece (its own spacing is used; `dexel.spacing` is only validated).
    /// [`CutterEngine::reset`] restores the workpiece's initial stock ([`TriDexel::reset`]: the full box, or the
    /// mesh stock), not its state when passed here.
    pub fn with_workpiece(
        tool: Tool,
        coefficients: CuttingCoefficients,
        parameters: CuttingParameters,
        workpiece: TriDexel,
        dexel: DexelParameters,
    ) -> Result<Self, CutterError> {
        dexel.validate()?;
        let model = MechanisticModel::new(tool, coefficients, parameters)?;
        let n = model.n_elements();
        Ok(Self {
            tools: vec![(0, model.clone())],
            active_tool: 0,
            phase0: 0.0,
            t_change: 0.0,
            omega: None,
            model,
            params: dexel,
            dexel: workpiece,
            dt: 1e-4,
            prev: None,
            chips: vec![0.0; n],
            angles: vec![0.0; n],
            fractions: vec![0.0; n],
            levers: vec![0.0; n],
            deep_hits: 0,
            unsliced: 0.0,
        })
    }

    /// Add the model of tool T `number` (≥ 1) to the tool table: a step whose [`ToolState::tool`] is `number`
    /// cuts with it (the tool change of the program's `T… M6`); the stock is shared by every tool.
    pub fn add_tool(&mut self, number: u32, model: MechanisticModel) -> Result<(), CutterError> {
        if number == 0 || self.tools.iter().any(|(n, _)| *n == number) {
            return Err(CutterError::InvalidParameter {
                name: "tool number".into(),
                value: number.to_string(),
                reason: "a T number ≥ 1 not yet in the engine's tool table".into(),
            });
        }
        self.tools.push((number, model));
        Ok(())
    }

    /// Switch to the tool and spindle speed a step asks for (module doc: tools and spindle).
    fn set_machine(&mut self, state: &ToolState, t_prev: f64) -> Result<f64, CutterError> {
        // Without a tool table the job's [tool] is every tool.
        if state.tool != self.active_tool && self.tools.len() > 1 {
            let Some((_, m)) = self.tools.iter().find(|(n, _)| *n == state.tool) else {
                return Err(CutterError::InvalidInput {
                    time: state.time,
                    reason: format!(
                        "tool T{} is not in the cutter's tool table (T numbers {:?}; 0 = the job's [tool])",
                        state.tool,
                        self.tools.iter().map(|t| t.0).collect::<Vec<_>>()
                    ),
                });
            };
            self.model = m.clone();
            self.active_tool = state.tool;
            let n = self.model.n_elements();
            self.chips = vec![0.0; n];
            self.angles = vec![0.0; n];
            self.fractions = vec![0.0; n];
            self.levers = vec![0.0; n];
        }
        let omega = state
            .spindle_speed
            .unwrap_or(self.tools[0].1.spindle_speed());
        if !(omega.is_finite() && omega >= 0.0) {
            return Err(CutterError::InvalidInput {
                time: state.time,
                reason: format!("spindle speed {omega} rad/s: a clockwise speed ≥ 0 is simulated"),
            });
        }
        let current = self.omega.unwrap_or(self.tools[0].1.spindle_speed());
        // The same speed written another way (S in rpm vs the job's rpm) is no change.
        if (omega - current).abs() > 1e-12 * current.max(omega) {
            self.phase0 += current * (t_prev - self.t_change);
            self.t_change = t_prev;
            self.omega = Some(omega);
        }
        Ok(omega)
    }

    /// Spindle angle (rad) at time t under the current speed.
    fn spindle_angle(&self, t: f64, omega: f64) -> f64 {
        // Without a speed change (phase0 = 0, t_change = 0) this is exactly Ω·t.
        self.phase0 + omega * (t - self.t_change)
    }

    /// The mechanistic model.
    pub fn model(&self) -> &MechanisticModel {
        &self.model
    }
    /// The dexel parameters.
    pub fn parameters(&self) -> &DexelParameters {
        &self.params
    }
    /// The workpiece.
    pub fn workpiece(&self) -> &TriDexel {
        &self.dexel
    }
    /// Chip thickness of every element at the last step (m), index j·n_slices + k.
    pub fn chip_thickness(&self) -> &[f64] {
        &self.chips
    }
    /// Angular position θ of every element at the last step (rad, TCP frame, unwrapped), same indexing.
    pub fn element_angles(&self) -> &[f64] {
        &self.angles
    }
    /// How often an element met material deeper than the swept band (should stay 0).
    pub fn deep_material_hits(&self) -> u64 {
        self.deep_hits
    }
    /// Volume removed above the sliced band since reset (m³): material that produced no force.
    pub fn unsliced_removed_volume(&self) -> f64 {
        self.unsliced
    }

    /// Whether the box bounding the tool body at both poses (hence the straight motion between them) meets the
    /// stock.
    fn path_may_touch_stock(&self, a: &Isometry3<f64>, b: &Isometry3<f64>) -> bool {
        self.path_may_touch_stock_within(a, b, 0.0)
    }

    /// [`DexelEngine::path_may_touch_stock`] with the box grown by `margin` (m) on every side.
    fn path_may_touch_stock_within(
        &self,
        a: &Isometry3<f64>,
        b: &Isometry3<f64>,
        margin: f64,
    ) -> bool {
        let r = self.model.radius();
        let len = self.model.tool().flute_length;
        let stock = self.dexel.stock();
        let (mut lo, mut hi) = (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        );
        for pose in [a, b] {
            let f = Frame::new(pose);
            for p in [f.tip, f.tip - len * f.axis] {
                lo = lo.inf(&p.add_scalar(-r - margin));
                hi = hi.sup(&p.add_scalar(r + margin));
            }
        }
        (0..3).all(|i| hi[i] >= stock.min[i] && lo[i] <= stock.max[i])
    }
}

impl CutterEngine for DexelEngine {
    fn snapshot(&self) -> Option<Box<dyn CutterEngine>> {
        Some(Box::new(self.clone()))
    }

    fn name(&self) -> &'static str {
        "dexel"
    }

    fn export_stl(
        &self,
        path: &std::path::Path,
        frame: &super::stl::StlFrame,
    ) -> Result<(), CutterError> {
        self.workpiece().write_stl(path, frame)
    }

    fn diagnostics(&self) -> EngineDiagnostics {
        EngineDiagnostics {
            deep_material_hits: self.deep_hits,
            unsliced_removed_volume: self.unsliced,
        }
    }

    fn reset(&mut self, dt: f64) {
        self.dt = dt;
        self.dexel.reset();
        self.prev = None;
        if self.active_tool != 0 {
            self.model = self.tools[0].1.clone();
            self.active_tool = 0;
            let n = self.model.n_elements();
            self.chips = vec![0.0; n];
            self.angles = vec![0.0; n];
            self.fractions = vec![0.0; n];
            self.levers = vec![0.0; n];
        }
        (self.phase0, self.t_change, self.omega) = (0.0, 0.0, None);
        self.chips.fill(0.0);
        self.deep_hits = 0;
        self.unsliced = 0.0;
    }

    fn step(&mut self, state: &ToolState) -> Result<CutResult, CutterError> {
        check_state(state)?;
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(CutterError::InvalidInput {
                time: state.time,
                reason: format!("time step dt = {}", self.dt),
            });
        }
        let cur = Frame::new(&state.pose);
        let g_axis = aligned_axis(&cur.axis, state.time)?;
        let (t_prev, pose_prev) = self.prev.unwrap_or_else(|| {
            let back = Translation3::from(-state.linear_velocity * self.dt);
            (state.time - self.dt, back * state.pose)
        });
        if state.time <= t_prev {
            return Err(CutterError::InvalidInput {
                time: state.time,
                reason: format!("time does not increase (previous step at {t_prev} s)"),
            });
        }
        let omega = self.set_machine(state, t_prev)?;
        if omega == 0.0 {
            // Spindle stopped: nothing is cut; a tool that reaches the stock would crash into it.
            if self.path_may_touch_stock(&pose_prev, &state.pose) {
                return Err(CutterError::InvalidInput {
                    time: state.time,
                    reason: "the tool reaches the stock with the spindle stopped (M5)".into(),
                });
            }
            self.prev = Some((state.time, state.pose));
            self.chips.fill(0.0);
            return Ok(CutResult::default());
        }
        let spindle = self.spindle_angle(state.time, omega);
        let spindle_prev = self.spindle_angle(t_prev, omega);
        // band: largest per-tooth feed of the slices' axis points
        let max_pitch = self
            .model
            .tool()
            .pitch_angles
            .iter()
            .copied()
            .fold(0.0, f64::max);
        let mut vmax: f64 = 0.0;
        for u in [0.0, self.model.parameters().sliced_height] {
            let vk = state.linear_velocity + state.angular_velocity.cross(&(-u * cur.axis));
            vmax = vmax.max((vk - vk.dot(&cur.axis) * cur.axis).norm());
        }
        let sp = self.dexel.spacing();
        let spacing = sp[0].max(sp[1]).max(sp[2]);
        let band = (self
            .params
            .min_band_width
            .max(1.5 * vmax * max_pitch / omega + spacing))
        .min(self.model.radius());
        // chip thickness from the dexels, forces through the shared mechanistic model
        // Away from the stock no element meets material and the sweep removes nothing: both are skipped (the
        // same results). The margin covers what the sweep reaches beyond the two poses' tool boxes: the
        // per-angle shift of an endpoint (≤ 2.75 × the travel: |τ| ≤ 0.55, |n·e| ≥ 0.2), the interpolated
        // axis' bow between two tool axes (≤ L·(1 − a₀·a₁)), and 1 mm to spare.
        let travel = (state.pose.translation.vector - pose_prev.translation.vector).norm();
        let bow = 1.0 - Frame::new(&pose_prev).axis.dot(&cur.axis);
        let near = self.path_may_touch_stock_within(
            &pose_prev,
            &state.pose,
            1e-3 + 3.0 * travel + self.model.tool().flute_length * bow,
        );
        if near {
            self.measure_chips(&cur, g_axis, spindle, band);
        } else {
            self.no_chips(spindle);
        }
        let m = &self.model;
        let ns = m.n_slices();
        let mut sum = WrenchSum::default();
        let mut max_h = 0.0f64;
        for j in 0..m.n_flutes() {
            for k in 0..ns {
                let h = self.chips[j * ns + k];
                if h > 0.0 {
                    let (theta, w, u) = (
                        self.angles[j * ns + k],
                        self.fractions[j * ns + k],
                        self.levers[j * ns + k],
                    );
                    sum.add(
                        &m.element_position_tcp_at(u, theta),
                        &m.element_force_tcp(h, theta, w),
                    );
                    max_h = max_h.max(h);
                }
            }
        }
        let (force, moment) = sum.to_world(&state.pose);
        // removal from the previous to the current pose
        let n_angle = ((spindle - spindle_prev) / self.params.max_substep_angle).ceil();
        let n_trans = (travel / (0.25 * band)).ceil();
        let mut n_sub = n_angle.max(n_trans).max(1.0);
        if !near
            || (n_sub > MAX_SUBSTEPS as f64 && !self.path_may_touch_stock(&pose_prev, &state.pose))
        {
            // a jump through the air (e.g. the approach): nothing to remove
            n_sub = 0.0;
        }
        if n_sub > MAX_SUBSTEPS as f64 {
            return Err(CutterError::InvalidInput {
                time: state.time,
                reason: format!(
                    "step too large for the dexel sweep: {n_sub} sub-steps needed (travel {travel} m, spindle turn {} rad)",
                    spindle - spindle_prev
                ),
            });
        }
        let n_sub = n_sub as usize;
        let mut removed = [0.0; 3];
        let shift =
            (state.pose.translation.vector - pose_prev.translation.vector) / n_sub.max(1) as f64;
        for i in 0..n_sub {
            let ta = i as f64 / n_sub as f64;
            let tb = (i + 1) as f64 / n_sub as f64;
            let tm = 0.5 * (ta + tb);
            let tr = pose_prev
                .translation
                .vector
                .lerp(&state.pose.translation.vector, tm);
            let rot = pose_prev.rotation.nlerp(&state.pose.rotation, tm);
            let f = Frame::new(&Isometry3::from_parts(Translation3::from(tr), rot));
            let th0 = spindle_prev + ta * (spindle - spindle_prev);
            let th1 = spindle_prev + tb * (spindle - spindle_prev);
            self.sweep(&f, g_axis, th0, th1, band, &shift, &mut removed);
        }
        self.prev = Some((state.time, state.pose));
        Ok(CutResult {
            force,
            moment,
            in_cut: max_h > 0.0,
            max_chip_thickness: max_h,
            // the grid along the tool axis is exact along it (the floor is the tip plane, wherever it falls
            // between rows); the perpendicular grids quantise the floor to their rows (±1.7 % with the floor
            // 0.05 mm off a row)
            removed_volume: removed[g_axis],
        })
    }
}
