//! Analytic engine: kinematic uncut chip thickness h = f_z·sin φ (Altintas, *Manufacturing Automation*,
//! 2nd ed., §2.3) for a feed through a box stock, forces by the mechanistic model of Eqs. 2–4
//! ([`crate::mechanistic`]).
//!
//! # Chip thickness and immersion angle
//! For slice k at height u_k above the tip, let v_k = v + ω × (−u_k·â) be the velocity of the tool axis point of
//! that slice (â = +z_tcp in the world frame, spindle rotation excluded) and v_⊥ = v_k − (v_k·â)â its part
//! perpendicular to the axis; f̂ = v_⊥/|v_⊥| is the feed direction. The immersion angle φ of an edge element is
//! the angle, measured in the cutting direction (clockwise seen from the spindle, Altintas' convention), from the
//! direction n̂ = â × f̂ … i.e. Altintas' +y axis for a feed along +x … to the element's outward radial direction
//! e_r, so that sin φ = e_r·f̂ (φ = 0: edge at the side where an up-milling cut starts; φ = 90°: edge pointing
//! along the feed; φ = 180°: exit side of down milling). The chip thickness is
//!
//! h_j = f_z,j · sin φ,  with f_z,j = |v_⊥| · pitch_j / Ω
//!
//! (pitch_j = the angle from the previous flute, so variable pitch changes the chip load per tooth).
//!
//! # Engagement
//! An element cuts when it is on the leading half (sin φ > 0, i.e. h > 0) and its edge segment — the points
//! at its angle θ over the slice's heights u ∈ [k·dz, (k+1)·dz] — meets the stock box. The segment is clipped
//! to the box exactly (slab clipping: it is a straight segment, for any tool tilt); the force counts by the
//! fraction of the slice's height inside (Eq. 2 with w, [`crate::mechanistic`]), applied at the middle of the
//! part inside, so the force is continuous in the axial depth and linear in it for a flat floor or top face.
//! Entry and exit transitions and up / down milling then follow from where the box is.
//!
//! # Limitations
//! The material is the *raw box*: the model assumes that the material behind the tool was removed by the tool
//! itself during a straight feed (no previous passes, no change of feed direction within one tooth period, no
//! deflection history; v_⊥ = 0, a plunge, gives no force). The dexel engine has none of these limitations.
//!
//! # Removed volume
//! For a straight feed the volume swept per unit time by slice k is |v_⊥|·∫ w_k(u) du over the slice, where
//! w_k(u) is the width, across the feed (along n̂), of the part of the leading half circle at height u that lies
//! inside the box. w is computed exactly at a height: the box faces cut the half circle at angles found in
//! closed form, and on [0, π] the n̂-coordinate R cos φ is monotonic. The slice is split at the heights where
//! the tool axis crosses a face plane of the box (exact for the faces perpendicular to the tool axis — the floor
//! and top face of the usual cut — and continuous in the depth otherwise) and w taken at the middle of each
//! part. `removed_volume = dt·Σ_k |v_⊥,k|·Σ_parts w·Δu` (material above the sliced band is not counted).

use nalgebra::{Point3, Vector3};

use crate::engine::{CutResult, CutterEngine, ToolState};
use crate::error::CutterError;
use crate::mechanistic::{MechanisticModel, WrenchSum};
pub use crate::stock::StockBox;
use crate::tool::{CuttingCoefficients, CuttingParameters, Tool};

/// Analytic cutting engine (immutable model + per-step buffers).
#[derive(Debug, Clone)]
pub struct AnalyticEngine {
    model: MechanisticModel,
    stock: StockBox,
    dt: f64,
    chips: Vec<f64>,
    angles: Vec<f64>,
}

impl AnalyticEngine {
    /// Build from a validated tool, coefficients, cutting parameters and stock box; time step 1e-4 s until
    /// [`CutterEngine::reset`] sets it.
    pub fn new(
        tool: Tool,
        coefficients: CuttingCoefficients,
        parameters: CuttingParameters,
        stock: StockBox,
    ) -> Result<Self, CutterError> {
        stock.validate()?;
        let model = MechanisticModel::new(tool, coefficients, parameters)?;
        let n = model.n_elements();
        Ok(Self {
            model,
            stock,
            dt: 1e-4,
            chips: vec![0.0; n],
            angles: vec![0.0; n],
        })
    }

