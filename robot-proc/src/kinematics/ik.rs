//! Closed-form inverse kinematics of a 6R arm with a spherical wrist by wrist-centre decoupling (Pieper;
//! Craig, *Introduction to Robotics*, §4.6–4.7): the wrist centre (flange origin − d6·z6) fixes joints 1–3
//! (shoulder front/back × elbow up/down), the rotation R36 = R03ᵀ·R06 fixes joints 4–6 (two wrist branches).
//! Derivation (MDH, twists 0, −90°, 0, −90°, +90°, −90°; θ_i = q_i + offset_i; l = hypot(a3, d4), ψ = atan2(d4, a3)):
//! - wrist centre in frame 0: RotZ(θ1)·(r, e, −(X s2 + Y c2) + d1) with e = d2 + d3, r = a1 + X c2 − Y s2,
//!   X = a2 + a3 c3 − d4 s3, Y = a3 s3 + d4 c3, hence θ1 = atan2(py, px) − atan2(e, ±√(ρ² − e²));
//! - u = r − a1, v = pz − d1: u² + v² = a2² + l² + 2 a2 l cos(θ3 + ψ) gives θ3; then
//!   θ2 = atan2(−Y u − X v, X u − Y v);
//! - R36 = RotX(−90°)·RotZ(θ4)·RotY(−θ5)·RotZ(θ6): W = RotX(90°)·R03ᵀ·R06 is a Z-Y-Z product.

use std::f64::consts::{FRAC_PI_2, TAU};

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Vector3};

use super::{
    format_pose, invalid, is_finite_iso, wrap_angle, Kinematics, MAX_IK_SOLUTIONS, NUM_JOINTS,
    SINGULARITY_TOLERANCE,
};
use crate::error::RobotError;

/// Two IK branches closer than this (rad, max norm) are the same solution (elbow stretched, …).
const DUPLICATE_TOLERANCE: f64 = 1e-12;

/// Reach slack (in the cosine of the elbow angle) absorbing round-off on the workspace boundary.
const REACH_SLACK: f64 = 1e-12;

/// Fixed-capacity list of IK solutions (no heap allocation), each a joint vector q (rad).
#[derive(Debug, Clone)]
pub struct IkSolutions {
    q: [[f64; NUM_JOINTS]; MAX_IK_SOLUTIONS],
    len: usize,
}

impl Default for IkSolutions {
    fn default() -> Self {
        Self::new()
    }
}

impl IkSolutions {
    /// An empty list.
    pub fn new() -> Self {
        Self {
            q: [[0.0; NUM_JOINTS]; MAX_IK_SOLUTIONS],
            len: 0,
        }
    }
    /// The solutions found.
    pub fn as_slice(&self) -> &[[f64; NUM_JOINTS]] {
        &self.q[..self.len]
    }
    /// Number of solutions.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether there is no solution.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Iterator over the solutions.
    pub fn iter(&self) -> std::slice::Iter<'_, [f64; NUM_JOINTS]> {
        self.as_slice().iter()
    }
    /// Copy into a `Vec` (allocates).
    pub fn to_vec(&self) -> Vec<[f64; NUM_JOINTS]> {
        self.as_slice().to_vec()
    }
    fn clear(&mut self) {
        self.len = 0;
    }
    /// Push (capacity is guaranteed by the validation in [`Kinematics::new`]).
    fn push(&mut self, q: [f64; NUM_JOINTS]) {
        debug_assert!(self.len < MAX_IK_SOLUTIONS);
        if self.len < MAX_IK_SOLUTIONS {
            self.q[self.len] = q;
            self.len += 1;
        }
    }
}

