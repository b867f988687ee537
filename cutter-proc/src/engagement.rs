//! Nominal tool–stock engagement of a job: the range [s_in, s_out] of the path abscissa s over which the
//! nominal flat-end tool meets the initial stock box, and the largest axial depth of material engaged above
//! the tool tip — the cutting window t ∈ [t_m,0, t_m,f] of the paper's error indices (Eqs. 6–7: "the moment the
//! tool starts and stops cutting").
//!
//! Use. The cutter reports the engagement in its Ready answer of the handshake (`crate::node::CutterLoop`),
//! and the optimiser's workflow takes [`Engagement::s_in`]..[`Engagement::s_out`] as the common station range of
//! the accumulated error e_acc = Σ_k ‖e_milling,k‖² (paper Eq. 7) for all runs of a job (initial run, every
//! mirroring iteration, every feedrate trial): the stations are fixed by the nominal geometry, not by where a
//! particular run happened to report forces, so e_acc values of different runs compare. The cutter's check of
//! the job ([`crate::checks`]) refuses, before any simulation, a job whose tool never meets the stock or whose
//! cut reaches beyond the flutes or beyond the band the cutter slices (`cutting.sliced_height_mm`).
//!
//! Geometry (SI, world frame). At abscissa s the nominal TCP (tool tip centre) is p(s) and the unit tool axis a
//! (TCP +z, spindle → tip) is the nominal orientation's z axis (`Path::evaluate_nominal`). A point x of the
//! world lies at the height u(x) = −(x − p)·a above the tip. The tool is the solid cylinder
//! {p − a·u + r : u ≥ 0, r ⊥ a, |r| ≤ R} of the tool radius R = D/2, open upwards: the flutes and, beyond the
//! flute length, a shank/holder of the same radius, so that stock reaching past the flutes is still seen (and
//! refused by [`crate::checks`]). The stock is the box B = [min, max] of `stock` (initial stock, nothing removed);
//! for a mesh stock (`stock.stl`) its bounding box, so that [s_in, s_out] may start earlier and end later than
//! where the tool meets the mesh itself (exact for a box-shaped mesh).
//!
//! Per abscissa, the slice of the tool at height u (a disk of radius R centred on c(u) = p − a·u, normal a)
//! meets B iff g(u) ≤ R, where g(u) is the distance in the slice plane from c(u) to the convex polygon
//! B ∩ plane(u) (the plane is clipped against the 12 box edges; 2-D point–polygon distance). g is convex in u
//! (a partial minimisation of the convex |r| over the convex box), so the heights where the tool meets B form
//! one interval; its top u_top(s) is found exactly: u_top = u_max (the box's highest corner) when that slice
//! meets B, else golden-section search for the minimiser u* of g on [max(0, u_min), u_max] (100 steps) and
//! bisection of g = R on [u*, u_max] (100 steps). A bounding-box test of the cylinder rejects far samples first.
//! This is exact for any axis (not only the vertical one), to ≈1e-15 m in u.
//!
//! Sampling in s. The path is sampled at n + 1 equal steps h = L/n ≤ min(0.1 mm, R/10) (L = path length); the
//! engaged samples are those with a u_top(s). s_in (s_out) is the first (last) engaged sample, refined by 60
//! bisection steps on s against the preceding (following) non-engaged sample; it is 0 (L) when the path starts
//! (ends) in contact. The engagement between s_in and s_out may have gaps (a program leaving and re-entering the
//! stock): [s_in, s_out] is their envelope. max_depth is the largest u_top over the samples and the refined ends:
//! exact where the depth is constant or at a sample (the straight passes of the shipped jobs), otherwise low
//! by at most h·|du_top/ds| (h·tan(ramp angle) on a ramp).

use job::Job;
use nalgebra::Vector3;

use crate::stock::StockBox;
use trajectory::Trajectory;

/// Where the nominal tool meets the initial stock along the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Engagement {
    /// First abscissa where the nominal tool meets the stock (m, nominal arc length from the path start).
    pub s_in: f64,
    /// Last abscissa where the nominal tool meets the stock (m).
    pub s_out: f64,
    /// Largest height of engaged stock above the tool tip along −tool_axis (m): the axial depth of cut a_p.
    pub max_depth_m: f64,
}

/// Largest sampling step in s (m): 0.1 mm, or R/10 for tools below 2 mm in diameter.
const MAX_STEP: f64 = 1e-4;
/// Tolerance for "on the slice plane" of a box corner (m).
const PLANE_EPS: f64 = 1e-12;

/// The initial stock box and the tool radius, in SI.
#[derive(Debug, Clone, Copy)]
struct StockTool {
    corners: [Vector3<f64>; 8],
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    radius: f64,
}

/// The 12 edges of a box as corner index pairs (corner i has bit k set ⇔ coordinate k at the max).
const EDGES: [(usize, usize); 12] = [
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7),
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

