//! Pins the TX200 forward kinematics (against the data-file check values, hand-derived closed forms and an
//! independent 4×4-matrix MDH product), the analytic IK (round trips, nearest solution, error variants) and
//! the geometric Jacobian (against central finite differences of FK).

use std::f64::consts::PI;

use nalgebra::{Isometry3, Matrix4, Translation3, UnitQuaternion, Vector3};
use robot_proc::kinematics::{
    format_pose, JointLimits, Kinematics, KinematicsParams, MdhJoint, NUM_JOINTS,
    TX200_MILLING_POSTURE,
};
use robot_proc::sample_models::{case_start_pose, tx200_case, CASE_TOOL_LENGTH};
use robot_proc::RobotError;

/// Tiny deterministic LCG (Knuth MMIX constants), uniform in [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next_f64(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
}

fn deg(x: f64) -> f64 {
    x.to_radians()
}

/// Independent oracle: the MDH table of the reference file typed in again (mm, deg), multiplied as plain
/// 4×4 homogeneous matrices RotX(α)·TransX(a)·RotZ(θ)·TransZ(d), with the 642 mm base height.
fn oracle_flange(q: &[f64; 6]) -> Matrix4<f64> {
    // alpha[i-1] (deg), a[i-1] (mm), d_i (mm), offset (deg)
    let table = [
        (0.0, 0.0, 0.0, 0.0),
        (-90.0, 250.0, 0.0, -90.0),
        (0.0, 950.0, 0.0, -90.0),
        (-90.0, 0.0, 800.0, 0.0),
        (90.0, 0.0, 0.0, 0.0),
        (-90.0, 0.0, 194.0, 180.0),
    ];
    let rotx = |a: f64| {
        let (s, c) = a.sin_cos();
        Matrix4::new(
            1.0, 0.0, 0.0, 0.0, 0.0, c, -s, 0.0, 0.0, s, c, 0.0, 0.0, 0.0, 0.0, 1.0,
        )
    };
    let rotz = |t: f64| {
        let (s, c) = t.sin_cos();
        Matrix4::new(
            c, -s, 0.0, 0.0, s, c, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        )
    };
    let trans = |x: f64, z: f64| {
        Matrix4::new(
            1.0, 0.0, 0.0, x, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, z, 0.0, 0.0, 0.0, 1.0,
        )
    };
    let mut t = trans(0.0, 0.642);
    for (i, &(al, a, d, off)) in table.iter().enumerate() {
        t = t * rotx(deg(al)) * trans(a * 1e-3, 0.0) * rotz(q[i] + deg(off)) * trans(0.0, d * 1e-3);
    }
    t
}

fn rot_angle_between(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    a.rotation.angle_to(&b.rotation)
}

fn random_q(rng: &mut Lcg, k: &Kinematics) -> [f64; 6] {
    let mut q = [0.0; 6];
    for (i, l) in k.limits().iter().enumerate() {
        q[i] = rng.range(l.min, l.max);
    }
    q
}