impl<'a> IntoIterator for &'a IkSolutions {
    type Item = &'a [f64; NUM_JOINTS];
    type IntoIter = std::slice::Iter<'a, [f64; NUM_JOINTS]>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

/// Where the IK puts the solutions it finds.
enum Sink<'a> {
    /// Every solution.
    All(&'a mut IkSolutions),
    /// Only the nearest to `q_ref` so far.
    Nearest {
        q_ref: &'a [f64; NUM_JOINTS],
        best: &'a mut ([f64; NUM_JOINTS], f64),
    },
}

/// Why a branch of the IK failed (kept to build the most informative error when no solution remains).
#[derive(Default)]
struct Failures {
    /// Smallest reach excess over all arm branches (m), with a description.
    reach: Option<(f64, &'static str, Vector3<f64>)>,
    /// Smallest limit violation: (violation rad, joint 1-based, value rad).
    limits: Option<(f64, usize, f64)>,
}

impl Kinematics {
    /// All isolated IK solutions of `world_from_tcp`, each within the joint ranges: up to 8 arm/wrist
    /// branches (shoulder front/back × elbow up/down × wrist flip), and for each joint whose range exceeds
    /// 2π (J4, J6 of the TX200: ±270°) every value q + 2πk inside the range — so the variant nearest any
    /// reference configuration is included. Errors: `Unreachable` (wrist centre out of reach, with the
    /// distance), `OutOfLimits` (reachable only outside the ranges; the smallest violation is named),
    /// `Singular` (wrist singularity sin q5 ≈ 0 or shoulder singularity: a continuum of solutions —
    /// use [`Kinematics::ik_nearest`], which resolves it with the reference configuration).
    pub fn ik_all(&self, world_from_tcp: &Isometry3<f64>) -> Result<IkSolutions, RobotError> {
        let mut out = IkSolutions::new();
        self.ik_all_into(world_from_tcp, &mut out)?;
        Ok(out)
    }

    /// [`Kinematics::ik_all`] writing into a caller-owned buffer (cleared first).
    pub fn ik_all_into(
        &self,
        world_from_tcp: &Isometry3<f64>,
        out: &mut IkSolutions,
    ) -> Result<(), RobotError> {
        out.clear();
        self.solve(world_from_tcp, None, &mut Sink::All(out))
    }

    /// The IK solution nearest `q_ref` in [`Kinematics::joint_distance`]. At a singular pose the continuum is
    /// resolved with the reference: shoulder singularity → `q1 = q_ref[0]`; wrist singularity
    /// (|sin q5| < [`SINGULARITY_TOLERANCE`]) → `q4 = q_ref[3]` (wrapped into range) and q6 takes the rest of
    /// the rotation about the tool axis; the residual pose error is ≤ tolerance (≈1e-9 rad).
    pub fn ik_nearest(
        &self,
        world_from_tcp: &Isometry3<f64>,
        q_ref: &[f64; NUM_JOINTS],
    ) -> Result<[f64; NUM_JOINTS], RobotError> {
        if q_ref.iter().any(|v| !v.is_finite()) {
            return Err(invalid(
                "q_ref",
                format!("{q_ref:?}"),
                "reference configuration must be finite",
            ));
        }
        let mut best = (*q_ref, f64::INFINITY);
        self.solve(
            world_from_tcp,
            Some(q_ref),
            &mut Sink::Nearest {
                q_ref,
                best: &mut best,
            },
        )?;
        Ok(best.0)
    }

