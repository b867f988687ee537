//! A robot program from the corrected commanded trajectory: the joint-space trajectory by the TX200's analytic
//! IK followed continuously from the job's reference configuration, Stäubli's configuration flags of each
//! solution, the Rx-Ry-Rz angles of a pose, and the decimation of the Cartesian path within a stated
//! tolerance (Douglas–Peucker: Douglas & Peucker, *Cartographica* 10(2), 1973, on the TCP positions, with the
//! orientation checked against the controller's linear interpolation between the kept points).
//!
//! Stäubli conventions assumed (VAL3 reference manual, `trsf` and `config` types; check them against the
//! controller with `here()` / `config()` at a known joint position before cutting):
//! - a `trsf` {x, y, z, rx, ry, rz} is R = Rx(rx)·Ry(ry)·Rz(rz) (rotations about the moving x, y′, z″ axes);
//! - shoulder `righty` when the wrist centre is in front of axis 1 (on the side of the arm's reach at q1),
//!   `lefty` behind it; elbow `epositive` when q3 ≥ 0; wrist `wpositive` when q5 ≥ 0.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use crate::error::RobotError;
pub use crate::export_stream::{Decimation, KeptPoint, WINDOW_STEPS};
use crate::kinematics::{Kinematics, NUM_JOINTS};

/// Shoulder configuration (Stäubli `shoulder`): wrist centre in front of axis 1 (`righty`) or behind (`lefty`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shoulder {
    Righty,
    Lefty,
}

/// Elbow configuration (Stäubli `elbow`): sign of q3.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Elbow {
    Epositive,
    Enegative,
}

/// Wrist configuration (Stäubli `wrist`): sign of q5.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wrist {
    Wpositive,
    Wnegative,
}

/// The configuration of a joint solution, as VAL3 names it in a `config` {shoulder, elbow, wrist}.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Config {
    pub shoulder: Shoulder,
    pub elbow: Elbow,
    pub wrist: Wrist,
}

impl Shoulder {
    /// The VAL3 keyword.
    pub fn as_str(self) -> &'static str {
        match self {
            Shoulder::Righty => "righty",
            Shoulder::Lefty => "lefty",
        }
    }
}

impl Elbow {
    /// The VAL3 keyword.
    pub fn as_str(self) -> &'static str {
        match self {
            Elbow::Epositive => "epositive",
            Elbow::Enegative => "enegative",
        }
    }
}

impl Wrist {
    /// The VAL3 keyword.
    pub fn as_str(self) -> &'static str {
        match self {
            Wrist::Wpositive => "wpositive",
            Wrist::Wnegative => "wnegative",
        }
    }
}

impl std::fmt::Display for Config {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}, {}, {}",
            self.shoulder.as_str(),
            self.elbow.as_str(),
            self.wrist.as_str()
        )
    }
}

/// The configuration of the joint solution `q` (rad) of `kin`: the wrist centre (flange origin − d6·z6) in the
/// frame of joint 1 gives the shoulder (x ≥ 0: in front of axis 1), q3 the elbow, q5 the wrist.
pub fn configuration(kin: &Kinematics, q: &[f64; NUM_JOINTS]) -> Config {
    let frames = kin.joint_frames(q);
    let flange = kin.fk_flange(q);
    let d6 = kin.joints()[5].d;
    let wc = flange.translation.vector - d6 * (flange.rotation * Vector3::z());
    // frames[1] is joint 1's frame in the world (frames[0] is frame 0).
    let in1 = frames[1].inverse_transform_point(&Point3::from(wc));
    Config {
        shoulder: if in1.x >= 0.0 {
            Shoulder::Righty
        } else {
            Shoulder::Lefty
        },
        elbow: if q[2] >= 0.0 {
            Elbow::Epositive
        } else {
            Elbow::Enegative
        },
        wrist: if q[4] >= 0.0 {
            Wrist::Wpositive
        } else {
            Wrist::Wnegative
        },
    }
}