#[test]
fn fk_at_the_reference_check_configurations() {
    let k = Kinematics::tx200(Isometry3::identity(), Isometry3::identity());
    // q = 0: arm vertical, flange at (250, 0, 2586) mm, flange z up.
    let f = k.fk_flange(&[0.0; 6]);
    assert!(
        (f.translation.vector - Vector3::new(0.250, 0.0, 2.586)).norm() < 1e-12,
        "{f}"
    );
    assert!((f.rotation * Vector3::z() - Vector3::z()).norm() < 1e-12);
    // q2 = +90°: arm horizontal along +x, flange at (2194, 0, 642) mm.
    let f = k.fk_flange(&[0.0, deg(90.0), 0.0, 0.0, 0.0, 0.0]);
    assert!(
        (f.translation.vector - Vector3::new(2.194, 0.0, 0.642)).norm() < 1e-12,
        "{f}"
    );
    assert!((f.rotation * Vector3::z() - Vector3::x()).norm() < 1e-12);
    // Milling posture (0, 45°, 90°, 0, 45°, 0). Hand derivation in the arm plane (angles from vertical):
    // upper arm at 45°, forearm at 45° + 90° = 135°, flange axis at 135° + 45° = 180° (straight down):
    // x = 0.25 + 0.95 sin45° + 0.8 sin135° = 0.25 + 1.75·√2/2 = 1.48744 m,
    // z = 0.642 + 0.95 cos45° + 0.8 cos135° − 0.194 = 0.448 + 0.15·√2/2 = 0.55407 m.
    let f = k.fk_flange(&TX200_MILLING_POSTURE);
    let h = 0.5f64.sqrt();
    let hand = Vector3::new(0.25 + 1.75 * h, 0.0, 0.448 + 0.15 * h);
    assert!(
        (f.translation.vector - hand).norm() < 1e-12,
        "{f} vs {hand}"
    );
    // The reference file's rounded value (1487.4, 0, 554.1) mm agrees to its 0.1 mm rounding.
    assert!((f.translation.vector * 1e3 - Vector3::new(1487.4, 0.0, 554.1)).norm() < 0.06);
    assert!(
        (f.rotation * Vector3::z() + Vector3::z()).norm() < 1e-12,
        "flange z must point down"
    );
}

#[test]
fn fk_matches_an_independent_matrix_product() {
    let k = Kinematics::tx200(Isometry3::identity(), Isometry3::identity());
    let mut rng = Lcg(7);
    for _ in 0..300 {
        let q = random_q(&mut rng, &k);
        let t = oracle_flange(&q);
        let f = k.fk_flange(&q).to_homogeneous();
        assert!((t - f).abs().max() < 1e-12, "q = {q:?}\n{t}\n{f}");
    }
}

#[test]
fn placement_and_tool_compose_as_isometries() {
    let wb = Isometry3::from_parts(
        Translation3::new(0.3, -1.2, 0.1),
        UnitQuaternion::from_euler_angles(0.1, -0.2, 0.7),
    );
    let ft = Isometry3::from_parts(
        Translation3::new(0.01, -0.02, 0.3),
        UnitQuaternion::from_euler_angles(0.0, 0.3, 0.0),
    );
    let k0 = Kinematics::tx200(Isometry3::identity(), Isometry3::identity());
    let k = Kinematics::tx200(wb, ft);
    let q = [0.3, 0.2, 1.1, -0.4, 0.9, 2.0];
    let expect = wb * k0.fk_flange(&q) * ft;
    let got = k.fk(&q);
    assert!((expect.to_homogeneous() - got.to_homogeneous()).abs().max() < 1e-14);
    // Joint frames: frame 6 is the flange; the joint-1 axis is the base z axis; J2 ⟂ J1.
    let fr = k.joint_frames(&q);
    assert!(
        (fr[6].to_homogeneous() - k.fk_flange(&q).to_homogeneous())
            .abs()
            .max()
            < 1e-14
    );
    let z1 = fr[1].rotation * Vector3::z();
    let z2 = fr[2].rotation * Vector3::z();
    assert!((z1 - wb.rotation * Vector3::z()).norm() < 1e-14);
    assert!(z1.dot(&z2).abs() < 1e-14);
    // Frames 4 and 5 share the wrist centre, 0.194 m behind the flange along z6.
    let wc = fr[6].translation.vector - 0.194 * (fr[6].rotation * Vector3::z());
    assert!((fr[4].translation.vector - wc).norm() < 1e-14);
    assert!((fr[5].translation.vector - wc).norm() < 1e-14);
}

fn assert_pose_eq(a: &Isometry3<f64>, b: &Isometry3<f64>, what: &str) {
    let dp = (a.translation.vector - b.translation.vector).norm();
    let dr = rot_angle_between(a, b);
    assert!(
        dp <= 1e-9 && dr <= 1e-9,
        "{what}: position error {dp:.3e} m, rotation error {dr:.3e} rad"
    );
}

