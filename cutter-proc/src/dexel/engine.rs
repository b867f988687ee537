//! Tri-dexel cutting engine: tooth-resolved material removal and uncut chip thickness read from the dexels,
//! forces by the shared mechanistic model (paper §2.1, Eqs. 2–4; the dexel chip extraction of ref. 23).
//!
//! # Material removal (per step, from the previous pose to the current one)
//! The material is removed by the *edges*, not by the whole tool envelope, so that the surface left by each
//! tooth is kept and the next tooth meets exactly the chip that tooth left. Between the previous state
//! (t_{n−1}, pose_{n−1}) and the current one the motion is split into M sub-steps (M ≥ Ω·dt / max_substep_angle,
//! and enough that the tool moves less than a quarter of the band width per sub-step); the pose is interpolated
//! (translation linearly, rotation by normalised quaternion interpolation ≈ slerp for the small rotations of a step), so lateral deflection and small tilts are swept. In sub-step i,
//! flute j sweeps, at every height u ∈ [0, flute_length] above the tip, the wedge of angles
//! [θ_j(u, t_i) − ε, θ_j(u, t_{i+1})] (helix lag included, ε = 5 % overlap so that no sliver survives between
//! consecutive wedges), restricted to the annulus R − w ≤ r ≤ R around the interpolated axis (mid sub-step).
//! The band width w = max(min_band_width, 1.5·f_z,max + spacing) contains every chip (h ≤ f_z), so nothing is
//! missed while only rays near the cutting edges are visited. Each ray's intersection with the wedge is exact
//! (a quadratic for the cylinder, half-planes for the wedge, planes for the tip and the flute end):
//! rays perpendicular to the tool axis take the helix lag at the height of their row; rays parallel to it get
//! the exact helical band u ∈ [(θ_a − α)/k, (θ_b − α)/k] (k = tan β / R) of their angle α.
//! The swept surface at angle θ is the circle of the mid pose of the sub-step containing the flute's passage:
//! the error is ≤ |v|·dt / (2M), zero on average (≤ 1.9 µm = 1.9 % of f_z with M = 1 in the paper's case).
//!
//! # Chip thickness per edge element (flute j, slice k)
//! Read before this step's removal, at the current pose: h = R − r_B, where B is the start, on the side of the
//! tool axis, of the material met by the element along a dexel ray, and r_B its distance to the tool axis: the
//! radial depth of material between the previous tooth's surface and the element's circle. The ray grid used is
//! the perpendicular grid most aligned with the element's radial direction e_r (dexel boundaries are exact
//! along their ray); the row is the one nearest the element's height whose point next to the element is above
//! the tip plane (a tilted tip plane crosses the rows); B is found on the two rays that bracket the element
//! across the row, each used only where its edge point lies on the fluted part; the element cuts when the nearer
//! of the two meets material (a stock face between two rays then sits on their mid-line, the cell boundary), h is
//! interpolated linearly in angle to the element's angle θ, and h below `min_chip_thickness` counts as no
//! contact. The row lies up to one spacing from the element's height and represents a whole cell across it, so
//! the material it shows must also exist *at the element's height*: that is read on the third grid, the rays
//! along the tool axis (exact along it), on the column that crosses the ray at the cell centre next to the edge
//! point inside that material, just outside the tool where possible (the uncut material, not the chip).
//! Slices above the stock's top face, or above the floor of a previous pass lying inside a cell, therefore do
//! not cut (without it an element up to one spacing above the top face read the top row: +8.8 % on the mean
//! force with the job's 2.5 mm sliced band). Errors: the
//! along-ray position is exact (f32, 7 nm), the interpolation error is O((s/R)²·f_z) (2·10⁻⁴ f_z at s = 0.2 mm),
//! the swept-surface error above, and near a face of the stock the h step is smeared over one ray spacing.
//! The dexel value is the radial distance between two circles, i.e. f_z·sin φ + f_z²·cos²φ / (2R) + …: the
//! kinematic formula misses the second term (≤ 1 µm = 1 % of f_z in the paper's case, largest at φ = 0 and
//! 180°), which the dexels capture. On the straight half-immersion pass of the paper's case the RMS difference
//! to f_z·sin φ is 0.9 % (up-milling) and 1.2 % (down-milling) of f_z at the default settings, and the mean
//! forces are within 1 % of the closed form (tests `dexel_straight_cut`, `dexel_convergence`).
//!
//! # Supported motions
//! The tool axis must be within 20° of a world axis (vertical or horizontal milling, with small tilts); at most
//! [`MAX_SUBSTEPS`] sub-steps per step. Material deeper than the band inside the tool (a tool started inside
//! the stock) is not removed and is counted by [`DexelEngine::deep_material_hits`]. Only the peripheral edges
//! are modelled (Eq. 2): the end face neither cuts nor produces force, so plunging and ramping are not
//! supported (the tip plane bounds the removal: the floor is left exactly at the tip). The tool body is the
//! fluted cylinder; the shank does not remove material. Material above the sliced band is removed without force
//! and reported by [`DexelEngine::unsliced_removed_volume`].