/// Stäubli's Rx-Ry-Rz angles (rad) of a rotation: R = Rx(rx)·Ry(ry)·Rz(rz). At ry = ±90° (gimbal lock) rz = 0
/// and rx takes the whole rotation about x.
pub fn rxryrz(r: &UnitQuaternion<f64>) -> [f64; 3] {
    let m = r.to_rotation_matrix().into_inner();
    let sb = m[(0, 2)].clamp(-1.0, 1.0);
    let ry = sb.asin();
    if (1.0 - sb.abs()) < 1e-12 {
        return [m[(2, 1)].atan2(m[(1, 1)]), ry, 0.0];
    }
    [
        (-m[(1, 2)]).atan2(m[(2, 2)]),
        ry,
        (-m[(0, 1)]).atan2(m[(0, 0)]),
    ]
}

/// The rotation Rx(rx)·Ry(ry)·Rz(rz) (rad): the inverse of [`rxryrz`].
pub fn from_rxryrz(a: [f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a[0])
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), a[1])
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a[2])
}

/// Joint solutions of `poses` (rad), each the IK solution nearest the previous one (the first nearest `q_ref`).
/// Error: the index of the first pose without a solution, with the IK's reason.
pub fn follow_ik(
    kin: &Kinematics,
    poses: &[Isometry3<f64>],
    q_ref: &[f64; NUM_JOINTS],
) -> Result<Vec<[f64; NUM_JOINTS]>, (usize, RobotError)> {
    let mut q = *q_ref;
    let mut out = Vec::with_capacity(poses.len());
    for (i, p) in poses.iter().enumerate() {
        q = kin.ik_nearest(p, &q).map_err(|e| (i, e))?;
        out.push(q);
    }
    Ok(out)
}

/// Distance (m) from `p` to the segment [a, b], and the parameter u ∈ [0, 1] of its nearest point.
pub fn point_segment(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> (f64, f64) {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let u = if l2 > 0.0 {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((a + ab * u - p).norm(), u)
}

/// Douglas–Peucker decimation of a pose sequence: the indices kept (first and last always, and every index of
/// `keep`, ascending), such that every pose i between two kept ones a < b lies within `tol_m` of the segment
/// [p_a, p_b] and its orientation within `tol_rad` of slerp(R_a, R_b, u) at the parameter u of its nearest
/// point on the segment (the controller's linear move interpolates the orientation along the position).
/// Iterative (explicit stack): O(n log n) on typical paths.
pub fn decimate(poses: &[Isometry3<f64>], tol_m: f64, tol_rad: f64, keep: &[usize]) -> Vec<usize> {
    decimate_by(poses.len(), |i| &poses[i], tol_m, tol_rad, keep)
}

/// [`decimate`] of the `n` poses `pose(0)`, …, `pose(n − 1)`, wherever they are held (the export's steps: no
/// copy of a long program's poses).
pub fn decimate_by<'a>(
    n: usize,
    pose: impl Fn(usize) -> &'a Isometry3<f64>,
    tol_m: f64,
    tol_rad: f64,
    keep: &[usize],
) -> Vec<usize> {
    if n <= 2 {
        return (0..n).collect();
    }
    let mut anchors: Vec<usize> = std::iter::once(0)
        .chain(keep.iter().copied().filter(|&k| k > 0 && k < n - 1))
        .chain(std::iter::once(n - 1))
        .collect();
    anchors.sort_unstable();
    anchors.dedup();
    let mut kept = vec![false; n];
    let mut stack: Vec<(usize, usize)> = anchors.windows(2).map(|w| (w[0], w[1])).collect();
    for &a in &anchors {
        kept[a] = true;
    }
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (pa, pb) = (pose(a).translation.vector, pose(b).translation.vector);
        let (ra, rb) = (pose(a).rotation, pose(b).rotation);
        let mut worst = (1.0, 0usize);
        for i in a + 1..b {
            let p = pose(i);
            let (d, u) = point_segment(&p.translation.vector, &pa, &pb);
            let r = ra.slerp(&rb, u);
            let ang = r.angle_to(&p.rotation);
            let excess = (d / tol_m).max(ang / tol_rad);
            if excess > worst.0 {
                worst = (excess, i);
            }
        }
        if worst.1 != 0 {
            kept[worst.1] = true;
            stack.push((a, worst.1));
            stack.push((worst.1, b));
        }
    }
    (0..n).filter(|&i| kept[i]).collect()
}