fn round_trip(k: &Kinematics, seed: u64, n: usize) -> (f64, f64, usize) {
    let mut rng = Lcg(seed);
    let (mut max_dq, mut max_dp, mut total) = (0.0f64, 0.0f64, 0usize);
    let mut done = 0;
    while done < n {
        let q = random_q(&mut rng, k);
        if q[4].abs() < 1e-6 {
            continue; // wrist singularity: a continuum (tested separately)
        }
        done += 1;
        let pose = k.fk(&q);
        let sols = k.ik_all(&pose).unwrap_or_else(|e| panic!("q = {q:?}: {e}"));
        total += sols.len();
        for s in &sols {
            k.check_limits(s).unwrap();
            let p = k.fk(s);
            assert_pose_eq(&p, &pose, &format!("solution {s:?} of q = {q:?}"));
            max_dp = max_dp.max((p.translation.vector - pose.translation.vector).norm());
        }
        // The generating configuration is among the solutions (all ±2π variants are listed).
        let best = sols
            .iter()
            .map(|s| {
                s.iter()
                    .zip(q.iter())
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            best <= 1e-9,
            "q = {q:?} not recovered (closest {best:.3e} rad) among {:?}",
            sols.as_slice()
        );
        max_dq = max_dq.max(best);
        // No duplicates.
        for (i, a) in sols.iter().enumerate() {
            for b in sols.iter().skip(i + 1) {
                assert!(
                    a.iter().zip(b.iter()).any(|(x, y)| (x - y).abs() > 1e-9),
                    "duplicate {a:?}"
                );
            }
        }
        // ik_nearest from a nearby reference gives back q. "Nearby": closer than 0.45 × the distance from q
        // to the next solution (by the triangle inequality q is then the nearest), at most 0.05 rad a joint.
        let gap = sols
            .iter()
            .map(|s| k.joint_distance(s, &q))
            .filter(|d| *d > 1e-9)
            .fold(f64::INFINITY, f64::min);
        let mut dir = [0.0; 6];
        for v in dir.iter_mut() {
            *v = rng.range(-0.05, 0.05);
        }
        let scale = (0.45 * gap / k.joint_distance(&dir, &[0.0; 6])).min(1.0);
        let mut q_ref = q;
        for (v, d) in q_ref.iter_mut().zip(dir.iter()) {
            *v += d * scale;
        }
        let qn = k.ik_nearest(&pose, &q_ref).unwrap();
        // From an arbitrary reference, ik_nearest is the brute-force minimum over ik_all.
        let far = random_q(&mut rng, k);
        let brute = sols
            .iter()
            .min_by(|a, b| {
                k.joint_distance(a, &far)
                    .total_cmp(&k.joint_distance(b, &far))
            })
            .unwrap();
        assert_eq!(&k.ik_nearest(&pose, &far).unwrap(), brute);
        let err = qn
            .iter()
            .zip(q.iter())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err <= 1e-9, "ik_nearest: {qn:?} vs {q:?}");
    }
    (max_dq, max_dp, total)
}

#[test]
fn ik_round_trip_tx200_case_tool() {
    let (dq, dp, total) = round_trip(&tx200_case(), 11, 500);
    eprintln!("TX200 case: max joint error {dq:.3e} rad, max TCP error {dp:.3e} m, {total} solutions / 500 poses");
}

#[test]
fn ik_round_trip_placed_robot_with_tilted_tool() {
    let wb = Isometry3::from_parts(
        Translation3::new(-0.5, 2.0, 0.3),
        UnitQuaternion::from_euler_angles(0.05, 0.1, -1.3),
    );
    let ft = Isometry3::from_parts(
        Translation3::new(0.02, 0.0, 0.28),
        UnitQuaternion::from_euler_angles(0.2, 0.0, 0.4),
    );
    let (dq, dp, _) = round_trip(&Kinematics::tx200(wb, ft), 12, 300);
    eprintln!("placed TX200: max joint error {dq:.3e} rad, max TCP error {dp:.3e} m");
}