    fn solve(
        &self,
        world_from_tcp: &Isometry3<f64>,
        q_ref: Option<&[f64; NUM_JOINTS]>,
        sink: &mut Sink<'_>,
    ) -> Result<(), RobotError> {
        let joints = &self.params.joints;
        let off = joints.map(|j| j.theta_offset);
        let frame0_from_flange = self
            .world_from_frame0
            .inv_mul(&(world_from_tcp * self.tcp_from_flange));
        if !is_finite_iso(world_from_tcp) || !is_finite_iso(&frame0_from_flange) {
            return Err(RobotError::Unreachable {
                pose: format_pose(world_from_tcp),
                reason: "the pose (or the robot placement) is not finite".into(),
            });
        }
        let r06: Matrix3<f64> = frame0_from_flange
            .rotation
            .to_rotation_matrix()
            .into_inner();
        let z6 = r06.column(2).into_owned();
        let wc = frame0_from_flange.translation.vector - joints[5].d * z6;

        // Structural constants (see module docs / derivation below).
        let a1 = joints[1].a;
        let a2 = joints[2].a;
        let a3 = joints[3].a;
        let d4 = joints[3].d;
        let d1 = joints[0].d;
        let e = joints[1].d + joints[2].d; // lateral offset along z2 = z3
        let l = a3.hypot(d4);
        let psi = d4.atan2(a3);

        // Joint 1. Wrist centre in frame 0 = RotZ(θ1)·(r, e, ·) with r = a1 + X c2 − Y s2, so
        // ρ² = r² + e² and θ1 = atan2(py, px) − atan2(e, r); r = ±sqrt(ρ² − e²) (front/back).
        let rho2 = wc.x * wc.x + wc.y * wc.y;
        let mut fails = Failures::default();
        let mut branches1 = [(0.0f64, 0.0f64); 2];
        let n1;
        if rho2.sqrt() < SINGULARITY_TOLERANCE && e.abs() < SINGULARITY_TOLERANCE {
            let Some(qr) = q_ref else {
                return Err(RobotError::Singular {
                    pose: format_pose(world_from_tcp),
                    reason: format!(
                        "shoulder singularity: the wrist centre lies on the joint-1 axis ({:.3e} mm from it), joint 1 is undetermined",
                        rho2.sqrt() * 1e3
                    ),
                });
            };
            let t1 = qr[0] + off[0];
            let (s1, c1) = t1.sin_cos();
            branches1[0] = (t1, wc.x * c1 + wc.y * s1);
            n1 = 1;
        } else {
            let h2 = rho2 - e * e;
            if h2 < -1e-15 {
                return Err(RobotError::Unreachable {
                    pose: format_pose(world_from_tcp),
                    reason: format!(
                        "wrist centre is {:.3} mm from the joint-1 axis, closer than the lateral offset {:.3} mm",
                        rho2.sqrt() * 1e3,
                        e.abs() * 1e3
                    ),
                });
            }
            let r = h2.max(0.0).sqrt();
            let phi = wc.y.atan2(wc.x);
            branches1[0] = (phi - e.atan2(r), r);
            branches1[1] = (phi - e.atan2(-r), -r);
            n1 = 2;
        }

        let vz = wc.z - d1;
        let rot_x_90 = *Rotation3::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2).matrix();
        let mut seen = [[0.0f64; NUM_JOINTS]; 8];
        let mut n_seen = 0usize;
        let mut accepted = 0usize;
        for &(t1, r) in &branches1[..n1] {
            // Joints 2-3 in the arm plane: u = X c2 − Y s2, v = −(X s2 + Y c2), with
            // X = a2 + a3 c3 − d4 s3, Y = a3 s3 + d4 c3, so u² + v² = a2² + l² + 2 a2 l cos(θ3 + ψ).
            let u = r - a1;
            let v = vz;
            let dist = u.hypot(v);
            let k = (u * u + v * v - a2 * a2 - l * l) / (2.0 * a2 * l);
            if k.abs() > 1.0 + REACH_SLACK {
                let (excess, what) = if k > 0.0 {
                    (dist - (a2 + l), "beyond the maximal reach")
                } else {
                    ((a2 - l).abs() - dist, "inside the minimal reach")
                };
                if fails.reach.is_none_or(|(x, _, _)| excess < x) {
                    fails.reach = Some((excess, what, wc));
                }
                continue;
            }
            let acos_k = k.clamp(-1.0, 1.0).acos();
            for t3 in [acos_k - psi, -acos_k - psi] {
                let (s3, c3) = t3.sin_cos();
                let x = a2 + a3 * c3 - d4 * s3;
                let y = a3 * s3 + d4 * c3;
                let t2 = (-y * u - x * v).atan2(x * u - y * v);
                // Nearest solution only: a branch whose joints 1–3 alone are already as far from the reference
                // as the best so far cannot win (the distance is a sum over the joints), so its wrist is not
                // solved. (Unlike the full scan, a pruned branch is not remembered for the duplicate check:
                // the result differs only where two branches lie within 1e-12 rad of each other at equal
                // distance.)
                if self.arm_cannot_win([t1, t2, t3], &off, sink) {
                    continue;
                }

                // Wrist: R36 = RotX(−90°)·RotZ(θ4)·RotY(−θ5)·RotZ(θ6), so W = RotX(90°)·R03ᵀ·R06 is a ZYZ
                // product with middle angle β = −θ5: W[:,2] = (c4 sβ, s4 sβ, cβ).
                let r03 = (self.link_transform(0, t1 - off[0]).rotation
                    * self.link_transform(1, t2 - off[1]).rotation
                    * self.link_transform(2, t3 - off[2]).rotation)
                    .to_rotation_matrix();
                let w = rot_x_90 * r03.matrix().transpose() * r06;
                let h = w[(0, 2)].hypot(w[(1, 2)]);
                let mut t4s = [0.0f64; 2];
                let n4;
                if h < SINGULARITY_TOLERANCE {
                    let Some(qr) = q_ref else {
                        return Err(RobotError::Singular {
                            pose: format_pose(world_from_tcp),
                            reason: format!(
                                "wrist singularity: joints 4 and 6 are aligned (|sin q5| = {h:.3e}), only q4 + q6 is determined"
                            ),
                        });
                    };
                    t4s[0] = qr[3] + off[3];
                    n4 = 1;
                } else {
                    t4s[0] = w[(1, 2)].atan2(w[(0, 2)]);
                    t4s[1] = (-w[(1, 2)]).atan2(-w[(0, 2)]);
                    n4 = 2;
                }
                for &t4 in &t4s[..n4] {
                    // V = RotZ(−θ4)·W = RotY(β)·RotZ(θ6): row 1 = (s6, c6, 0), column 2 = (sβ, 0, cβ).
                    let vm = Rotation3::from_axis_angle(&Vector3::z_axis(), -t4).matrix() * w;
                    let t6 = vm[(1, 0)].atan2(vm[(1, 1)]);
                    let t5 = -vm[(0, 2)].atan2(vm[(2, 2)]);
                    let mut base = [t1, t2, t3, t4, t5, t6];
                    for (b, o) in base.iter_mut().zip(off.iter()) {
                        *b = wrap_angle(*b - o);
                    }
                    // Branches coincide on the workspace boundary (elbow stretched/folded): skip repeats.
                    let dup = seen[..n_seen].iter().any(|s| {
                        s.iter()
                            .zip(base.iter())
                            .all(|(a, b)| wrap_angle(a - b).abs() <= DUPLICATE_TOLERANCE)
                    });
                    if dup {
                        continue;
                    }
                    if n_seen < seen.len() {
                        seen[n_seen] = base;
                        n_seen += 1;
                    }
                    if self.push_variants(&base, sink, &mut fails) {
                        accepted += 1;
                    }
                }
            }
        }
        if accepted > 0 {
            return Ok(());
        }
        let pose = format_pose(world_from_tcp);
        if let Some((viol, joint, value)) = fails.limits {
            let l = self.params.limits[joint - 1];
            debug_assert!(viol > 0.0);
            return Err(RobotError::OutOfLimits {
                pose,
                joint,
                value_deg: value.to_degrees(),
                min_deg: l.min.to_degrees(),
                max_deg: l.max.to_degrees(),
            });
        }
        if let Some((excess, what, wc)) = fails.reach {
            let wcw = self.world_from_frame0 * Point3::from(wc);
            return Err(RobotError::Unreachable {
                pose,
                reason: format!(
                    "wrist centre ({:.3}, {:.3}, {:.3}) mm (world) is {:.3} mm {what} of the arm",
                    wcw.x * 1e3,
                    wcw.y * 1e3,
                    wcw.z * 1e3,
                    excess * 1e3
                ),
            });
        }
        Err(RobotError::Unreachable {
            pose,
            reason: "no inverse-kinematics solution".into(),
        })
    }