/// One commanded step of the trajectory to export: time (s), pose `world_from_tcp` (m), commanded feed (m/s),
/// machine state (tool, spindle code, spindle speed rad/s) and the CSV line it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct ExportStep {
    pub t: f64,
    pub pose: Isometry3<f64>,
    pub feed: f64,
    pub machine: (u32, u32, f64),
    pub line: usize,
}

/// Settings of the VAL3 export.
#[derive(Debug, Clone, PartialEq)]
pub struct Val3Settings {
    /// Path tolerance (m), default 5e-6: half of it bounds the decimated polyline (Douglas–Peucker), the other
    /// half the Cartesian blending (`leave` = `reach` = tolerance / 2), so the blended path stays within it.
    pub tolerance: f64,
    /// Orientation tolerance (rad) between the kept points, default 0.01°.
    pub angle_tolerance: f64,
    /// Speed of the joint move to the first point (% of the nominal joint speed), default 10.
    pub approach_percent: f64,
    /// Names written into the header comment (setpoint file, job file).
    pub source: String,
}

impl Default for Val3Settings {
    fn default() -> Self {
        Self {
            tolerance: 5e-6,
            angle_tolerance: 0.01f64.to_radians(),
            approach_percent: 10.0,
            source: String::new(),
        }
    }
}

/// The joint-space CSV: `time_s,q1_deg,…,q6_deg,shoulder,elbow,wrist`, one row a step, degrees in Rust's
/// shortest round-trip form.
pub fn joint_csv(kin: &Kinematics, steps: &[ExportStep], q: &[[f64; NUM_JOINTS]]) -> String {
    let mut s = Vec::new();
    write_joint_csv(&mut s, kin, steps, q).expect("writing to memory");
    String::from_utf8(s).expect("ASCII")
}

/// [`joint_csv`] written to `w` row by row (a long program's is gigabytes).
pub fn write_joint_csv(
    w: &mut impl std::io::Write,
    kin: &Kinematics,
    steps: &[ExportStep],
    q: &[[f64; NUM_JOINTS]],
) -> std::io::Result<()> {
    write_joint_header(w)?;
    write_joint_rows(w, kin, steps, q)
}

/// The header line of [`joint_csv`].
pub fn write_joint_header(w: &mut impl std::io::Write) -> std::io::Result<()> {
    writeln!(
        w,
        "time_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg,shoulder,elbow,wrist"
    )
}

/// The rows of [`joint_csv`] of `steps` with their joint solutions `q`.
pub fn write_joint_rows(
    w: &mut impl std::io::Write,
    kin: &Kinematics,
    steps: &[ExportStep],
    q: &[[f64; NUM_JOINTS]],
) -> std::io::Result<()> {
    let mut s = String::with_capacity(256);
    for (st, q) in steps.iter().zip(q) {
        s.clear();
        s.push_str(&st.t.to_string());
        for v in q {
            s.push(',');
            s.push_str(&v.to_degrees().to_string());
        }
        let c = configuration(kin, q);
        s.push_str(&format!(
            ",{},{},{}\n",
            c.shoulder.as_str(),
            c.elbow.as_str(),
            c.wrist.as_str()
        ));
        w.write_all(s.as_bytes())?;
    }
    Ok(())
}