#[test]
fn ik_round_trip_general_arm_with_offsets() {
    // Not a TX200: elbow offset a3, lateral offset d2 + d3, d1, other offsets — exercises the general IK.
    let mut p =
        KinematicsParams::tx200(Isometry3::identity(), Isometry3::translation(0.0, 0.0, 0.2));
    p.joints[0].d = 0.1;
    p.joints[1].d = 0.07;
    p.joints[2].d = -0.02;
    p.joints[3].a = -0.035;
    p.joints[3].theta_offset = 0.3;
    p.joints[5].theta_offset = 0.0;
    let k = Kinematics::new(p).unwrap();
    round_trip(&k, 13, 300);
}

#[test]
fn ik_all_lists_the_eight_branches_at_a_generic_pose() {
    // With wide joint ranges every one of the 8 branches is admissible: count them exactly.
    let mut p = KinematicsParams::tx200(Isometry3::identity(), Isometry3::identity());
    for l in p.limits.iter_mut() {
        *l = JointLimits::symmetric_deg(179.999);
    }
    let k = Kinematics::new(p).unwrap();
    // Folded enough that the back (over-the-head) branch reaches too: wrist centre 1.14 m in front of
    // joint 1, 1.62 m from the shoulder axis when reached backwards (< 1.75 m reach).
    let q = [0.4, 0.1, 1.6, 2.0, 0.7, -2.5];
    let sols = k.ik_all(&k.fk(&q)).unwrap();
    assert_eq!(sols.len(), 8, "{:?}", sols.as_slice());
    for s in &sols {
        assert_pose_eq(&k.fk(s), &k.fk(&q), "branch");
    }
    // The TX200 ranges of J4, J6 (±270°) add the ±2π variants inside the range: q4 = 114.6° also as
    // −245.4°, q6 = −143.2° also as +216.8°.
    let k = Kinematics::tx200(Isometry3::identity(), Isometry3::identity());
    let sols = k.ik_all(&k.fk(&q)).unwrap();
    let has = |t: [f64; 6]| {
        sols.iter()
            .any(|s| s.iter().zip(t.iter()).all(|(a, b)| (a - b).abs() < 1e-9))
    };
    assert!(has(q));
    assert!(has([q[0], q[1], q[2], q[3] - 2.0 * PI, q[4], q[5]]));
    assert!(has([
        q[0],
        q[1],
        q[2],
        q[3] - 2.0 * PI,
        q[4],
        q[5] + 2.0 * PI
    ]));
    assert!(has([q[0], q[1], q[2], q[3], q[4], q[5] + 2.0 * PI]));
    // Nearest to a reference with q4 ≈ −4.2 rad picks the −2π variant.
    let near = k
        .ik_nearest(&k.fk(&q), &[q[0], q[1], q[2], -4.2, q[4], q[5]])
        .unwrap();
    assert!((near[3] - (q[3] - 2.0 * PI)).abs() < 1e-9, "{near:?}");
}

#[test]
fn case_start_pose_is_the_milling_posture() {
    let k = tx200_case();
    let pose = case_start_pose();
    let h = 0.5f64.sqrt();
    let tip = Vector3::new(0.25 + 1.75 * h, 0.0, 0.448 + 0.15 * h - CASE_TOOL_LENGTH);
    assert!((pose.translation.vector - tip).norm() < 1e-12);
    assert!(
        (pose.rotation * Vector3::z() + Vector3::z()).norm() < 1e-12,
        "tool axis down"
    );
    let q = k.ik_nearest(&pose, &[0.0; 6]).unwrap();
    let err = q
        .iter()
        .zip(TX200_MILLING_POSTURE.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-9, "{q:?}");
    // Well conditioned: the Jacobian's condition number is moderate.
    let sv = k.jacobian(&q).svd(false, false).singular_values;
    let cond = sv.max() / sv.min();
    assert!(cond < 50.0, "condition number {cond}");
}

/// Orientation difference as a world-frame rotation vector: log(Ra · Rbᵀ).
fn rot_log(a: &Isometry3<f64>, b: &Isometry3<f64>) -> Vector3<f64> {
    (a.rotation * b.rotation.inverse()).scaled_axis()
}