    /// Whether, for the nearest-solution sink, the arm joints θ1–θ3 of a branch are already at least as far
    /// from the reference as the best solution so far: the part of [`Kinematics::joint_distance`]'s sum over
    /// joints 1–3, each at its in-range ±2π variant nearest the reference (as [`Kinematics::push_variants`]
    /// chooses it), is a lower bound of the whole (the sum's terms are ≥ 0 and summed in joint order, so the
    /// rounded prefix is ≤ the rounded whole). False for the other sink, before a best exists, or when a joint
    /// has no in-range variant (the full branch reports it).
    fn arm_cannot_win(&self, t: [f64; 3], off: &[f64; NUM_JOINTS], sink: &Sink<'_>) -> bool {
        let Sink::Nearest { q_ref, best } = sink else {
            return false;
        };
        if !best.1.is_finite() {
            return false;
        }
        let mut s = 0.0;
        for i in 0..3 {
            let base = wrap_angle(t[i] - off[i]);
            let lim = self.params.limits[i];
            let Some(q) = [-1.0, 0.0, 1.0]
                .into_iter()
                .map(|k| base + k * TAU)
                .filter(|&q| lim.contains(q))
                .min_by(|a, b| (a - q_ref[i]).abs().total_cmp(&(b - q_ref[i]).abs()))
            else {
                return false;
            };
            let d = (q - q_ref[i]) * self.weights[i];
            s += d * d;
        }
        s.sqrt() >= best.1
    }