use std::f64::consts::{PI, TAU};

use nalgebra::{Isometry3, Translation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::analytic::check_state;
use crate::engine::{CutResult, CutterEngine, EngineDiagnostics, ToolState};
use crate::error::CutterError;
use crate::mechanistic::{MechanisticModel, WrenchSum};
use crate::stock::StockBox;
use crate::tool::{CuttingCoefficients, CuttingParameters, Tool};

use super::grid::TriDexel;

/// Largest number of removal sub-steps per step.
pub const MAX_SUBSTEPS: usize = 256;
/// Tolerance on heights above the tip (m): a row through the tip plane itself is not on the fluted part.
const U_EPS: f64 = 1e-9;
const MAX_TILT_COS: f64 = 0.939_692_620_785_908_4; // cos 20°

/// Parameters of the tri-dexel engine.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DexelParameters {
    /// Nominal dexel spacing (m), the same on the three axes (adjusted per axis to tile the stock exactly).
    /// Default 0.2e-3 (0.2 mm). Study (`tests/dexel_convergence.rs`, paper's case, straight half-immersion pass):
    /// chip RMS error vs f_z·sin φ 8.9 / 1.01 / 0.90 / 0.90 / 0.86 % of f_z and mean-force error 4.5 / 0.42 /
    /// 0.35 / 0.47 / 0.66 % at 0.8 / 0.4 / 0.2 / 0.1 / 0.05 mm (below 0.4 mm the residual is the time step, not
    /// the spacing), removed volume exact once the cut's faces fall on cell boundaries; memory 32 bytes per ray
    /// (4.3 MB for the case's 60 × 50 × 22 mm stock at 0.2 mm, ×4 per halving of the spacing).
    pub spacing: f64,
    /// Largest spindle rotation per removal sub-step (rad). Default 10° (1 sub-step at 11 250 rpm, dt = 1e-4 s,
    /// i.e. 6.75° per step: chip RMS error 0.9 % of f_z; 2.5° → 3 sub-steps, 0.56 %, about twice the time).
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

/// Tool frame vectors in the world frame.
#[derive(Debug, Clone, Copy)]
struct Frame {
    tip: Vector3<f64>,
    axis: Vector3<f64>,
    xt: Vector3<f64>,
    yt: Vector3<f64>,
}

impl Frame {
    fn new(iso: &Isometry3<f64>) -> Self {
        let r = iso.rotation;
        Self {
            tip: iso.translation.vector,
            axis: r * Vector3::z(),
            xt: r * Vector3::x(),
            yt: r * Vector3::y(),
        }
    }
    #[inline]
    fn tangent(&self, psi: f64) -> Vector3<f64> {
        let (s, c) = psi.sin_cos();
        -s * self.xt + c * self.yt
    }
}

/// [lo, hi] of the ray parameter s for which |ρ(s)| ≤ r, ρ = the part of d0 + s·e perpendicular to `a`.
#[inline]
fn chord(d0: &Vector3<f64>, e: &Vector3<f64>, a: &Vector3<f64>, r: f64) -> Option<(f64, f64)> {
    let ea = e.dot(a);
    let da = d0.dot(a);
    let qa = 1.0 - ea * ea;
    let qb = d0.dot(e) - da * ea;
    let qc = d0.norm_squared() - da * da - r * r;
    if qa < 1e-12 {
        return if qc <= 0.0 {
            Some((f64::NEG_INFINITY, f64::INFINITY))
        } else {
            None
        };
    }
    let disc = qb * qb - qa * qc;
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    Some(((-qb - sq) / qa, (-qb + sq) / qa))
}

/// Restrict [lo, hi] to α + β·s ≥ 0.
#[inline]
fn clip_ge(lo: &mut f64, hi: &mut f64, alpha: f64, beta: f64) {
    if beta.abs() < 1e-15 {
        if alpha < 0.0 {
            *hi = *lo;
        }
    } else if beta > 0.0 {
        *lo = lo.max(-alpha / beta);
    } else {
        *hi = hi.min(-alpha / beta);
    }
}

/// Extent along one world axis of {r·(cos ψ·x + sin ψ·y) : ψ ∈ [ψ0, ψ1], r ∈ [r0, r1]} given x, y components.
fn sector_extent(xc: f64, yc: f64, psi0: f64, psi1: f64, r0: f64, r1: f64) -> (f64, f64) {
    let amp = (xc * xc + yc * yc).sqrt();
    let (cmin, cmax) = if psi1 - psi0 >= TAU {
        (-amp, amp)
    } else {
        let gamma = yc.atan2(xc);
        let f = |p: f64| amp * (p - gamma).cos();
        let (mut lo, mut hi) = (f(psi0).min(f(psi1)), f(psi0).max(f(psi1)));
        // interior extrema at ψ = γ + mπ
        let m0 = ((psi0 - gamma) / PI).ceil() as i64;
        let m1 = ((psi1 - gamma) / PI).floor() as i64;
        for m in m0..=m1 {
            let v = if m.rem_euclid(2) == 0 { amp } else { -amp };
            lo = lo.min(v);
            hi = hi.max(v);
        }
        (lo, hi)
    };
    let lo = if cmin < 0.0 { r1 * cmin } else { r0 * cmin };
    let hi = if cmax > 0.0 { r1 * cmax } else { r0 * cmax };
    (lo, hi)
}

/// Whether the material interval `iv` = [a, b] met at `s_c` on ray (row, `ip`) of the perpendicular grid `g`
/// also exists at height `height` (coordinate along the tool's axis `g_axis` from the stock's lower face): it is
/// read on the column of the parallel grid (rays along `g_axis`, exact along it) that crosses ray `ip` at the
/// first cell centre past `s_c` away from the tool axis (`sigma` = direction of e_r along the ray), i.e. in the
/// uncut material just outside the tool, or else at the last one before `s_c` (in the chip), whichever lies in
/// [a, b]. When neither does (a sliver narrower than a cell) the row is trusted.
#[allow(clippy::too_many_arguments)]
#[inline]
fn material_at_height(
    d: &TriDexel,
    g: usize,
    g_axis: usize,
    ip: usize,
    [a, b]: [f32; 2],
    s_c: f64,
    sigma: f64,
    height: f64,
) -> bool {
    let sp = d.spacing()[g];
    let n = d.counts()[g] as i64;
    let (a, b) = (f64::from(a), f64::from(b));
    let kf = s_c / sp - 0.5;
    let (k_out, k_in) = if sigma > 0.0 {
        (kf.ceil() as i64, kf.ceil() as i64 - 1)
    } else {
        (kf.floor() as i64, kf.floor() as i64 + 1)
    };
    let ok = |k: i64| {
        let c = (k as f64 + 0.5) * sp;
        (0..n).contains(&k) && a <= c && c <= b
    };
    let Some(k) = [k_out, k_in].into_iter().find(|&k| ok(k)) else {
        return true;
    };
    let col = d.grid(g_axis);
    let (i1, i2) = if col.transverse[0] == g {
        (k as usize, ip)
    } else {
        (ip, k as usize)
    };
    col.ray(i1, i2).containing(height as f32).is_some()
}

/// Tri-dexel cutting engine.
#[derive(Debug, Clone)]
pub struct DexelEngine {
    model: MechanisticModel,
    params: DexelParameters,
    dexel: TriDexel,
    dt: f64,
    prev: Option<(f64, Isometry3<f64>)>,
    chips: Vec<f64>,
    angles: Vec<f64>,
    deep_hits: u64,
    unsliced: f64,
    last_removed: [f64; 3],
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
        let model = MechanisticModel::new(tool, coefficients, parameters)?;
        let grid = TriDexel::new(stock, dexel.spacing)?;
        let n = model.n_elements();
        Ok(Self {
            model,
            params: dexel,
            dexel: grid,
            dt: 1e-4,
            prev: None,
            chips: vec![0.0; n],
            angles: vec![0.0; n],
            deep_hits: 0,
            unsliced: 0.0,
            last_removed: [0.0; 3],
        })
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
    /// Volume removed at the last step as seen by the x, y and z grids (m³).
    pub fn last_removed_by_grid(&self) -> [f64; 3] {
        self.last_removed
    }

    /// Whether the box bounding the tool body at both poses (hence the straight motion between them) meets the
    /// stock.
    fn path_may_touch_stock(&self, a: &Isometry3<f64>, b: &Isometry3<f64>) -> bool {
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
                lo = lo.inf(&p.add_scalar(-r));
                hi = hi.sup(&p.add_scalar(r));
            }
        }
        (0..3).all(|i| hi[i] >= stock.min[i] && lo[i] <= stock.max[i])
    }

    /// Chip thickness of all elements at the current pose (before removal); returns the band width used.
    fn measure_chips(&mut self, f: &Frame, g_axis: usize, spindle_angle: f64, band: f64) {
        let m = &self.model;
        let d = &self.dexel;
        let radius = m.radius();
        let len = m.tool().flute_length;
        let ns = m.n_slices();
        let nmin = d.stock().min;
        let ext = d.stock().extent();
        let sp = d.spacing();
        let cnt = d.counts();
        for j in 0..m.n_flutes() {
            for k in 0..ns {
                let theta = m.element_angle(j, k, spindle_angle);
                let idx = j * ns + k;
                self.angles[idx] = theta;
                self.chips[idx] = 0.0;
                let (st, ct) = theta.sin_cos();
                let e_r = ct * f.xt + st * f.yt;
                let u_k = m.slice_height(k);
                let p = f.tip - u_k * f.axis + radius * e_r;
                // perpendicular grid most aligned with e_r
                let g = (0..3)
                    .filter(|&a| a != g_axis)
                    .max_by(|&a, &b| e_r[a].abs().total_cmp(&e_r[b].abs()))
                    .unwrap_or(0);
                let pa = 3 - g - g_axis;
                // row along the tool-axis direction: nearest to p with u ∈ (0, L]
                let rf = (p[g_axis] - nmin[g_axis]) / sp[g_axis] - 0.5;
                let r0 = rf.round();
                let mut row = None;
                for cand in [r0, r0 - 1.0, r0 + 1.0] {
                    if cand < 0.0 || cand >= cnt[g_axis] as f64 {
                        continue;
                    }
                    let c = nmin[g_axis] + (cand + 0.5) * sp[g_axis];
                    // height above the tip of the row's point next to the element (not of the axis point:
                    // a tilted tip plane crosses the rows)
                    let u = u_k - (c - p[g_axis]) * f.axis[g_axis];
                    if u > U_EPS
                        && u <= len
                        && row.is_none_or(|(_, _, dist): (usize, f64, f64)| {
                            (c - p[g_axis]).abs() < dist
                        })
                    {
                        row = Some((cand as usize, c, (c - p[g_axis]).abs()));
                    }
                }
                let Some((row, c_row, _)) = row else { continue };
                let grid = d.grid(g);
                let sigma = e_r[g].signum();
                let mut e = Vector3::zeros();
                e[g] = 1.0;
                let i_f = ((p[pa] - nmin[pa]) / sp[pa] - 0.5).floor();
                let mut samples = [(0.0f64, 0.0f64); 2];
                let mut dist = [0.0f64; 2];
                let mut ns_ok = 0;
                for di in 0..2 {
                    // a ray beyond the stock face is a virtual empty ray (h = 0 there), so that the h step
                    // at a face is interpolated symmetrically about it
                    let ipf = i_f + di as f64;
                    let inside = ipf >= 0.0 && ipf < cnt[pa] as f64;
                    let mut o = Vector3::zeros();
                    o[g] = nmin[g];
                    o[g_axis] = c_row;
                    o[pa] = nmin[pa] + (ipf + 0.5) * sp[pa];
                    let d0 = o - f.tip;
                    let Some((s0, s1)) = chord(&d0, &e, &f.axis, radius) else {
                        continue;
                    };
                    let s_c = if sigma > 0.0 { s1 } else { s0 };
                    // the ray's edge point must lie on the fluted part: below a tilted tip plane the
                    // material is the floor, not a chip
                    let u_c = -(d0 + s_c * e).dot(&f.axis);
                    if !(-U_EPS..=len).contains(&u_c) {
                        continue;
                    }
                    let pt = |s: f64| {
                        let q = d0 + s * e;
                        let rho = q - q.dot(&f.axis) * f.axis;
                        (rho.norm(), rho.dot(&f.yt).atan2(rho.dot(&f.xt)))
                    };
                    let ray = inside.then(|| {
                        let ip = ipf as usize;
                        let (i1, i2) = if grid.transverse[0] == g_axis {
                            (row, ip)
                        } else {
                            (ip, row)
                        };
                        grid.ray(i1, i2)
                    });
                    let hit = match ray {
                        Some(ray) if (0.0..=ext[g]).contains(&s_c) => ray.containing(s_c as f32),
                        _ => None,
                    }
                    .filter(|&iv| {
                        // the row lies up to a spacing from the element's height: the material it shows
                        // must also exist at that height, which the grid along the tool axis knows exactly
                        let ip = ipf as usize;
                        material_at_height(
                            d,
                            g,
                            g_axis,
                            ip,
                            iv,
                            s_c,
                            sigma,
                            p[g_axis] - nmin[g_axis],
                        )
                    });
                    let (h, psi) = if let Some([a, b]) = hit {
                        // start of that material on the side of the axis; past the chord's middle = deep
                        let s_mid = 0.5 * (s0 + s1);
                        let inner = if sigma > 0.0 {
                            f64::from(a)
                        } else {
                            f64::from(b)
                        };
                        let deep_side = if sigma > 0.0 {
                            inner <= s_mid
                        } else {
                            inner >= s_mid
                        };
                        let (r_b, psi) = pt(inner);
                        let mut h = (radius - r_b).max(0.0);
                        if deep_side || h > band {
                            self.deep_hits += 1;
                            h = band;
                        }
                        (h, if deep_side { pt(s_c).1 } else { psi })
                    } else {
                        (0.0, pt(s_c).1)
                    };
                    // angle relative to the element, wrapped to (−π, π]
                    let dpsi = (psi - theta + PI).rem_euclid(TAU) - PI;
                    samples[ns_ok] = (dpsi, h);
                    dist[ns_ok] = (o[pa] - p[pa]).abs();
                    ns_ok += 1;
                }
                // engagement from the nearer ray (so a face between two rays sits at their mid-line, i.e. on
                // the cell boundary); thickness interpolated in angle when both rays meet material
                let h = match ns_ok {
                    0 => 0.0,
                    1 => samples[0].1,
                    _ => {
                        let ((a0, h0), (a1, h1)) = (samples[0], samples[1]);
                        let near = if dist[0] <= dist[1] { h0 } else { h1 };
                        if near <= 0.0 {
                            0.0
                        } else if h0 > 0.0 && h1 > 0.0 && a0 * a1 <= 0.0 && (a1 - a0).abs() > 1e-12
                        {
                            h0 + (h1 - h0) * (0.0 - a0) / (a1 - a0)
                        } else {
                            near
                        }
                    }
                };
                self.chips[idx] = if h > self.params.min_chip_thickness {
                    h
                } else {
                    0.0
                };
            }
        }
    }

    /// Sweep the wedges of one sub-step: flutes from spindle angle `th0` to `th1` at the frame `f`.
    #[allow(clippy::too_many_arguments)]
    fn sweep(
        &mut self,
        f: &Frame,
        g_axis: usize,
        th0: f64,
        th1: f64,
        band: f64,
        removed: &mut [f64; 3],
    ) {
        let m = &self.model;
        let radius = m.radius();
        let r_in = (radius - band).max(0.0);
        let len = m.tool().flute_length;
        let h_sliced = m.parameters().sliced_height;
        let kh = m.helix_lag();
        let eps = 0.05 * (th1 - th0);
        let d = &mut self.dexel;
        let stock = *d.stock();
        let nmin = stock.min;
        let ext = stock.extent();
        let sp = d.spacing();
        let cnt = d.counts();
        // u-range of the stock along the tool
        let mut u_min_s = f64::INFINITY;
        let mut u_max_s = f64::NEG_INFINITY;
        for c in 0..8 {
            let q = Vector3::new(
                if c & 1 == 0 {
                    stock.min[0]
                } else {
                    stock.max[0]
                },
                if c & 2 == 0 {
                    stock.min[1]
                } else {
                    stock.max[1]
                },
                if c & 4 == 0 {
                    stock.min[2]
                } else {
                    stock.max[2]
                },
            );
            let u = -(q - f.tip).dot(&f.axis);
            u_min_s = u_min_s.min(u);
            u_max_s = u_max_s.max(u);
        }
        let u_lo = u_min_s.max(0.0);
        let u_hi = u_max_s.min(len);
        if u_hi <= u_lo {
            return;
        }
        let a_g = f.axis[g_axis];
        let index_range = |a: usize, lo: f64, hi: f64| -> Option<(usize, usize)> {
            let i0 = ((lo - nmin[a]) / sp[a] - 0.5).ceil().max(0.0);
            let i1 = ((hi - nmin[a]) / sp[a] - 0.5)
                .floor()
                .min(cnt[a] as f64 - 1.0);
            (i1 >= i0).then_some((i0 as usize, i1 as usize))
        };
        // --- perpendicular grids: rows along the tool axis direction
        for g in (0..3).filter(|&a| a != g_axis) {
            let pa = 3 - g - g_axis;
            let mut e = Vector3::zeros();
            e[g] = 1.0;
            let (c_a, c_b) = (f.tip[g_axis] - u_lo * a_g, f.tip[g_axis] - u_hi * a_g);
            let Some((r0, r1)) = index_range(g_axis, c_a.min(c_b), c_a.max(c_b)) else {
                continue;
            };
            let area = d.ray_area(g);
            let first_is_axis = d.grid(g).transverse[0] == g_axis;
            for row in r0..=r1 {
                let c_row = nmin[g_axis] + (row as f64 + 0.5) * sp[g_axis];
                let u_r = (f.tip[g_axis] - c_row) / a_g;
                if u_r < u_lo || u_r > u_hi {
                    continue;
                }
                let centre = f.tip - u_r * f.axis;
                for j in 0..m.n_flutes() {
                    let psi0 = th0 + m.flute_offset(j) - kh * u_r - eps;
                    let psi1 = th1 + m.flute_offset(j) - kh * u_r;
                    let (lo, hi) = sector_extent(f.xt[pa], f.yt[pa], psi0, psi1, r_in, radius);
                    let margin = sp[pa];
                    let Some((i0, i1)) =
                        index_range(pa, centre[pa] + lo - margin, centre[pa] + hi + margin)
                    else {
                        continue;
                    };
                    let t0 = f.tangent(psi0);
                    let t1 = f.tangent(psi1);
                    for ip in i0..=i1 {
                        let mut o = Vector3::zeros();
                        o[g] = nmin[g];
                        o[g_axis] = c_row;
                        o[pa] = nmin[pa] + (ip as f64 + 0.5) * sp[pa];
                        let d0 = o - f.tip;
                        let Some((mut lo, mut hi)) = chord(&d0, &e, &f.axis, radius) else {
                            continue;
                        };
                        lo = lo.max(0.0);
                        hi = hi.min(ext[g]);
                        clip_ge(&mut lo, &mut hi, d0.dot(&t0), t0[g]);
                        clip_ge(&mut lo, &mut hi, -d0.dot(&t1), -t1[g]);
                        // 0 ≤ u(s) = −d0·a − s·a_g ≤ L
                        let da = d0.dot(&f.axis);
                        clip_ge(&mut lo, &mut hi, -da, -f.axis[g]);
                        clip_ge(&mut lo, &mut hi, len + da, f.axis[g]);
                        if hi <= lo {
                            continue;
                        }
                        let (i1r, i2r) = if first_is_axis { (row, ip) } else { (ip, row) };
                        let ray = d.grid_mut(g).ray_mut(i1r, i2r);
                        let mut rem = 0.0;
                        match chord(&d0, &e, &f.axis, r_in) {
                            Some((q0, q1)) if r_in > 0.0 && q1 > lo && q0 < hi => {
                                rem += ray.subtract(lo as f32, q0.max(lo) as f32);
                                rem += ray.subtract(q1.min(hi) as f32, hi as f32);
                            }
                            _ => rem += ray.subtract(lo as f32, hi as f32),
                        }
                        removed[g] += rem * area;
                        if u_r > h_sliced {
                            self.unsliced += 0.5 * rem * area;
                        }
                    }
                }
            }
        }
        // --- parallel grid: rays along the tool axis, helical band per ray
        let g = g_axis;
        let t = d.grid(g).transverse;
        let area = d.ray_area(g);
        let mut e = Vector3::zeros();
        e[g] = 1.0;
        let u_mid = 0.5 * (u_lo + u_hi);
        for j in 0..m.n_flutes() {
            let off = m.flute_offset(j);
            let psi0 = th0 + off - kh * u_hi - eps;
            let psi1 = th1 + off - kh * u_lo;
            let mut ranges = [(0usize, 0usize); 2];
            let mut ok = true;
            for (n, &q) in t.iter().enumerate() {
                let (lo, hi) = sector_extent(f.xt[q], f.yt[q], psi0, psi1, r_in, radius);
                let (ca, cb) = (f.tip[q] - u_lo * f.axis[q], f.tip[q] - u_hi * f.axis[q]);
                match index_range(q, ca.min(cb) + lo, ca.max(cb) + hi) {
                    Some(r) => ranges[n] = r,
                    None => ok = false,
                }
            }
            if !ok {
                continue;
            }
            for i2 in ranges[1].0..=ranges[1].1 {
                for i1 in ranges[0].0..=ranges[0].1 {
                    let mut o = Vector3::zeros();
                    o[g] = nmin[g];
                    o[t[0]] = nmin[t[0]] + (i1 as f64 + 0.5) * sp[t[0]];
                    o[t[1]] = nmin[t[1]] + (i2 as f64 + 0.5) * sp[t[1]];
                    let d0 = o - f.tip;
                    let da = d0.dot(&f.axis);
                    // s where u(s) = −da − s·a_g equals u
                    let s_of_u = |u: f64| (-da - u) / a_g;
                    let q = d0 + s_of_u(u_mid) * e;
                    let rho = q - q.dot(&f.axis) * f.axis;
                    let r = rho.norm();
                    if r > radius || r < r_in {
                        continue;
                    }
                    let alpha = rho.dot(&f.yt).atan2(rho.dot(&f.xt));
                    let a_start = th0 + off - eps - alpha;
                    let a_end = th1 + off - alpha;
                    let ray = d.grid_mut(g).ray_mut(i1, i2);
                    let cut = |ua: f64, ub: f64, ray: &mut super::intervals::IntervalList| -> f64 {
                        let (ua, ub) = (ua.max(u_lo), ub.min(u_hi));
                        if ub <= ua {
                            return 0.0;
                        }
                        let (sa, sb) = (s_of_u(ua), s_of_u(ub));
                        let (sa, sb) = (sa.min(sb).max(0.0), sa.max(sb).min(ext[g]));
                        if sb <= sa {
                            return 0.0;
                        }
                        ray.subtract(sa as f32, sb as f32)
                    };
                    let mut rem = 0.0;
                    if kh > 1e-12 {
                        // θ_j(u) = Θ + off − k·u = α + 2πm  ⇔  k·u ∈ [a_start, a_end] + 2πm
                        let m0 = ((kh * u_lo - a_end) / TAU).ceil() as i64;
                        let m1 = ((kh * u_hi - a_start) / TAU).floor() as i64;
                        for mm in m0..=m1 {
                            let sh = TAU * mm as f64;
                            rem += cut((a_start + sh) / kh, (a_end + sh) / kh, ray);
                        }
                    } else if (-a_start).rem_euclid(TAU) <= a_end - a_start {
                        rem += cut(u_lo, u_hi, ray);
                    }
                    removed[g] += rem * area;
                }
            }
        }
    }
}

