//! Pins the rigid robot model: exact tracking of a commanded straight line (TCP = command, TCP velocity =
//! commanded twist, joint rates = finite differences of the joint path), the wrench having no effect, the
//! first configuration nearest the reference, and the joint-speed / before-start / unreachable errors.

use nalgebra::{Isometry3, Translation3, Vector3};
use robot_proc::kinematics::TX200_MILLING_POSTURE;
use robot_proc::sample_models::{case_start_pose, tx200_case};
use robot_proc::{RigidRobot, RobotError, RobotSimulator, TcpCommand, TcpSample, Wrench};

/// Straight line from the case start pose along direction `dir` (unit) at `speed` m/s, constant orientation.
fn line_command(t: f64, dir: Vector3<f64>, speed: f64) -> TcpCommand {
    let start = case_start_pose();
    TcpCommand {
        pose: Isometry3::from_parts(
            Translation3::from(start.translation.vector + dir * speed * t),
            start.rotation,
        ),
        linear_velocity: dir * speed,
        angular_velocity: Vector3::zeros(),
        linear_acceleration: Vector3::zeros(),
        angular_acceleration: Vector3::zeros(),
    }
}

fn run_line(
    robot: &mut RigidRobot,
    n: usize,
    dt: f64,
    wrench: &Wrench,
) -> (Vec<TcpSample>, Vec<[f64; 6]>) {
    let dir = Vector3::new(0.3, 1.0, -0.1).normalize();
    let speed = 0.1; // m/s: 0.2 m in 2 s
    let mut samples = vec![robot.start(&line_command(0.0, dir, speed), dt).unwrap()];
    let mut qs = vec![*robot.joint_positions()];
    for n in 1..=n {
        let cmd = line_command(n as f64 * dt, dir, speed);
        let s = robot.step(&cmd, wrench).unwrap();
        let dp = (s.pose.translation.vector - cmd.pose.translation.vector).norm();
        let dr = s.pose.rotation.angle_to(&cmd.pose.rotation);
        assert!(
            dp <= 1e-9 && dr <= 1e-9,
            "step {n}: TCP off the command by {dp:.3e} m, {dr:.3e} rad"
        );
        let dv = (s.linear_velocity - cmd.linear_velocity).norm();
        let dw = (s.angular_velocity - cmd.angular_velocity).norm();
        assert!(
            dv <= 1e-9 && dw <= 1e-9,
            "step {n}: velocity off by {dv:.3e} m/s, {dw:.3e} rad/s"
        );
        samples.push(s);
        qs.push(*robot.joint_positions());
    }
    (samples, qs)
}

#[test]
fn rigid_robot_tracks_a_straight_line_exactly() {
    let dt = 1e-3;
    let mut robot = RigidRobot::new(tx200_case());
    let (_, qs) = run_line(&mut robot, 2000, dt, &Wrench::default());
    assert_eq!(robot.step_index(), 2000);
    // The start is the solution nearest the milling posture — the posture itself.
    let e0 = qs[0]
        .iter()
        .zip(TX200_MILLING_POSTURE.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(e0 < 1e-9, "{:?}", qs[0]);
    // Continuous joint path (no branch jump) and joint rates J⁻¹·twist equal to the central difference of
    // the joint path (an independent route to q̇).
    let mut robot2 = RigidRobot::new(tx200_case());
    let dir = Vector3::new(0.3, 1.0, -0.1).normalize();
    robot2.start(&line_command(0.0, dir, 0.1), dt).unwrap();
    let mut worst = 0.0f64;
    for n in 1..2000 {
        robot2
            .step(&line_command(n as f64 * dt, dir, 0.1), &Wrench::default())
            .unwrap();
        let qd = robot2.joint_velocities();
        for i in 0..6 {
            let jump = (qs[n][i] - qs[n - 1][i]).abs();
            assert!(
                jump < 1e-3,
                "joint {} jumps by {jump} rad at step {n}",
                i + 1
            );
            let fd = (qs[n + 1][i] - qs[n - 1][i]) / (2.0 * dt);
            worst = worst.max((qd[i] - fd).abs());
        }
    }
    assert!(
        worst < 1e-6,
        "joint rate vs central difference: {worst:.3e} rad/s"
    );
}

#[test]
fn the_wrench_does_not_move_a_rigid_robot() {
    let wrench = Wrench {
        force: Vector3::new(150.0, -80.0, 40.0),
        moment: Vector3::new(2.0, 1.0, -3.0),
    };
    let (a, _) = run_line(
        &mut RigidRobot::new(tx200_case()),
        200,
        1e-4,
        &Wrench::default(),
    );
    let (b, _) = run_line(&mut RigidRobot::new(tx200_case()), 200, 1e-4, &wrench);
    assert_eq!(a, b);
}

#[test]
fn a_jump_beyond_the_joint_speed_is_an_error_naming_step_and_joint() {
    let dt = 1e-4;
    let mut robot = RigidRobot::new(tx200_case());
    let dir = Vector3::x();
    robot.start(&line_command(0.0, dir, 0.0), dt).unwrap();
    robot
        .step(&line_command(0.0, dir, 0.0), &Wrench::default())
        .unwrap();
    // 10 mm in 0.1 ms = 100 m/s: far above what 160°/s on joints 2-3 allows.
    let mut cmd = line_command(0.0, dir, 0.0);
    cmd.pose.translation.vector.x -= 0.01;
    let err = robot.step(&cmd, &Wrench::default()).unwrap_err();
    match &err {
        RobotError::JointSpeed {
            step,
            joint,
            speed_deg_s,
            max_deg_s,
            ..
        } => {
            assert_eq!(*step, 2);
            assert!((2..=3).contains(joint), "{err}");
            assert!(speed_deg_s > max_deg_s, "{err}");
            assert!((max_deg_s - 160.0).abs() < 1e-9);
        }
        e => panic!("expected JointSpeed, got {e:?}"),
    }
    assert!(err.to_string().contains("step 2"), "{err}");
}

#[test]
fn start_errors_and_reference_choice() {
    let mut robot = RigidRobot::new(tx200_case());
    // Step before start.
    let cmd = line_command(0.0, Vector3::x(), 0.0);
    assert!(matches!(
        robot.step(&cmd, &Wrench::default()),
        Err(RobotError::Integration { .. })
    ));
    // Bad dt.
    assert!(matches!(
        robot.start(&cmd, 0.0),
        Err(RobotError::InvalidParameter { .. })
    ));
    // Unreachable start.
    let mut far = cmd;
    far.pose.translation.vector.x = 4.0;
    assert!(matches!(
        robot.start(&far, 1e-4),
        Err(RobotError::Unreachable { .. })
    ));
    // A reference with the wrist flipped starts in the flipped branch (q4 ± π, −q5, q6 ± π).
    let q_flip = [
        0.0,
        45f64.to_radians(),
        90f64.to_radians(),
        3.0,
        -45f64.to_radians(),
        3.0,
    ];
    let mut robot = RigidRobot::with_reference(tx200_case(), q_flip).unwrap();
    robot.start(&cmd, 1e-4).unwrap();
    let q = robot.joint_positions();
    assert!(
        (q[3] - std::f64::consts::PI).abs() < 1e-9 && (q[4] + 45f64.to_radians()).abs() < 1e-9,
        "{q:?}"
    );
    assert!((q[5] - std::f64::consts::PI).abs() < 1e-9, "{q:?}");
    // A reference outside the ranges is rejected.
    assert!(RigidRobot::with_reference(tx200_case(), [0.0, 0.0, 3.0, 0.0, 0.0, 0.0]).is_err());
}
