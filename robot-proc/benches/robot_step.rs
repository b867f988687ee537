//! Cost of one flexible-robot step (IK of the setpoint + generalized-α Newton on the 30 free DOF) at the case
//! pose, feeding along world x at the paper's nominal feed (37.5 mm/s) under a constant milling-like wrench;
//! and of the same step behind the controller's static gravity compensation at every setpoint (the default
//! `robot.gravity_compensation`: one static solve of the rest pose per step more), its fixed point started
//! from the extrapolated correction (default) or from the last one, compared in one run.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Vector3, Vector6};
use robot_proc::flexible::dynamics::{forward_kinematics, set_state, tcp_pose};
use robot_proc::flexible::{FlexibleData, FlexibleModel, FlexibleRobot, FreeVector};
use robot_proc::gravity::GravityCompensated;
use robot_proc::{RobotSimulator, TcpCommand, Wrench};

fn bench_step(c: &mut Criterion) {
    let model = FlexibleModel::tx200_default().expect("bundled model");
    let q = Vector6::from([0.0f64, 45.0, 90.0, 0.0, 45.0, 0.0].map(f64::to_radians));
    let mut d = FlexibleData::new(&model);
    let z = FreeVector::zeros();
    set_state(
        &model,
        &mut d,
        &q,
        &Vector6::zeros(),
        &Vector6::zeros(),
        &z,
        &z,
        &z,
    );
    forward_kinematics(&model, &mut d);
    let p0 = tcp_pose(&model, &d);
    let dt = 1e-4;
    let feed = 0.0375;
    let cmd = |k: u64| {
        let mut pose = p0;
        pose.translation.vector.x += feed * dt * k as f64;
        TcpCommand {
            pose,
            linear_velocity: Vector3::new(feed, 0.0, 0.0),
            angular_velocity: Vector3::zeros(),
            linear_acceleration: Vector3::zeros(),
            angular_acceleration: Vector3::zeros(),
        }
    };
    let wrench = Wrench {
        force: Vector3::new(-60.0, 140.0, -30.0),
        moment: Vector3::zeros(),
    };
    let mut robot = FlexibleRobot::tx200_default().expect("robot");
    robot.start(&cmd(0), dt).expect("start");
    let mut k = 0u64;
    let mut iterations = 0u64;
    let mut steps = 0u64;
    c.bench_function("flexible_step_case_pose", |b| {
        b.iter(|| {
            k += 1;
            if k > 100_000 {
                // Stay near the case pose: restart every 10 s of simulated time (10 mm of feed).
                k = 1;
                robot.start(&cmd(0), dt).expect("restart");
            }
            let s = robot.step(&cmd(k), &wrench).expect("step");
            iterations += u64::from(robot.stats().newton_iterations);
            steps += 1;
            s
        })
    });
    println!(
        "mean Newton iterations per step: {:.3}",
        iterations as f64 / steps.max(1) as f64
    );
    for (name, extrapolate) in [
        ("gravity_every_setpoint_step_case_pose", true),
        (
            "gravity_every_setpoint_step_case_pose_no_extrapolation",
            false,
        ),
    ] {
        let mut robot = GravityCompensated::new(
            Box::new(FlexibleRobot::tx200_default().expect("robot")),
            job::GravityCompensation::EverySetpoint,
        )
        .with_extrapolation(extrapolate);
        robot.start(&cmd(0), dt).expect("start");
        let mut k = 0u64;
        c.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                if k > 100_000 {
                    k = 1;
                    robot.start(&cmd(0), dt).expect("restart");
                }
                robot.step(&cmd(k), &wrench).expect("step")
            })
        });
    }
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
