//! The corrected trajectory as an ABB RAPID module (`corrected.mod`, issue 14's second robot language): the
//! decimated points of [`crate::export`] as `robtarget`s in a work object of the job's world frame, the tool
//! with its load, one `speeddata` per feed level, a `zonedata` within the path tolerance, and `main()` with
//! `MoveAbsJ` to the first point and one `MoveL` per point.
//!
//! ABB conventions written (RAPID reference manual, data types `robtarget`, `confdata`, `tooldata`,
//! `wobjdata`, `speeddata`, `zonedata`; check them on the controller — `CRobT`, `CJointT` at a known joint
//! position — before cutting):
//! - orientations are unit quaternions `[q1, q2, q3, q4]` = `[w, x, y, z]` (scalar first), written with q1 ≥ 0;
//! - `confdata [cf1, cf4, cf6, cfx]`: cf1, cf4, cf6 the quadrant of axes 1, 4 and 6, ⌊q/90°⌋ (0 for [0°, 90°),
//!   −1 for [−90°, 0°), …); cfx = 4·(wrist centre behind axis 1) + 2·(wrist centre behind the lower arm) +
//!   (q5 < 0), the table 0…7 of the manual;
//! - the robot's base frame is the floor mount (`robot.base_*` of the job: where axis 1 meets the mounting
//!   surface); `wJob.uframe` is the job's world frame in it, the points are in the job's world frame;
//! - RAPID `num` is single precision: a coordinate of 1 000–2 000 mm is stored to 0.06 µm; the decimation
//!   keeps [`F32_MARGIN`] of the tolerance for it.
//!
//! Path tolerance, as for VAL3 ([`crate::export::val3_program`]): Douglas–Peucker at half of it (less the
//! rounding margin), the corner zones (`pzone_tcp`) the other half, so the blended path stays within it.

use nalgebra::{Isometry3, Matrix3, Rotation3, SymmetricEigen, UnitQuaternion, Vector3};

use crate::export::{configuration, Config, Decimation, ExportStep};
use crate::kinematics::{Kinematics, NUM_JOINTS};

/// Share of the path tolerance kept for RAPID's single-precision coordinates (m): |x| < 4 m is stored to
/// 2⁻²²·4 m / 2 ≈ 0.24 µm at worst per axis; the points of a robot's reach (< 2 m) to 0.12 µm.
pub const F32_MARGIN: f64 = 0.25e-6;

/// ABB's configuration of a joint solution: quadrants of axes 1, 4, 6 and the cfx branch number 0…7.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConfData {
    pub cf1: i32,
    pub cf4: i32,
    pub cf6: i32,
    pub cfx: i32,
}

/// The quadrant of a joint angle (rad): ⌊q / 90°⌋.
pub fn quadrant(q: f64) -> i32 {
    (q / std::f64::consts::FRAC_PI_2).floor() as i32
}

/// The `confdata` of the joint solution `q` (rad) of `kin`. cfx from the wrist centre c (flange origin − d6·z6):
/// behind axis 1 when c is behind the plane of axes 1 and its normal x1 (x < 0 in joint 1's frame, as
/// Stäubli's `lefty`); behind the lower arm when c lies on the back side of the line through axes 2 and 3
/// (the side opposite to the reach direction x1 when the lower arm stands upright, turning with it); the
/// axis-5 bit is the sign of q5.
pub fn confdata(kin: &Kinematics, q: &[f64; NUM_JOINTS]) -> ConfData {
    let f = kin.joint_frames(q);
    let flange = kin.fk_flange(q);
    let d6 = kin.joints()[5].d;
    let c = flange.translation.vector - d6 * (flange.rotation * Vector3::z());
    let x1 = f[1].rotation * Vector3::x();
    let z1 = f[1].rotation * Vector3::z();
    let behind_axis1 = (c - f[1].translation.vector).dot(&x1) < 0.0;
    // The lower arm runs from axis 2 (frame 2's origin) to axis 3 (frame 3's origin) in the arm plane, whose
    // normal is axis 2 (z2). Its front side: z2 × u turned so that it is x1 for u = z1 (arm upright).
    let z2 = f[2].rotation * Vector3::z();
    let u = f[3].translation.vector - f[2].translation.vector;
    let sign = z2.cross(&z1).dot(&x1).signum();
    let front = sign * z2.cross(&u);
    let behind_lower_arm = (c - f[2].translation.vector).dot(&front) < 0.0;
    ConfData {
        cf1: quadrant(q[0]),
        cf4: quadrant(q[3]),
        cf6: quadrant(q[5]),
        cfx: 4 * behind_axis1 as i32 + 2 * behind_lower_arm as i32 + (q[4] < 0.0) as i32,
    }
}