/// A pose as a VAL3 `trsf` literal {x, y, z, rx, ry, rz} (mm, deg; Rx-Ry-Rz).
fn trsf(p: &Isometry3<f64>) -> String {
    let t = p.translation.vector * 1e3;
    let r = rxryrz(&p.rotation).map(f64::to_degrees);
    format!(
        "{{{:.6}, {:.6}, {:.6}, {:.9}, {:.9}, {:.9}}}",
        t.x, t.y, t.z, r[0], r[1], r[2]
    )
}

/// The decimated program and what it kept.
#[derive(Debug, Clone, PartialEq)]
pub struct Val3Program {
    /// The program text (format: module doc of `export_cli`, README).
    pub text: String,
    /// Indices of the steps kept as points.
    pub kept: Vec<usize>,
    /// Largest distance (m) from a step to the decimated polyline.
    pub deviation: f64,
}

/// Why a VAL3 program cannot be written: the configuration changes between two kept points (a linear move
/// cannot change it), at the step of that index.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigChange {
    pub step: usize,
    pub from: Config,
    pub to: Config,
}

/// The VAL3 program of `steps` with joint solutions `q` (from [`follow_ik`]), decimated as a whole: [`val3_text`]
/// of one [`Decimation`] window.
pub fn val3_program(
    kin: &Kinematics,
    steps: &[ExportStep],
    q: &[[f64; NUM_JOINTS]],
    set: &Val3Settings,
) -> Result<Val3Program, ConfigChange> {
    let mut d = val3_decimation(set);
    d.push(0, steps, q);
    val3_text(kin, &d, set)
}

/// The decimation of a VAL3 program: half the path tolerance, the orientation tolerance ([`Val3Settings`]).
pub fn val3_decimation(set: &Val3Settings) -> Decimation {
    Decimation::new(0.5 * set.tolerance, set.angle_tolerance, None)
}