impl StockTool {
    fn new(job: &Job, stock: &StockBox) -> Self {
        let lo = Vector3::from(stock.min);
        let hi = Vector3::from(stock.max);
        let corners = std::array::from_fn(|i| {
            Vector3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        });
        Self {
            corners,
            lo,
            hi,
            radius: 0.5 * job.tool.diameter_mm * 1e-3,
        }
    }

    /// Top u_top (m above the tip) of the tool slices that meet the box, for the tip `p` and unit axis `a`;
    /// None when the tool misses the box.
    fn top_contact(&self, p: &Vector3<f64>, a: &Vector3<f64>) -> Option<f64> {
        let heights: [f64; 8] = std::array::from_fn(|i| -(self.corners[i] - p).dot(a));
        let u_max = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let u_min = heights.iter().copied().fold(f64::INFINITY, f64::min);
        if u_max < 0.0 {
            return None;
        }
        let u0 = u_min.max(0.0);
        // Bounding box of the cylinder part u ∈ [u0, u_max]: a disk of normal a spans R·√(1 − a_k²) along k.
        let ext = Vector3::from_fn(|k, _| self.radius * (1.0 - a[k] * a[k]).max(0.0).sqrt());
        let (c0, c1) = (p - a * u0, p - a * u_max);
        let (blo, bhi) = (c0.inf(&c1) - ext, c0.sup(&c1) + ext);
        if (0..3).any(|k| bhi[k] < self.lo[k] - PLANE_EPS || blo[k] > self.hi[k] + PLANE_EPS) {
            return None;
        }
        let (e1, e2) = plane_basis(a);
        let g = |u: f64| self.slice_distance(p, a, &e1, &e2, &heights, u);
        let r = self.radius;
        if g(u_max) <= r {
            return Some(u_max);
        }
        // Golden-section search for the minimiser of the convex g on [u0, u_max].
        let phi = 0.5 * (5f64.sqrt() - 1.0);
        let (mut lo, mut hi) = (u0, u_max);
        let mut x1 = hi - phi * (hi - lo);
        let mut x2 = lo + phi * (hi - lo);
        let (mut g1, mut g2) = (g(x1), g(x2));
        for _ in 0..100 {
            if g1 <= g2 {
                hi = x2;
                x2 = x1;
                g2 = g1;
                x1 = hi - phi * (hi - lo);
                g1 = g(x1);
            } else {
                lo = x1;
                x1 = x2;
                g1 = g2;
                x2 = lo + phi * (hi - lo);
                g2 = g(x2);
            }
        }
        let mut best = (g(lo), lo);
        for cand in [(g1, x1), (g2, x2), (g(hi), hi), (g(u0), u0)] {
            if cand.0 < best.0 {
                best = cand;
            }
        }
        if best.0 > r {
            return None;
        }
        // Bisection of the upper end of {g ≤ R}: g(a) ≤ R < g(b).
        let (mut ua, mut ub) = (best.1, u_max);
        for _ in 0..100 {
            let m = 0.5 * (ua + ub);
            if g(m) <= r {
                ua = m;
            } else {
                ub = m;
            }
        }
        Some(ua)
    }

    /// Distance in the slice plane at height u from the axis point c(u) = p − a·u to the polygon box ∩ plane;
    /// +∞ when the plane misses the box. `heights` are the corners' heights above the tip.
    fn slice_distance(
        &self,
        p: &Vector3<f64>,
        a: &Vector3<f64>,
        e1: &Vector3<f64>,
        e2: &Vector3<f64>,
        heights: &[f64; 8],
        u: f64,
    ) -> f64 {
        let c = p - a * u;
        let mut pts = [[0.0f64; 2]; 20];
        let mut n = 0;
        let mut push = |x: Vector3<f64>, n: &mut usize| {
            let d = x - c;
            pts[*n] = [d.dot(e1), d.dot(e2)];
            *n += 1;
        };
        let d: [f64; 8] = std::array::from_fn(|i| heights[i] - u);
        for (i, corner) in self.corners.iter().enumerate() {
            if d[i].abs() <= PLANE_EPS {
                push(*corner, &mut n);
            }
        }
        for &(i, j) in &EDGES {
            if (d[i] > PLANE_EPS && d[j] < -PLANE_EPS) || (d[i] < -PLANE_EPS && d[j] > PLANE_EPS) {
                let t = d[i] / (d[i] - d[j]);
                push(
                    self.corners[i] + (self.corners[j] - self.corners[i]) * t,
                    &mut n,
                );
            }
        }
        distance_to_convex_polygon(&mut pts[..n])
    }
}

/// An orthonormal basis (e1, e2) of the plane normal to the unit vector a.
fn plane_basis(a: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if a.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = (helper - a * a.dot(&helper)).normalize();
    let e2 = a.cross(&e1);
    (e1, e2)
}