/// The load of the tool (`tooldata.tload`): mass (kg), centre of mass in the flange frame (m), inertia about the
/// centre of mass in flange axes [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (kg·m²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolLoad {
    pub mass: f64,
    pub com: [f64; 3],
    pub inertia: [f64; 6],
}

/// Settings of the RAPID export.
#[derive(Debug, Clone, PartialEq)]
pub struct RapidSettings {
    /// Path tolerance (m), default 5e-6: decimation (half, less [`F32_MARGIN`]) + corner zones (half).
    pub tolerance: f64,
    /// Orientation tolerance (rad) between the kept points (default 0.01°), also the zones' `zone_ori`.
    pub angle_tolerance: f64,
    /// TCP speed of the joint move to the first point (m/s), default 0.05.
    pub approach_speed: f64,
    /// The spindle and tool carried by the flange.
    pub load: ToolLoad,
    /// Names written into the header comment (setpoint file, job file).
    pub source: String,
}

/// The module and what it kept.
#[derive(Debug, Clone, PartialEq)]
pub struct RapidProgram {
    /// The module text (README "A robot program").
    pub text: String,
    /// Indices of the steps kept as points.
    pub kept: Vec<usize>,
    /// Largest distance (m) from a step to the polyline through the points as written (rounded to single
    /// precision).
    pub deviation: f64,
}

/// Why a RAPID module cannot be written: the arm or wrist branch (cfx) changes between two kept points, at the
/// step of that index (a linear move cannot change it).
#[derive(Debug, Clone, PartialEq)]
pub struct BranchChange {
    pub step: usize,
    pub from: Config,
    pub to: Config,
}

/// A quaternion as RAPID writes it, [w, x, y, z] with w ≥ 0.
pub fn wxyz(r: &UnitQuaternion<f64>) -> [f64; 4] {
    let q = r.quaternion();
    let s = if q.w < 0.0 { -1.0 } else { 1.0 };
    // (+ 0.0: no "-0" in the text.)
    [s * q.w + 0.0, s * q.i + 0.0, s * q.j + 0.0, s * q.k + 0.0]
}

/// The position `[x, y, z]` (mm, 0.1 µm) and the orientation `[q1, q2, q3, q4]` of a pose, as RAPID writes them.
fn pose_parts(p: &Isometry3<f64>) -> String {
    let t = p.translation.vector * 1e3;
    let q = wxyz(&p.rotation);
    format!(
        "[{:.4}, {:.4}, {:.4}], [{:.9}, {:.9}, {:.9}, {:.9}]",
        t.x, t.y, t.z, q[0], q[1], q[2], q[3]
    )
}

/// A RAPID `pose` `[[x, y, z], [q1, q2, q3, q4]]` (mm).
fn pose(p: &Isometry3<f64>) -> String {
    format!("[{}]", pose_parts(p))
}

/// A number as the controller stores it (single precision).
pub fn as_num(x: f64) -> f64 {
    x as f32 as f64
}

/// `tload` of a [`ToolLoad`]: mass, cog (mm), aom = the principal axes of the inertia (a right-handed
/// rotation), ix, iy, iz the principal moments (kg·m²).
fn tload(l: &ToolLoad) -> String {
    let i = l.inertia;
    let m = Matrix3::new(i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2]);
    let e = SymmetricEigen::new(m);
    let mut v = e.eigenvectors;
    if v.determinant() < 0.0 {
        v.column_mut(2).neg_mut();
    }
    let aom = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(v));
    let q = wxyz(&aom);
    let c = l.com.map(|x| x * 1e3);
    format!(
        "[{}, [{:.4}, {:.4}, {:.4}], [{:.9}, {:.9}, {:.9}, {:.9}], {}, {}, {}]",
        l.mass,
        c[0],
        c[1],
        c[2],
        q[0],
        q[1],
        q[2],
        q[3],
        e.eigenvalues[0],
        e.eigenvalues[1],
        e.eigenvalues[2]
    )
}