impl CutterEngine for DexelEngine {
    fn name(&self) -> &'static str {
        "dexel"
    }

    fn export_stl(&self, path: &std::path::Path) -> Result<(), CutterError> {
        self.workpiece().write_stl(path)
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
        self.chips.fill(0.0);
        self.deep_hits = 0;
        self.unsliced = 0.0;
        self.last_removed = [0.0; 3];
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
        let omega = self.model.spindle_speed();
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
        let spindle = omega * state.time;
        let spindle_prev = omega * t_prev;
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
        self.measure_chips(&cur, g_axis, spindle, band);
        let m = &self.model;
        let ns = m.n_slices();
        let mut sum = WrenchSum::default();
        let mut max_h = 0.0f64;
        for j in 0..m.n_flutes() {
            for k in 0..ns {
                let h = self.chips[j * ns + k];
                if h > 0.0 {
                    let theta = self.angles[j * ns + k];
                    sum.add(
                        &m.element_position_tcp(k, theta),
                        &m.element_force_tcp(h, theta),
                    );
                    max_h = max_h.max(h);
                }
            }
        }
        let (force, moment) = sum.to_world(&state.pose);
        // removal from the previous to the current pose
        let travel = (state.pose.translation.vector - pose_prev.translation.vector).norm();
        let n_angle = ((spindle - spindle_prev) / self.params.max_substep_angle).ceil();
        let n_trans = (travel / (0.25 * band)).ceil();
        let mut n_sub = n_angle.max(n_trans).max(1.0);
        if n_sub > MAX_SUBSTEPS as f64 && !self.path_may_touch_stock(&pose_prev, &state.pose) {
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
            self.sweep(&f, g_axis, th0, th1, band, &mut removed);
        }
        self.last_removed = removed;
        self.prev = Some((state.time, state.pose));
        Ok(CutResult {
            force,
            moment,
            in_cut: max_h > 0.0,
            max_chip_thickness: max_h,
            removed_volume: (removed[0] + removed[1] + removed[2]) / 3.0,
        })
    }
}