/// Distance from the origin to the convex hull of `pts` (2-D), the vertices of a convex polygon in any order
/// (reordered in place by angle about their centroid); 0 inside, +∞ for no point.
fn distance_to_convex_polygon(pts: &mut [[f64; 2]]) -> f64 {
    let n = pts.len();
    if n == 0 {
        return f64::INFINITY;
    }
    let inv = 1.0 / n as f64;
    let m = pts
        .iter()
        .fold([0.0, 0.0], |s, q| [s[0] + q[0] * inv, s[1] + q[1] * inv]);
    let angle = |q: &[f64; 2]| (q[1] - m[1]).atan2(q[0] - m[0]);
    // Insertion sort by angle (at most 20 points, no allocation).
    for i in 1..n {
        let mut j = i;
        while j > 0 && angle(&pts[j - 1]) > angle(&pts[j]) {
            pts.swap(j - 1, j);
            j -= 1;
        }
    }
    let mut dist = f64::INFINITY;
    let mut inside = n >= 3;
    for i in 0..n {
        let a = pts[i];
        let b = pts[(i + 1) % n];
        let ab = [b[0] - a[0], b[1] - a[1]];
        // Counter-clockwise order: the origin is strictly inside iff it is left of every edge.
        let cross = ab[0] * (-a[1]) - ab[1] * (-a[0]);
        if cross <= 1e-24 {
            inside = false;
        }
        let len2 = ab[0] * ab[0] + ab[1] * ab[1];
        let t = if len2 > 0.0 {
            ((-a[0]) * ab[0] + (-a[1]) * ab[1]) / len2
        } else {
            0.0
        }
        .clamp(0.0, 1.0);
        let q = [a[0] + ab[0] * t, a[1] + ab[1] * t];
        dist = dist.min((q[0] * q[0] + q[1] * q[1]).sqrt());
    }
    if inside {
        0.0
    } else {
        dist
    }
}

/// Engagement found by sampling, with the abscissa of the deepest sample (for messages) and the number of
/// samples in s.
pub(crate) struct Found {
    pub(crate) engagement: Engagement,
    pub(crate) s_deepest: f64,
    pub(crate) samples: u64,
}

/// Sample the engagement (see the module doc); None when the tool never meets the stock.
pub(crate) fn find(job: &Job, stock: &StockBox, traj: &Trajectory) -> Option<Found> {
    let st = StockTool::new(job, stock);
    let path = &traj.path;
    let length = path.length();
    let top = |s: f64| {
        let pt = path.evaluate_nominal(s);
        let axis = pt.rotation * Vector3::z();
        st.top_contact(&pt.position, &axis)
    };
    let h = MAX_STEP.min(st.radius / 10.0);
    let n = ((length / h).ceil() as usize).max(1);
    let s_at = |k: usize| length * k as f64 / n as f64;
    let mut first = None;
    let mut last = 0;
    let (mut depth, mut s_deepest) = (f64::NEG_INFINITY, 0.0);
    for k in 0..=n {
        if let Some(u) = top(s_at(k)) {
            first.get_or_insert(k);
            last = k;
            // The first sample of the deepest level (1e-12 m above rounding).
            if u > depth + 1e-12 {
                (depth, s_deepest) = (u, s_at(k));
            }
        }
    }
    let first = first?;
    // Refine an end between an engaged abscissa `inside` and a free one `outside`.
    let refine = |mut inside: f64, mut outside: f64| {
        for _ in 0..60 {
            let m = 0.5 * (inside + outside);
            if top(m).is_some() {
                inside = m;
            } else {
                outside = m;
            }
        }
        inside
    };
    let s_in = if first == 0 {
        0.0
    } else {
        refine(s_at(first), s_at(first - 1))
    };
    let s_out = if last == n {
        length
    } else {
        refine(s_at(last), s_at(last + 1))
    };
    for s in [s_in, s_out] {
        if let Some(u) = top(s) {
            if u > depth + 1e-12 {
                (depth, s_deepest) = (u, s);
            }
        }
    }
    Some(Found {
        engagement: Engagement {
            s_in,
            s_out,
            max_depth_m: depth.max(0.0),
        },
        s_deepest,
        samples: n as u64 + 1,
    })
}

/// Where the NOMINAL tool of `job` (radius `tool.diameter_mm`/2, from the tip up the tool axis) meets the
/// initial stock box along the nominal path of `traj` (normally the job's nominal trajectory,
/// `Job::trajectory`), sampled in s at ≤ min(0.1 mm, R/10) with bisection-refined ends (see the module doc).
/// None when the tool never meets the stock.
pub fn nominal_engagement(job: &Job, traj: &Trajectory) -> Option<Engagement> {
    let stock = crate::setup::job_stock(job).ok()?;
    find(job, &stock.bounds, traj).map(|f| f.engagement)
}