const NO_EAX: &str = "[9E9, 9E9, 9E9, 9E9, 9E9, 9E9]";

/// The RAPID module of `steps` with joint solutions `q` (from [`crate::export::follow_ik`]): `tTool` (flange
/// → TCP and the tool load), `wJob` (the job's world frame in the robot's base frame), one `speeddata vFeed{k}`
/// per feed level (the largest commanded feed over the move, 0.1 mm/s up), `zPath` (corner zones of half the
/// tolerance), `jStart`, the `robtarget`s `pPoint{k}` (the job's world frame), then `main()`: `MoveAbsJ jStart`
/// and a `MoveL` to each point, `fine` at the last one and at a change of the machine state (commented; the
/// module does not command the spindle).
pub fn rapid_program(
    kin: &Kinematics,
    steps: &[ExportStep],
    q: &[[f64; NUM_JOINTS]],
    set: &RapidSettings,
) -> Result<RapidProgram, BranchChange> {
    let mut d = rapid_decimation(set);
    d.push(0, steps, q);
    rapid_text(kin, &d, set)
}

/// A position as the controller stores it: mm rounded to 0.1 µm, then to single precision (m).
fn written(p: &Vector3<f64>) -> Vector3<f64> {
    p.map(|x| as_num((x * 1e7).round() / 1e4) * 1e-3)
}

/// The decimation of a RAPID module: half the path tolerance less [`F32_MARGIN`] (at least a quarter of it),
/// the orientation tolerance, the deviation measured to the points as written ([`RapidSettings`]).
pub fn rapid_decimation(set: &RapidSettings) -> Decimation {
    let dp = (0.5 * set.tolerance - F32_MARGIN).max(0.25 * set.tolerance);
    Decimation::new(dp, set.angle_tolerance, Some(written))
}