    /// From one branch (joint values wrapped into (−π, π]) form every in-range ±2π variant and hand them to
    /// the sink (all of them, or only the per-joint nearest to the reference: the weighted distance is a
    /// sum over joints, so the nearest variant is chosen joint by joint). Returns false (and records the
    /// violation) if some joint has no in-range variant.
    fn push_variants(
        &self,
        base: &[f64; NUM_JOINTS],
        sink: &mut Sink<'_>,
        fails: &mut Failures,
    ) -> bool {
        let mut cand = [[0.0f64; 3]; NUM_JOINTS];
        let mut ncand = [0usize; NUM_JOINTS];
        let mut worst: Option<(f64, usize, f64)> = None;
        for i in 0..NUM_JOINTS {
            let lim = self.params.limits[i];
            for k in [-1.0, 0.0, 1.0] {
                let q = base[i] + k * TAU;
                if lim.contains(q) {
                    cand[i][ncand[i]] = q;
                    ncand[i] += 1;
                }
            }
            if ncand[i] == 0 {
                let viol = (lim.min - base[i]).max(base[i] - lim.max);
                if worst.is_none_or(|(w, _, _)| viol > w) {
                    worst = Some((viol, i + 1, base[i]));
                }
            }
        }
        if let Some(w) = worst {
            if fails.limits.is_none_or(|(f, _, _)| w.0 < f) {
                fails.limits = Some(w);
            }
            return false;
        }
        match sink {
            Sink::Nearest { q_ref, best } => {
                let mut q = [0.0; NUM_JOINTS];
                for i in 0..NUM_JOINTS {
                    q[i] = cand[i][..ncand[i]]
                        .iter()
                        .copied()
                        .min_by(|a, b| (a - q_ref[i]).abs().total_cmp(&(b - q_ref[i]).abs()))
                        .unwrap_or(base[i]);
                }
                let d = self.joint_distance(&q, q_ref);
                if d < best.1 {
                    **best = (q, d);
                }
            }
            Sink::All(out) => {
                let mut idx = [0usize; NUM_JOINTS];
                'odometer: loop {
                    let mut q = [0.0; NUM_JOINTS];
                    for i in 0..NUM_JOINTS {
                        q[i] = cand[i][idx[i]];
                    }
                    out.push(q);
                    let mut i = 0;
                    loop {
                        if i == NUM_JOINTS {
                            break 'odometer;
                        }
                        idx[i] += 1;
                        if idx[i] < ncand[i] {
                            break;
                        }
                        idx[i] = 0;
                        i += 1;
                    }
                }
            }
        }
        true
    }
}
