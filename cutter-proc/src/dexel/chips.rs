//! Uncut chip thickness per edge element read from the tri-dexel workpiece (paper §2.1, the h of Eqs. 2–4; the
//! dexel chip extraction of ref. 23).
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
//! how much of the slice's height [k·dz, (k+1)·dz] holds the material it shows is read on the third grid, the
//! rays along the tool axis (exact along it), on the column that crosses the ray at the cell centre next to the
//! edge point inside that material, just outside the tool where possible (the uncut material, not the chip):
//! the element's force counts by that fraction w (Eq. 2, [`crate::mechanistic`]) at the middle of the part in
//! material. A slice above the stock's top face, or above the floor of a previous pass lying inside a cell,
//! therefore does not cut, and one the top face or the tip plane crosses cuts by the part of it inside: the force
//! is continuous and linear in the axial depth (whole slices by their mid-point gave +1.56 % with the job's
//! 2.5 mm band in 16 slices for ap = 2 mm, and +8.8 % without any height check). Limitation: the row used is the
//! nearest one, so a slice crossed by the floor of a previous pass that lies inside a cell, whose nearest row is
//! above that floor, meets no material (the part below the floor, < 1 spacing, is missed). Errors: the
//! along-ray position is exact (f32, 7 nm), the interpolation error is O((s/R)²·f_z) (2·10⁻⁴ f_z at s = 0.2 mm),
//! the swept-surface error above, and near a face of the stock the h step is smeared over one ray spacing.
//! The dexel value is the radial distance between two circles, i.e. f_z·sin φ + f_z²·cos²φ / (2R) + …: the
//! kinematic formula misses the second term (≤ 1 µm = 1 % of f_z in the paper's case, largest at φ = 0 and
//! 180°), which the dexels capture. On the straight half-immersion pass of the paper's case the RMS difference
//! to f_z·sin φ is 0.9 % (up-milling) and 1.2 % (down-milling) of f_z at the default settings, and the mean
//! forces are within 1 % of the closed form (tests `dexel_straight_cut`, `dexel_convergence`).

use std::f64::consts::PI;

use nalgebra::Vector3;

use super::engine::DexelEngine;
use super::frame::{chord, Frame};
use super::grid::TriDexel;
use crate::angle::rem_euclid_tau;

/// Tolerance on heights above the tip (m): a row through the tip plane itself is not on the fluted part.
const U_EPS: f64 = 1e-9;
/// Length of a slice in material below which it is taken as outside (m): the f32 round-off of a dexel
/// boundary (≈ 2 nm over the case's stock) on a face that coincides with a slice boundary.
const IN_MATERIAL_EPS: f64 = 1e-8;

/// How much of the slice's height range `[lo, hi]` (coordinates along the tool's axis `g_axis` from the stock's
/// lower face) holds the material interval `iv` = [a, b] met at `s_c` on ray (row, `ip`) of the perpendicular
/// grid `g`: read on the column of the parallel grid (rays along `g_axis`, exact along it) that crosses ray `ip`
/// at the first cell centre past `s_c` away from the tool axis (`sigma` = direction of e_r along the ray), i.e.
/// in the uncut material just outside the tool, or else at the last one before `s_c` (in the chip), whichever
/// lies in [a, b]. Returns the length of [lo, hi] in material and the middle of that part (same coordinate);
/// when no column lies in [a, b] (a sliver narrower than a cell) the row is trusted: the whole range.
#[allow(clippy::too_many_arguments)]
#[inline]
fn material_in_heights(
    d: &TriDexel,
    g: usize,
    g_axis: usize,
    ip: usize,
    [a, b]: [f32; 2],
    s_c: f64,
    sigma: f64,
    [lo, hi]: [f64; 2],
) -> (f64, f64) {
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
        return (hi - lo, 0.5 * (lo + hi));
    };
    let col = d.grid(g_axis);
    let (i1, i2) = if col.transverse[0] == g {
        (k as usize, ip)
    } else {
        (ip, k as usize)
    };
    let (mut len, mut moment) = (0.0, 0.0);
    for &[ma, mb] in col.ray(i1, i2).as_slice() {
        let (x0, x1) = (f64::from(ma).max(lo), f64::from(mb).min(hi));
        if x1 > x0 {
            len += x1 - x0;
            moment += 0.5 * (x1 * x1 - x0 * x0);
        }
    }
    if len > IN_MATERIAL_EPS {
        (len, moment / len)
    } else {
        (0.0, 0.5 * (lo + hi))
    }
}

impl DexelEngine {
    /// What [`DexelEngine::measure_chips`] leaves where no element meets material (the tool away from the
    /// stock): the elements' angles, no chip, no part in material, the lever at the slice's height.
    pub(super) fn no_chips(&mut self, spindle_angle: f64) {
        let m = &self.model;
        let ns = m.n_slices();
        for j in 0..m.n_flutes() {
            for k in 0..ns {
                let idx = j * ns + k;
                self.angles[idx] = m.element_angle(j, k, spindle_angle);
                (self.chips[idx], self.fractions[idx], self.levers[idx]) =
                    (0.0, 0.0, m.slice_height(k));
            }
        }
    }