/// The VAL3 program of the decimated steps `d` ([`val3_decimation`]): the points in the job's world frame
/// `fJob` (its placement in the robot's world frame = MDH frame 0), the tool `tTool` (flange → TCP), one `mdesc`
/// per distinct feed (tvel = the largest commanded feed of the move's steps, 0.1 mm/s up), `blend = cartesian`,
/// and `start()`: a joint move to the first solution, then one `movel` per point. Machine-state changes are kept
/// points, with a comment (the program does not command the spindle).
pub fn val3_text(
    kin: &Kinematics,
    d: &Decimation,
    set: &Val3Settings,
) -> Result<Val3Program, ConfigChange> {
    let pts = &d.kept;
    let configs: Vec<Config> = pts.iter().map(|p| configuration(kin, &p.q)).collect();
    for (k, w) in configs.windows(2).enumerate() {
        if w[0] != w[1] {
            return Err(ConfigChange {
                step: pts[k + 1].index,
                from: w[0],
                to: w[1],
            });
        }
    }
    // Speed of the move into point k (k ≥ 1): the largest feed over its steps, in 0.1 mm/s, at least 0.1.
    let (levels, moves) = d.feed_levels();
    let leave_mm = 0.5 * set.tolerance * 1e3;
    let mut t = String::new();
    let tool = kin.flange_from_tcp();
    let frame = kin.world_from_frame0().inverse();
    t.push_str(&format!(
        "// VAL3 application \"corrected\" (readable form), written by robot-proc {} export from {}\n",
        env!("CARGO_PKG_VERSION"),
        set.source
    ));
    t.push_str(&format!(
        "// {} setpoints → {} points; path tolerance {:.3} µm ({:.3} µm decimation + {:.3} µm blending); largest distance of a setpoint to the polyline {:.3} µm\n",
        d.steps,
        pts.len(),
        set.tolerance * 1e6,
        0.5 * set.tolerance * 1e6,
        0.5 * set.tolerance * 1e6,
        d.deviation * 1e6
    ));
    t.push_str(
        "// Units mm, deg; trsf {x, y, z, rx, ry, rz} = Trans(x, y, z)·Rx(rx)·Ry(ry)·Rz(rz).\n",
    );
    t.push_str("// ---- data ----\n");
    t.push_str(&format!(
        "frame fJob = {}  // father world[0]: the job's world frame in the robot's world frame (axis 1 at the height of axis 2)\n",
        trsf(&frame)
    ));
    t.push_str(&format!(
        "tool tTool = {}  // father flange[0]: robot.tool_offset_mm\n",
        trsf(tool)
    ));
    t.push_str(&format!(
        "mdesc mApproach = {{accel 10, vel {:.1}, decel 10, tvel 9999, rvel 9999, blend off, leave 0, reach 0}}\n",
        set.approach_percent
    ));
    for (k, l) in levels.iter().enumerate() {
        t.push_str(&format!(
            "mdesc mDesc[{k}] = {{accel 100, vel 100, decel 100, tvel {:.1}, rvel 360, blend cartesian, leave {leave_mm:.4}, reach {leave_mm:.4}}}\n",
            *l as f64 * 0.1
        ));
    }
    let q0 = pts[0].q.map(f64::to_degrees);
    t.push_str(&format!(
        "joint jStart = {{{:.9}, {:.9}, {:.9}, {:.9}, {:.9}, {:.9}}}\n",
        q0[0], q0[1], q0[2], q0[3], q0[4], q0[5]
    ));
    for (k, p) in pts.iter().enumerate() {
        t.push_str(&format!(
            "pointRx pPoint[{k}] = {} {{{}}}  // father fJob; t = {} s, setpoint line {}\n",
            trsf(&p.step.pose),
            configs[k],
            p.step.t,
            p.step.line
        ));
    }
    t.push_str("// ---- program start() ----\nbegin\n");
    t.push_str("  // joint move to the first point (the configuration of the IK), slow: clear the way first\n");
    t.push_str("  movej(jStart, tTool, mApproach)\n  waitEndMove()\n");
    for (k, p) in pts.iter().enumerate().skip(1) {
        if p.change {
            let (tl, sp, w) = p.step.machine;
            t.push_str(&format!(
                "  waitEndMove()\n  // machine state changes here: tool T{tl}, spindle code {sp}, {:.1} rpm (not commanded by this program)\n",
                w * 60.0 / std::f64::consts::TAU
            ));
        }
        t.push_str(&format!(
            "  movel(pPoint[{k}], tTool, mDesc[{}])\n",
            moves[k - 1]
        ));
    }
    t.push_str("  waitEndMove()\nend\n");
    Ok(Val3Program {
        text: t,
        kept: pts.iter().map(|p| p.index).collect(),
        deviation: d.deviation,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rxryrz_round_trip() {
        for a in [[0.3, -0.4, 2.0], [3.1, 0.01, -1.2], [-2.0, 1.2, 0.5]] {
            let r = from_rxryrz(a);
            let b = rxryrz(&r);
            assert!(from_rxryrz(b).angle_to(&r) < 1e-12, "{a:?} {b:?}");
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-12);
            }
        }
        // Rx(rx)·Ry(ry)·Rz(rz) about the moving axes: the x axis of the result after Rz alone is unchanged
        // by the later-applied (outer) Rx only through its y, z components.
        let r = from_rxryrz([0.0, 0.0, 0.5]);
        assert!((r * Vector3::x() - Vector3::new(0.5f64.cos(), 0.5f64.sin(), 0.0)).norm() < 1e-15);
    }

    #[test]
    fn decimate_line_and_corner() {
        let poses: Vec<_> = (0..=100)
            .map(|i| {
                let t = i as f64 * 1e-3;
                let (x, y) = if i <= 50 { (t, 0.0) } else { (0.05, t - 0.05) };
                Isometry3::translation(x, y, 0.0)
            })
            .collect();
        let k = decimate(&poses, 1e-6, 1e-3, &[]);
        assert_eq!(k, vec![0, 50, 100]);
    }
}