    /// The mechanistic model.
    pub fn model(&self) -> &MechanisticModel {
        &self.model
    }
    /// Chip thickness of every element at the last step (m), index j·n_slices + k.
    pub fn chip_thickness(&self) -> &[f64] {
        &self.chips
    }
    /// Angular position θ of every element at the last step (rad, TCP frame, unwrapped), same indexing.
    pub fn element_angles(&self) -> &[f64] {
        &self.angles
    }
}

/// Width across the feed (along `n`) of the part of the half circle c + R(sin φ·f + cos φ·n), φ ∈ [0, π],
/// that lies inside `stock` (exact; `f`, `n` orthonormal).
pub fn front_arc_width(
    c: &Vector3<f64>,
    f: &Vector3<f64>,
    n: &Vector3<f64>,
    radius: f64,
    stock: &StockBox,
) -> f64 {
    use std::f64::consts::PI;
    let mut cuts = [0.0f64; 14];
    let mut m = 0;
    cuts[m] = 0.0;
    m += 1;
    cuts[m] = PI;
    m += 1;
    for i in 0..3 {
        let amp = radius * (f[i] * f[i] + n[i] * n[i]).sqrt();
        if amp < 1e-15 {
            continue;
        }
        let delta = n[i].atan2(f[i]);
        for bound in [stock.min[i], stock.max[i]] {
            let rhs = (bound - c[i]) / amp;
            if rhs.abs() > 1.0 {
                continue;
            }
            let a = rhs.asin();
            for phi in [a - delta, PI - a - delta] {
                let p = phi.rem_euclid(2.0 * PI);
                if p > 0.0 && p < PI {
                    cuts[m] = p;
                    m += 1;
                }
            }
        }
    }
    let cuts = &mut cuts[..m];
    cuts.sort_unstable_by(f64::total_cmp);
    let mut width = 0.0;
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b - a <= 0.0 {
            continue;
        }
        let mid = 0.5 * (a + b);
        let p = c + radius * (mid.sin() * f + mid.cos() * n);
        if stock.contains(&Point3::from(p)) {
            width += radius * (a.cos() - b.cos());
        }
    }
    width
}

/// The part [a, b] of u ∈ [u0, u1] where `base − u·axis` lies inside `stock` (slab clipping of a segment);
/// `None` when it misses or meets only a face (a part shorter than 1e-12 m: the round-off of a face that
/// coincides with a slice boundary).
pub fn clip_to_box(
    base: &Vector3<f64>,
    axis: &Vector3<f64>,
    u0: f64,
    u1: f64,
    stock: &StockBox,
) -> Option<(f64, f64)> {
    let (mut a, mut b) = (u0, u1);
    for i in 0..3 {
        let d = -axis[i];
        if d.abs() < 1e-15 {
            if base[i] < stock.min[i] || base[i] > stock.max[i] {
                return None;
            }
            continue;
        }
        let (t0, t1) = ((stock.min[i] - base[i]) / d, (stock.max[i] - base[i]) / d);
        a = a.max(t0.min(t1));
        b = b.min(t0.max(t1));
    }
    (b - a > 1e-12).then_some((a, b))
}

/// ∫ w(u) du over u ∈ [u0, u1] of the front-arc width ([`front_arc_width`]) on the slice of the tool axis
/// `tip − u·axis`, split at the heights where the axis crosses a face plane of `stock`.
#[allow(clippy::too_many_arguments)]
fn front_arc_area(
    tip: &Vector3<f64>,
    axis: &Vector3<f64>,
    u0: f64,
    u1: f64,
    f: &Vector3<f64>,
    n: &Vector3<f64>,
    radius: f64,
    stock: &StockBox,
) -> f64 {
    let mut cuts = [0.0f64; 8];
    cuts[0] = u0;
    let mut m = 1;
    for i in 0..3 {
        if axis[i].abs() < 1e-12 {
            continue;
        }
        for bound in [stock.min[i], stock.max[i]] {
            let u = (tip[i] - bound) / axis[i];
            if u > u0 && u < u1 {
                cuts[m] = u;
                m += 1;
            }
        }
    }
    cuts[m] = u1;
    m += 1;
    let cuts = &mut cuts[..m];
    cuts.sort_unstable_by(f64::total_cmp);
    let mut area = 0.0;
    for w in cuts.windows(2) {
        if w[1] > w[0] {
            let c = tip - 0.5 * (w[0] + w[1]) * axis;
            area += (w[1] - w[0]) * front_arc_width(&c, f, n, radius, stock);
        }
    }
    area
}