    /// Chip thickness of all elements at the current pose (before removal); returns the band width used.
    pub(super) fn measure_chips(
        &mut self,
        f: &Frame,
        g_axis: usize,
        spindle_angle: f64,
        band: f64,
    ) {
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
                // rows along the tool-axis direction, nearest to p first, with u ∈ (0, L]
                let rf = (p[g_axis] - nmin[g_axis]) / sp[g_axis] - 0.5;
                let r0 = rf.round();
                let mut rows = [(0usize, 0.0f64, f64::INFINITY); 3];
                // (candidates sorted by distance: the first is the row used)
                let mut n_rows = 0;
                for cand in [r0, r0 - 1.0, r0 + 1.0] {
                    if cand < 0.0 || cand >= cnt[g_axis] as f64 {
                        continue;
                    }
                    let c = nmin[g_axis] + (cand + 0.5) * sp[g_axis];
                    // height above the tip of the row's point next to the element (not of the axis point:
                    // a tilted tip plane crosses the rows)
                    let u = u_k - (c - p[g_axis]) * f.axis[g_axis];
                    if u > U_EPS && u <= len {
                        rows[n_rows] = (cand as usize, c, (c - p[g_axis]).abs());
                        n_rows += 1;
                    }
                }
                let rows = &mut rows[..n_rows];
                rows.sort_by(|x, y| x.2.total_cmp(&y.2));
                // the slice's heights along g_axis (from the stock's lower face)
                let (u0, u1) = m.slice_bounds(k);
                let a_g = f.axis[g_axis];
                let (h0, h1) = (
                    p[g_axis] - nmin[g_axis] - (u0 - u_k) * a_g,
                    p[g_axis] - nmin[g_axis] - (u1 - u_k) * a_g,
                );
                let heights = [h0.min(h1), h0.max(h1)];
                let full = heights[1] - heights[0];
                let mut found = (0.0, 0.0, u_k);
                // the nearest row (a farther one is not used: the column check reads the material just outside
                // the tool, which does not tell whether a farther row's material exists at the slice's heights)
                if let Some(&(row, c_row, _)) = rows.first() {
                    let grid = d.grid(g);
                    let sigma = e_r[g].signum();
                    let mut e = Vector3::zeros();
                    e[g] = 1.0;
                    let i_f = ((p[pa] - nmin[pa]) / sp[pa] - 0.5).floor();
                    // (where the angle is read: ρ, the point's part ⟂ the axis; h; in_len; in_mid)
                    let mut samples = [(Vector3::zeros(), 0.0f64, 0.0f64, 0.0f64); 2];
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
                        let rho_at = |s: f64| {
                            let q = d0 + s * e;
                            q - q.dot(&f.axis) * f.axis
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
                            Some(ray) if (0.0..=ext[g]).contains(&s_c) => {
                                ray.containing(s_c as f32)
                            }
                            _ => None,
                        };
                        // the row lies up to a spacing from the element's height: how much of the slice's
                        // heights hold the material it shows, the grid along the tool axis knows exactly
                        let (in_len, in_mid) = match hit {
                            Some(iv) => material_in_heights(
                                d,
                                g,
                                g_axis,
                                ipf as usize,
                                iv,
                                s_c,
                                sigma,
                                heights,
                            ),
                            None => (0.0, 0.0),
                        };
                        let hit = hit.filter(|_| in_len > 0.0);
                        let (h, rho_psi) = if let Some([a, b]) = hit {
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
                            let rho_b = rho_at(inner);
                            let mut h = (radius - rho_b.norm()).max(0.0);
                            if deep_side || h > band {
                                self.deep_hits += 1;
                                h = band;
                            }
                            (h, if deep_side { rho_at(s_c) } else { rho_b })
                        } else {
                            (0.0, rho_at(s_c))
                        };
                        samples[ns_ok] = (rho_psi, h, in_len, in_mid);
                        dist[ns_ok] = (o[pa] - p[pa]).abs();
                        ns_ok += 1;
                    }
                    // engagement from the nearer ray (so a face between two rays sits at their mid-line, i.e. on
                    // the cell boundary); thickness interpolated in angle when both rays meet material; the
                    // part of the slice in material from the nearer ray
                    let (h, in_len, in_mid) = match ns_ok {
                        0 => (0.0, 0.0, 0.0),
                        1 => (samples[0].1, samples[0].2, samples[0].3),
                        _ => {
                            let (s0, s1) = (samples[0], samples[1]);
                            let near = if dist[0] <= dist[1] { s0 } else { s1 };
                            let (h0, h1) = (s0.1, s1.1);
                            // the angle of a sample relative to the element, wrapped to (−π, π] (read only
                            // where both rays meet material: the interpolation)
                            let rel = |rho: &Vector3<f64>| {
                                let psi = rho.dot(&f.yt).atan2(rho.dot(&f.xt));
                                rem_euclid_tau(psi - theta + PI) - PI
                            };
                            let h = if near.1 <= 0.0 {
                                0.0
                            } else if h0 > 0.0 && h1 > 0.0 {
                                let (a0, a1) = (rel(&s0.0), rel(&s1.0));
                                if a0 * a1 <= 0.0 && (a1 - a0).abs() > 1e-12 {
                                    h0 + (h1 - h0) * (0.0 - a0) / (a1 - a0)
                                } else {
                                    near.1
                                }
                            } else {
                                near.1
                            };
                            (h, near.2, near.3)
                        }
                    };
                    if h > self.params.min_chip_thickness && in_len > 0.0 {
                        // height above the tip of the middle of the part in material
                        let u_mid = u_k - (in_mid + nmin[g_axis] - p[g_axis]) / a_g;
                        found = (h, (in_len / full).min(1.0), u_mid);
                    }
                }
                (self.chips[idx], self.fractions[idx], self.levers[idx]) = found;
            }
        }
    }
}