/// The RAPID module of the decimated steps `d` ([`rapid_decimation`]), as [`rapid_program`] describes it.
pub fn rapid_text(
    kin: &Kinematics,
    d: &Decimation,
    set: &RapidSettings,
) -> Result<RapidProgram, BranchChange> {
    let pts = &d.kept;
    let confs: Vec<ConfData> = pts.iter().map(|p| confdata(kin, &p.q)).collect();
    for (k, w) in confs.windows(2).enumerate() {
        if w[0].cfx != w[1].cfx {
            return Err(BranchChange {
                step: pts[k + 1].index,
                from: configuration(kin, &pts[k].q),
                to: configuration(kin, &pts[k + 1].q),
            });
        }
    }
    let (levels, moves) = d.feed_levels();
    let zone_mm = 0.5 * set.tolerance * 1e3;
    let zone_deg = set.angle_tolerance.to_degrees();
    let mut t = String::new();
    t.push_str("MODULE Corrected\n");
    t.push_str(&format!(
        "  ! Written by robot-proc {} export from {}\n",
        env!("CARGO_PKG_VERSION"),
        set.source
    ));
    t.push_str(&format!(
        "  ! {} setpoints -> {} points; path tolerance {:.3} um ({:.3} um decimation incl. single-precision num, {:.3} um corner zones); largest distance of a setpoint to the polyline {:.3} um\n",
        d.steps,
        pts.len(),
        set.tolerance * 1e6,
        0.5 * set.tolerance * 1e6,
        0.5 * set.tolerance * 1e6,
        d.deviation * 1e6
    ));
    t.push_str("  ! Units mm, deg, mm/s; quaternions [q1, q2, q3, q4] = [w, x, y, z]; confdata [cf1, cf4, cf6, cfx]\n");
    t.push_str(&format!(
        "  PERS tooldata tTool := [TRUE, {}, {}];\n",
        pose(kin.flange_from_tcp()),
        tload(&set.load)
    ));
    t.push_str(&format!(
        "  PERS wobjdata wJob := [FALSE, TRUE, \"\", {}, [[0, 0, 0], [1, 0, 0, 0]]];\n",
        pose(&kin.world_from_base().inverse())
    ));
    t.push_str("  ! wJob.uframe: the job's world frame in the robot's base frame (floor mount, robot.base_*)\n");
    t.push_str(&format!(
        "  CONST speeddata vApproach := [{:.1}, 30, 5000, 1000];\n",
        set.approach_speed * 1e3
    ));
    for (k, l) in levels.iter().enumerate() {
        t.push_str(&format!(
            "  CONST speeddata vFeed{k} := [{:.1}, 500, 5000, 1000];\n",
            *l as f64 * 0.1
        ));
    }
    t.push_str(&format!(
        "  CONST zonedata zPath := [FALSE, {zone_mm:.4}, {zone_mm:.4}, {zone_mm:.4}, {zone_deg:.4}, {zone_mm:.4}, {zone_deg:.4}];\n"
    ));
    let q0 = pts[0].q.map(f64::to_degrees);
    t.push_str(&format!(
        "  CONST jointtarget jStart := [[{:.6}, {:.6}, {:.6}, {:.6}, {:.6}, {:.6}], {NO_EAX}];\n",
        q0[0], q0[1], q0[2], q0[3], q0[4], q0[5]
    ));
    for (k, p) in pts.iter().enumerate() {
        let c = confs[k];
        t.push_str(&format!(
            "  CONST robtarget pPoint{k} := [{}, [{}, {}, {}, {}], {NO_EAX}]; ! t = {} s, setpoint line {}\n",
            pose_parts(&p.step.pose),
            c.cf1,
            c.cf4,
            c.cf6,
            c.cfx,
            p.step.t,
            p.step.line
        ));
    }
    t.push_str("\n  PROC main()\n    ConfL \\On;\n    SingArea \\Off;\n");
    t.push_str("    ! joint move to the first point (the configuration of the IK), slow: clear the way first\n");
    t.push_str("    MoveAbsJ jStart \\NoEOffs, vApproach, fine, tTool \\WObj:=wJob;\n");
    for (k, p) in pts.iter().enumerate().skip(1) {
        // A stop at the last point and before a change of the machine state (as VAL3's waitEndMove()).
        let stop = pts.get(k + 1).is_none_or(|n| n.change);
        if p.change {
            let (tl, sp, w) = p.step.machine;
            t.push_str(&format!(
                "    ! machine state changes at the next point: tool T{tl}, spindle code {sp}, {:.1} rpm (not commanded by this module)\n",
                w * 60.0 / std::f64::consts::TAU
            ));
        }
        t.push_str(&format!(
            "    MoveL pPoint{k}, vFeed{}, {}, tTool \\WObj:=wJob;\n",
            moves[k - 1],
            if stop { "fine" } else { "zPath" }
        ));
    }
    t.push_str("  ENDPROC\nENDMODULE\n");
    Ok(RapidProgram {
        text: t,
        kept: pts.iter().map(|p| p.index).collect(),
        deviation: d.deviation,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadrants_as_the_manual_numbers_them() {
        for (deg, cf) in [
            (0.0, 0),
            (45.0, 0),
            (90.0, 1),
            (179.0, 1),
            (-0.1, -1),
            (-90.0, -1),
            (-91.0, -2),
            (270.0, 3),
        ] {
            assert_eq!(quadrant(f64::to_radians(deg)), cf, "{deg}");
        }
    }

    #[test]
    fn quaternion_scalar_first_and_positive() {
        let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 3.5);
        let q = wxyz(&r);
        assert!(q[0] >= 0.0);
        // 3.5 rad about z = −(2π − 3.5) about z: [cos, 0, 0, −sin] of half the complement.
        let h = 0.5 * (std::f64::consts::TAU - 3.5);
        assert!((q[0] - h.cos()).abs() < 1e-15 && (q[3] + h.sin()).abs() < 1e-15);
    }

    #[test]
    fn tool_load_principal_axes() {
        // A diagonal inertia is already principal: aom = identity (up to the order of the eigenvalues).
        let l = ToolLoad {
            mass: 35.0,
            com: [0.0, 0.0, 0.12],
            inertia: [0.32, 0.32, 0.11, 0.0, 0.0, 0.0],
        };
        let s = tload(&l);
        assert!(s.starts_with("[35, [0.0000, 0.0000, 120.0000], ["), "{s}");
        let moments: Vec<f64> = s
            .trim_end_matches(']')
            .rsplit(", ")
            .take(3)
            .map(|x| x.parse().unwrap())
            .collect();
        let mut sorted = moments.clone();
        sorted.sort_by(f64::total_cmp);
        assert!((sorted[0] - 0.11).abs() < 1e-12 && (sorted[2] - 0.32).abs() < 1e-12);
    }
}
