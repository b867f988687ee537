//! Tooth-resolved material removal: the dexel intervals swept by the cutting edges between two poses are
//! subtracted from the tri-dexel workpiece (paper §2.1; ref. 23).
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
//! The surface the flute leaves at angle θ is the circle about the axis *where it was when the flute passed θ*
//! (per-angle pose): in sub-step i the flute's angle grows linearly in time, so the axis at its passage through
//! ψ is the mid-pose axis shifted by δ(ψ) = ((ψ − ψ_mid)/(ψ_b − ψ_a))·Δc (Δc: the sub-step's translation,
//! ψ_a … ψ_b: the wedge without its overlap, ψ_mid its middle), and each endpoint of a perpendicular ray's chord
//! on the outer cylinder is moved to that circle (first order in |δ|/R: ds = n̂·δ / n̂·ê, n̂ the outward normal,
//! skipped at grazing rays, |n̂·ê| < 0.2). These rays give the chip thickness ([`chips`](super::chips)), which
//! is then free of the bias of a mid-pose surface (which lagged by the phase of each pitch period within the
//! step: +1.2–1.3 µm, +1.2 % of the chip, on both flutes of the 170/190° tool at the job's dt). The rays along
//! the tool axis keep the mid pose (their removed volume is exact over a pass: the final envelope does not
//! depend on it); the rotation within a sub-step is not interpolated per angle (tilt rates of a step are tiny).

use std::f64::consts::{PI, TAU};

use nalgebra::Vector3;

use super::engine::DexelEngine;
use super::frame::{chord, Frame};
use crate::angle::rem_euclid_tau;

/// Restrict the bounds [lo, hi] to α + β·s ≥ 0: raise `lo` or lower `hi`, or close the range (`open` =
/// false) when no s satisfies it. A range is then clipped by the bounds (lo.max, hi.min: exact, so the order
/// of the restrictions does not matter).
#[inline]
fn bound_ge(lo: &mut f64, hi: &mut f64, open: &mut bool, alpha: f64, beta: f64) {
    if beta.abs() < 1e-15 {
        if alpha < 0.0 {
            *open = false;
        }
    } else if beta > 0.0 {
        *lo = lo.max(-alpha / beta);
    } else {
        *hi = hi.min(-alpha / beta);
    }
}

/// The world axis' components along the tool's x and y axes as an amplitude and a phase:
/// cos ψ·x + sin ψ·y = amp·cos(ψ − γ) along that axis ([`sector_extent`]).
#[derive(Debug, Clone, Copy)]
struct AxisPhase {
    amp: f64,
    gamma: f64,
}

impl AxisPhase {
    /// From the components x, y (the same along a whole sweep: computed once per axis).
    fn new(xc: f64, yc: f64) -> Self {
        Self {
            amp: (xc * xc + yc * yc).sqrt(),
            gamma: yc.atan2(xc),
        }
    }
}

/// Extent along one world axis of {r·(cos ψ·x + sin ψ·y) : ψ ∈ [ψ0, ψ1], r ∈ [r0, r1]} given the axis'
/// x, y components as [`AxisPhase`].
fn sector_extent(ax: &AxisPhase, psi0: f64, psi1: f64, r0: f64, r1: f64) -> (f64, f64) {
    let AxisPhase { amp, gamma } = *ax;
    let (cmin, cmax) = if psi1 - psi0 >= TAU {
        (-amp, amp)
    } else {
        let f = |p: f64| amp * (p - gamma).cos();
        let (f0, f1) = (f(psi0), f(psi1));
        let (mut lo, mut hi) = (f0.min(f1), f0.max(f1));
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

impl DexelEngine {
    /// Sweep the wedges of one sub-step: flutes from spindle angle `th0` to `th1` at the frame `f`.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn sweep(
        &mut self,
        f: &Frame,
        g_axis: usize,
        th0: f64,
        th1: f64,
        band: f64,
        shift: &Vector3<f64>,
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
        let phase = [0, 1, 2].map(|a| AxisPhase::new(f.xt[a], f.yt[a]));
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
                    let (lo, hi) = sector_extent(&phase[pa], psi0, psi1, r_in, radius);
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
                        // the ray within the stock, the wedge and 0 ≤ u(s) = −d0·a − s·a_g ≤ L: bounds that
                        // do not depend on the endpoints' per-angle shift below
                        let (mut lo_b, mut hi_b, mut open) = (0.0f64, ext[g], true);
                        bound_ge(&mut lo_b, &mut hi_b, &mut open, d0.dot(&t0), t0[g]);
                        bound_ge(&mut lo_b, &mut hi_b, &mut open, -d0.dot(&t1), -t1[g]);
                        let da = d0.dot(&f.axis);
                        bound_ge(&mut lo_b, &mut hi_b, &mut open, -da, -f.axis[g]);
                        bound_ge(&mut lo_b, &mut hi_b, &mut open, len + da, f.axis[g]);
                        if !open || hi_b <= lo_b {
                            continue;
                        }
                        // per-angle pose: each cylinder endpoint onto the circle of the flute's passage there
                        let psi_a = th0 + m.flute_offset(j) - kh * u_r;
                        let span = th1 - th0;
                        for (s_end, lower) in [(&mut lo, true), (&mut hi, false)] {
                            let q = d0 + *s_end * e;
                            let rho = q - q.dot(&f.axis) * f.axis;
                            let r = rho.norm();
                            if r < 1e-12 || !s_end.is_finite() {
                                continue;
                            }
                            let n = rho / r;
                            let ne = n.dot(&e);
                            if ne.abs() < 0.2 || span <= 0.0 {
                                continue;
                            }
                            // the shift is at most 0.55·|n·δ|/|n·e| (τ clamped): an endpoint that a bound cuts
                            // off wherever it moves within that is left as it is (the same clipped chord)
                            let reach = 0.55 * n.dot(shift).abs() / ne.abs() + 1e-12;
                            if (lower && lo_b >= *s_end + reach)
                                || (!lower && hi_b <= *s_end - reach)
                            {
                                continue;
                            }
                            let psi = rho.dot(&f.yt).atan2(rho.dot(&f.xt));
                            let rel = rem_euclid_tau(psi - (psi_a + 0.5 * span) + PI) - PI;
                            let tau = (rel / span).clamp(-0.5 - 0.05, 0.5);
                            *s_end += tau * n.dot(shift) / ne;
                        }
                        lo = lo.max(lo_b);
                        hi = hi.min(hi_b);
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
                let (lo, hi) = sector_extent(&phase[q], psi0, psi1, r_in, radius);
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
                    } else if rem_euclid_tau(-a_start) <= a_end - a_start {
                        rem += cut(u_lo, u_hi, ray);
                    }
                    removed[g] += rem * area;
                }
            }
        }
    }
}