#[test]
fn jacobian_matches_central_finite_differences() {
    let k = tx200_case();
    let mut rng = Lcg(21);
    let h = 1e-6;
    let mut worst = 0.0f64;
    for _ in 0..100 {
        let q = random_q(&mut rng, &k);
        let j = k.jacobian(&q);
        for c in 0..NUM_JOINTS {
            let (mut qp, mut qm) = (q, q);
            qp[c] += h;
            qm[c] -= h;
            let (tp, tm) = (k.fk(&qp), k.fk(&qm));
            let v = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
            let w = rot_log(&tp, &tm) / (2.0 * h);
            let col = j.column(c);
            let scale = col.norm().max(1.0);
            let err_v = (v - col.fixed_rows::<3>(0)).norm() / scale;
            let err_w = (w - col.fixed_rows::<3>(3)).norm() / scale;
            worst = worst.max(err_v).max(err_w);
            assert!(
                err_v < 1e-6 && err_w < 1e-6,
                "q = {q:?}, joint {}: {err_v:.3e} {err_w:.3e}",
                c + 1
            );
        }
    }
    eprintln!("jacobian vs FD: worst relative error {worst:.3e}");
}

#[test]
fn unreachable_pose_names_pose_and_distance() {
    let k = tx200_case();
    let pose = Isometry3::from_parts(
        Translation3::new(3.0, 0.5, 0.4),
        UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
    );
    let err = k.ik_all(&pose).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, RobotError::Unreachable { .. }), "{err:?}");
    assert!(
        msg.contains("3000.000") && msg.contains("500.000") && msg.contains("400.000"),
        "{msg}"
    );
    assert!(msg.contains("beyond the maximal reach"), "{msg}");
    // Distance out of reach: wrist centre at (3, 0.5, 0.4 + 0.25 + 0.194) m, shoulder axis at
    // (0.25·(cos φ, sin φ), 0.642): excess = |wc − shoulder| − 1.75 m, computed here independently.
    let wc = Vector3::new(3.0, 0.5, 0.4 + 0.25 + 0.194);
    let phi = 0.5f64.atan2(3.0);
    let shoulder = Vector3::new(0.25 * phi.cos(), 0.25 * phi.sin(), 0.642);
    let excess_mm = ((wc - shoulder).norm() - 1.75) * 1e3;
    assert!(
        msg.contains(&format!("{excess_mm:.3} mm beyond")),
        "{msg} (expected {excess_mm:.3})"
    );
    assert!(matches!(
        k.ik_nearest(&pose, &TX200_MILLING_POSTURE),
        Err(RobotError::Unreachable { .. })
    ));
    // Non-finite pose.
    let bad = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert!(matches!(
        k.ik_all(&bad),
        Err(RobotError::Unreachable { .. })
    ));
}

#[test]
fn out_of_limits_pose_names_joint_and_range() {
    // Wrist centre 0.25 m (front) and 0.40 m (back branch) from the joint-2 axis: reachable by the
    // geometry (≥ 0.15 m = a2 − d4) but only with |q3| > 145° (|q3| ≤ 145° needs ≥ 0.545 m).
    let k = Kinematics::tx200(Isometry3::identity(), Isometry3::identity());
    let wc = Vector3::new(0.10, 0.0, 0.642 + 0.20);
    let flange = Isometry3::from_parts(
        Translation3::from(wc - 0.194 * Vector3::z()),
        UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
    );
    let err = k.ik_all(&flange).unwrap_err();
    match &err {
        RobotError::OutOfLimits {
            joint,
            value_deg,
            min_deg,
            max_deg,
            pose,
        } => {
            assert_eq!(*joint, 3, "{err}");
            assert!(value_deg.abs() > 145.0);
            assert!((*min_deg + 140.0).abs() < 1e-9 && (*max_deg - 145.0).abs() < 1e-9);
            assert!(
                pose.contains("100.000") && pose.contains("648.000"),
                "{pose}"
            );
        }
        e => panic!("expected OutOfLimits, got {e:?}"),
    }
    // check_limits names the joint too.
    let e = k
        .check_limits(&[0.0, 0.0, 0.0, 0.0, deg(121.0), 0.0])
        .unwrap_err();
    assert!(matches!(e, RobotError::OutOfLimits { joint: 5, .. }), "{e}");
}