pub(crate) fn check_state(state: &ToolState) -> Result<(), CutterError> {
    let q = state.pose.rotation.quaternion();
    let finite = state.time.is_finite()
        && state.pose.translation.vector.iter().all(|v| v.is_finite())
        && q.coords.iter().all(|v| v.is_finite())
        && state.linear_velocity.iter().all(|v| v.is_finite())
        && state.angular_velocity.iter().all(|v| v.is_finite());
    if finite {
        Ok(())
    } else {
        Err(CutterError::InvalidInput {
            time: state.time,
            reason: "non-finite pose, velocity or time".into(),
        })
    }
}

impl CutterEngine for AnalyticEngine {
    fn snapshot(&self) -> Option<Box<dyn CutterEngine>> {
        Some(Box::new(self.clone()))
    }

    fn name(&self) -> &'static str {
        "analytic"
    }

    fn reset(&mut self, dt: f64) {
        self.dt = dt;
        self.chips.fill(0.0);
    }

    fn step(&mut self, state: &ToolState) -> Result<CutResult, CutterError> {
        check_state(state)?;
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(CutterError::InvalidInput {
                time: state.time,
                reason: format!("time step dt = {}", self.dt),
            });
        }
        let m = &self.model;
        let rot = state.pose.rotation;
        let tip = state.pose.translation.vector;
        let axis = rot * Vector3::z();
        let omega = m.spindle_speed();
        if state
            .spindle_speed
            .is_some_and(|w| (w - omega).abs() > 1e-9 * omega)
        {
            return Err(CutterError::InvalidInput {
                time: state.time,
                reason: format!(
                    "the analytic engine cuts at the job's spindle speed ({omega} rad/s); this step asks for \
                     {:?} rad/s: use the dexel engine",
                    state.spindle_speed
                ),
            });
        }
        let spindle_angle = omega * state.time;
        let ns = m.n_slices();
        let dz = m.slice_thickness();
        let radius = m.radius();
        let mut sum = WrenchSum::default();
        let mut max_h = 0.0f64;
        let mut volume_rate = 0.0;
        for k in 0..ns {
            let lever = -m.slice_height(k) * axis;
            let vk = state.linear_velocity + state.angular_velocity.cross(&lever);
            let v_perp = vk - vk.dot(&axis) * axis;
            let speed = v_perp.norm();
            if speed < 1e-12 {
                for j in 0..m.n_flutes() {
                    self.chips[j * ns + k] = 0.0;
                    self.angles[j * ns + k] = m.element_angle(j, k, spindle_angle);
                }
                continue;
            }
            let f_hat = v_perp / speed;
            let n_hat = axis.cross(&f_hat);
            let (u0, u1) = m.slice_bounds(k);
            volume_rate +=
                speed * front_arc_area(&tip, &axis, u0, u1, &f_hat, &n_hat, radius, &self.stock);
            for j in 0..m.n_flutes() {
                let fz = speed * m.preceding_pitch(j) / omega;
                let theta = m.element_angle(j, k, spindle_angle);
                let e_r = rot * Vector3::new(theta.cos(), theta.sin(), 0.0);
                let sin_phi = e_r.dot(&f_hat);
                let inside = if sin_phi > 0.0 {
                    clip_to_box(&(tip + radius * e_r), &axis, u0, u1, &self.stock)
                } else {
                    None
                };
                let h = if inside.is_some() { fz * sin_phi } else { 0.0 };
                self.chips[j * ns + k] = h;
                self.angles[j * ns + k] = theta;
                if let (Some((a, b)), true) = (inside, h > 0.0) {
                    let f = m.element_force_tcp(h, theta, (b - a) / dz);
                    sum.add(&m.element_position_tcp_at(0.5 * (a + b), theta), &f);
                    max_h = max_h.max(h);
                }
            }
        }
        let (force, moment) = sum.to_world(&state.pose);
        Ok(CutResult {
            force,
            moment,
            in_cut: max_h > 0.0,
            max_chip_thickness: max_h,
            removed_volume: volume_rate * self.dt,
        })
    }
}
