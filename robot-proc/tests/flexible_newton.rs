//! Pins the flexible model's Newton non-convergence path (generalized-α, issue 3): with an iteration cap too low
//! for a step change of the TCP wrench, the step fails with an `Integration` error naming that step (library) and
//! the standalone loop reports `NodeError::Model` for the same step; the same step change converges under the
//! default parameters (in more than one iteration), and the unloaded steps before it converge in one.

use ipc_types::{Header, MillingForce, Role, Setpoint};
use nalgebra::{Isometry3, Vector3, Vector6};
use robot_proc::flexible::dynamics::{forward_kinematics, set_state, tcp_pose};
use robot_proc::flexible::integrator::IntegratorParams;
use robot_proc::flexible::{FlexibleData, FlexibleModel, FlexibleRobot, FreeVector};
use robot_proc::node::{run_standalone, NodeError};
use robot_proc::{RobotError, RobotSimulator, TcpCommand, Wrench};

const CASE_Q_DEG: [f64; 6] = [0.0, 45.0, 90.0, 0.0, 45.0, 0.0];
const DT: f64 = 1e-4;
/// Step at which the TCP force jumps (the force of step n − 1 drives step n − 1 → n).
const JUMP_STEP: u64 = 3;
/// The force step along world y (N): from 0 to 2 kN within one 0.1 ms step.
const JUMP_N: f64 = 2000.0;

fn rigid_pose(model: &FlexibleModel) -> Isometry3<f64> {
    let q = Vector6::from(CASE_Q_DEG.map(f64::to_radians));
    let mut d = FlexibleData::new(model);
    let z = FreeVector::zeros();
    set_state(
        model,
        &mut d,
        &q,
        &Vector6::zeros(),
        &Vector6::zeros(),
        &z,
        &z,
        &z,
    );
    forward_kinematics(model, &mut d);
    tcp_pose(model, &d)
}

fn hold(pose: Isometry3<f64>) -> TcpCommand {
    TcpCommand {
        pose,
        linear_velocity: Vector3::zeros(),
        angular_velocity: Vector3::zeros(),
        linear_acceleration: Vector3::zeros(),
        angular_acceleration: Vector3::zeros(),
    }
}

/// One Newton iteration allowed, position tolerance 1 nm: enough for a held pose at equilibrium, too little for
/// the first correction after a 2 kN force step (β'·M⁻¹·ΔF ≫ 1 nm).
fn starved() -> IntegratorParams {
    IntegratorParams {
        max_newton_iterations: 1,
        newton_tolerance: 1e-9,
        ..IntegratorParams::default()
    }
}

/// TCP force (N) driving step `n` (from t_{n−1} to t_n).
fn force_into(n: u64) -> Vector3<f64> {
    if n >= JUMP_STEP {
        Vector3::new(0.0, JUMP_N, 0.0)
    } else {
        Vector3::zeros()
    }
}

/// Drive `robot` through start + steps 1..=JUMP_STEP; the result of each step.
fn drive(robot: &mut FlexibleRobot, p0: &Isometry3<f64>) -> Vec<Result<u32, RobotError>> {
    robot.start(&hold(*p0), DT).unwrap();
    (1..=JUMP_STEP)
        .map(|n| {
            let w = Wrench {
                force: force_into(n),
                moment: Vector3::zeros(),
            };
            robot
                .step(&hold(*p0), &w)
                .map(|_| robot.stats().newton_iterations)
        })
        .collect()
}

#[test]
fn newton_non_convergence_names_the_step() {
    let model = FlexibleModel::tx200_default().unwrap();
    let p0 = rigid_pose(&model);

    // Control: the default parameters take the jump.
    let mut ok = FlexibleRobot::new(model.clone(), IntegratorParams::default()).unwrap();
    let res = drive(&mut ok, &p0);
    let its: Vec<u32> = res.into_iter().map(Result::unwrap).collect();
    println!("Newton iterations per step (default parameters): {its:?}");
    assert!(
        its[JUMP_STEP as usize - 1] > 1,
        "the force step should need more than one iteration: {its:?}"
    );

    // Starved: unloaded steps converge in one iteration, the force step fails and says which step.
    let mut robot = FlexibleRobot::new(model.clone(), starved()).unwrap();
    let res = drive(&mut robot, &p0);
    for (n, r) in res.iter().enumerate().take(JUMP_STEP as usize - 1) {
        assert!(matches!(r, Ok(1)), "held step {}: {r:?}", n + 1);
    }
    let err = res.last().unwrap().as_ref().unwrap_err();
    match err {
        RobotError::Integration { step, reason } => {
            assert_eq!(*step, JUMP_STEP, "{err}");
            assert!(reason.contains("did not converge in 1 iterations"), "{err}");
        }
        e => panic!("expected Integration, got {e:?}"),
    }
    let text = err.to_string();
    println!("{text}");
    assert!(text.contains(&format!("step {JUMP_STEP}")), "{text}");
    // The robot did not advance past the failed step.
    assert_eq!(robot.step_count(), JUMP_STEP - 1);
}

#[test]
fn standalone_loop_reports_the_failed_step() {
    let model = FlexibleModel::tx200_default().unwrap();
    let p0 = rigid_pose(&model);
    let setpoints: Vec<Setpoint> = (0..=JUMP_STEP + 2)
        .map(|n| {
            let q = p0.rotation.coords;
            Setpoint {
                header: Header::new(Role::Optimiser, 0, n, n as f64 * DT),
                position: p0.translation.vector.into(),
                orientation: [q.x, q.y, q.z, q.w],
                ..Setpoint::default()
            }
        })
        .collect();
    // Row n holds the force of step n, which drives step n → n + 1.
    let forces: Vec<MillingForce> = (0..=JUMP_STEP + 2)
        .map(|n| MillingForce {
            header: Header::new(Role::Cutter, 0, n, n as f64 * DT),
            force: force_into(n + 1).into(),
            ..MillingForce::default()
        })
        .collect();
    let mut robot = FlexibleRobot::new(model, starved()).unwrap();
    let err = run_standalone(&mut robot, &setpoints, &forces, DT).unwrap_err();
    match &err {
        NodeError::Model {
            step,
            source: RobotError::Integration { step: inner, .. },
        } => {
            assert_eq!(*step, JUMP_STEP, "{err}");
            assert_eq!(*inner, JUMP_STEP, "{err}");
        }
        e => panic!("expected NodeError::Model with an Integration source, got {e:?}"),
    }
    let text = err.to_string();
    println!("{text}");
    assert!(
        text.starts_with(&format!("robot model failed at step {JUMP_STEP}:")),
        "{text}"
    );
    assert!(text.contains("Newton did not converge"), "{text}");
}