#[test]
fn wrist_singularity_is_reported_and_resolved_with_the_reference() {
    let k = tx200_case();
    let q = [0.2, 0.5, 1.2, 0.7, 0.0, -0.4];
    let pose = k.fk(&q);
    let err = k.ik_all(&pose).unwrap_err();
    assert!(matches!(err, RobotError::Singular { .. }), "{err:?}");
    assert!(err.to_string().contains("wrist singularity"), "{err}");
    // ik_nearest keeps q4 = q_ref[3] and puts the rest of the rotation into q6.
    let q_ref = [0.2, 0.5, 1.2, 0.3, 0.0, 0.0];
    let s = k.ik_nearest(&pose, &q_ref).unwrap();
    assert!((s[3] - 0.3).abs() < 1e-12, "{s:?}");
    assert!(
        (s[3] + s[5] - (q[3] + q[5])).abs() < 1e-9,
        "q4 + q6 preserved: {s:?}"
    );
    assert_pose_eq(&k.fk(&s), &pose, "singular solution");
}

#[test]
fn shoulder_singularity_is_reported_and_resolved_with_the_reference() {
    let k = Kinematics::tx200(Isometry3::identity(), Isometry3::identity());
    // Wrist centre on the joint-1 axis, 1.2 m above the shoulder, flange pointing sideways.
    let rot = UnitQuaternion::from_euler_angles(0.0, PI / 2.0, 0.0); // flange z = world +x
    let wc = Vector3::new(0.0, 0.0, 0.642 + 1.2);
    let pose = Isometry3::from_parts(Translation3::from(wc + 0.194 * (rot * Vector3::z())), rot);
    let err = k.ik_all(&pose).unwrap_err();
    assert!(
        matches!(err, RobotError::Singular { .. }) && err.to_string().contains("shoulder"),
        "{err}"
    );
    let s = k
        .ik_nearest(&pose, &[0.4, 0.0, 0.0, 0.0, 0.5, 0.0])
        .unwrap();
    assert!((s[0] - 0.4).abs() < 1e-12, "{s:?}");
    assert_pose_eq(&k.fk(&s), &pose, "shoulder-singular solution");
}

#[test]
fn invalid_parameters_are_rejected_with_their_name() {
    let base = KinematicsParams::default();
    let mut p = base.clone();
    p.joints[1].alpha = 0.0;
    let e = Kinematics::new(p).unwrap_err();
    assert!(e.to_string().contains("joints[2].alpha"), "{e}");
    let mut p = base.clone();
    p.max_speed[3] = -1.0;
    assert!(Kinematics::new(p)
        .unwrap_err()
        .to_string()
        .contains("max_speed[4]"));
    let mut p = base.clone();
    p.limits[2] = JointLimits {
        min: 1.0,
        max: -1.0,
    };
    assert!(Kinematics::new(p)
        .unwrap_err()
        .to_string()
        .contains("limits[3]"));
    let mut p = base.clone();
    p.joints[4].d = 0.05;
    assert!(Kinematics::new(p)
        .unwrap_err()
        .to_string()
        .contains("joints[5].d"));
    let mut p = base;
    p.flange_from_tcp = Isometry3::translation(0.0, f64::INFINITY, 0.0);
    assert!(Kinematics::new(p)
        .unwrap_err()
        .to_string()
        .contains("flange_from_tcp"));
    assert!(Kinematics::new(KinematicsParams::default()).is_ok());
    let _: MdhJoint = KinematicsParams::default().joints[0];
}

#[test]
fn format_pose_gives_mm_and_degrees() {
    let pose = Isometry3::from_parts(
        Translation3::new(1.4874, -0.002, 0.3041),
        UnitQuaternion::from_euler_angles(deg(10.0), deg(-20.0), deg(30.0)),
    );
    let s = format_pose(&pose);
    assert_eq!(
        s,
        "(x, y, z) = (1487.400, -2.000, 304.100) mm, rpy = (10.000, -20.000, 30.000)°"
    );
}
