//! The cheaper starts of the per-step solves (issue 16, step cost) give the same results: (a) the static
//! solver's secant start converges to the full-Newton static equilibrium (`static_equilibrium`, fresh tangent
//! every iteration, an independent solve) within 1e-13 along the paper case's pass, in about one residual
//! evaluation per solve where the start from the last solution needs two; (b) the gravity correction started
//! from its linear extrapolation moves the TCP by round-off only (≤ 1e-12 m, ≤ 1e-12 rad) against the plain
//! warm-started fixed point over the whole pass under a milling-like wrench.

use std::path::PathBuf;

use job::{GravityCompensation, Job, JobSource};
use nalgebra::Vector3;
use robot_proc::flexible::statics::{static_equilibrium, ActuatedMotion, RestSolver};
use robot_proc::flexible::{FlexibleData, FlexibleRobot, FreeVector};
use robot_proc::gravity::GravityCompensated;
use robot_proc::setup::flexible_model_from_job_with;
use robot_proc::{RobotSimulator, TcpCommand, Wrench};

fn paper_case() -> (Job, JobSource) {
    let file =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../optimiser-proc/jobs/paper-case.toml");
    let src = JobSource {
        file: file.display().to_string(),
        text: std::fs::read_to_string(&file).unwrap(),
    };
    (Job::parse(&src).unwrap(), src)
}

fn commands(job: &Job, src: &JobSource) -> Vec<TcpCommand> {
    let traj = job.trajectory(src).unwrap();
    trajectory::setpoints(&traj.path, &traj.profile, job.dt())
        .unwrap()
        .map(|sp| TcpCommand {
            pose: sp.pose,
            linear_velocity: sp.linear_velocity,
            angular_velocity: sp.angular_velocity,
            linear_acceleration: sp.linear_acceleration,
            angular_acceleration: sp.angular_acceleration,
        })
        .collect()
}

#[test]
fn the_secant_start_converges_to_the_full_newton_equilibrium() {
    let (job, src) = paper_case();
    let model = flexible_model_from_job_with(&job, None).unwrap();
    let p = model.integrator;
    let ik = robot_proc::flexible::robot::RigidIk::new(&model);
    let mut data = FlexibleData::new(&model);
    // the joint angles of every 10th setpoint of the first 0.5 s (ramp and cruise), as the gravity
    // compensation meets them at every setpoint, and of every setpoint of a stretch of the cruise
    let cmds = commands(&job, &src);
    let mut q = model.home;
    let mut qs = Vec::new();
    for (i, c) in cmds.iter().enumerate().take(12_000) {
        q = ik.solve(&model, &mut data, &c.pose, &q).unwrap();
        if (i < 5000 && i % 10 == 0) || i >= 10_000 {
            qs.push(q);
        }
    }
    let mut secant = RestSolver::new(&model);
    let mut plain = RestSolver::new(&model).with_secant(false);
    let (mut worst, mut worst_plain) = (0.0f64, 0.0f64);
    for (k, q) in qs.iter().enumerate() {
        let x = secant
            .solve(&model, q, p.static_tolerance, p.static_max_iterations)
            .unwrap();
        // the start from the last solution alone: what the solver did before the secant
        let x_plain = plain
            .solve(&model, q, p.static_tolerance, p.static_max_iterations)
            .unwrap();
        if k % 50 == 0 || k + 1 == qs.len() {
            let oracle = static_equilibrium(
                &model,
                &mut data,
                &ActuatedMotion::at_rest(*q),
                &Wrench::default(),
                &FreeVector::zeros(),
                p.static_tolerance,
                p.static_max_iterations,
            )
            .unwrap();
            worst = worst.max((x - oracle).amax());
            worst_plain = worst_plain.max((x_plain - oracle).amax());
        }
    }
    let n = qs.len() as f64;
    let per_solve = secant.residual_evaluations() as f64 / n;
    let per_solve_plain = plain.residual_evaluations() as f64 / n;
    println!(
        "{} solves: secant start {per_solve:.2} residuals/solve (tangents included), |x − x_newton| ≤ {worst:e}; \
         last-solution start {per_solve_plain:.2} (tangents included), ≤ {worst_plain:e}",
        qs.len()
    );
    assert!(worst <= 1e-13, "secant start: {worst} from the equilibrium");
    assert!(worst_plain <= 1e-13, "plain start: {worst_plain}");
    assert!(
        per_solve < 0.75 * per_solve_plain,
        "the secant start costs {per_solve} residuals a solve, the last solution {per_solve_plain}"
    );
}

/// TCP poses over the paper case's pass under a milling-like wrench (tooth frequency 375 Hz), the gravity
/// correction's fixed point started from the extrapolated correction or from the last one.
fn pass(job: &Job, cmds: &[TcpCommand], extrapolate: bool) -> Vec<nalgebra::Isometry3<f64>> {
    let model = flexible_model_from_job_with(job, None).unwrap();
    let params = model.integrator;
    let mut robot = GravityCompensated::new(
        Box::new(FlexibleRobot::new(model, params).unwrap()),
        GravityCompensation::EverySetpoint,
    )
    .with_extrapolation(extrapolate);
    let mut out = vec![robot.start(&cmds[0], job.dt()).unwrap().pose];
    for (n, c) in cmds.iter().enumerate().skip(1) {
        let t = (n - 1) as f64 * job.dt();
        let a = 1.0 + 0.5 * (std::f64::consts::TAU * 375.0 * t).sin();
        let w = Wrench {
            force: Vector3::new(-60.0, 140.0, -30.0) * a,
            moment: Vector3::zeros(),
        };
        out.push(robot.step(c, &w).unwrap().pose);
    }
    out
}

#[test]
fn the_extrapolated_gravity_correction_moves_the_tcp_by_round_off_only() {
    let (job, src) = paper_case();
    let cmds = commands(&job, &src);
    let a = pass(&job, &cmds, true);
    let b = pass(&job, &cmds, false);
    let (mut dp, mut dr) = (0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(&b) {
        dp = dp.max((x.translation.vector - y.translation.vector).amax());
        dr = dr.max((x.rotation.inverse() * y.rotation).angle());
    }
    println!(
        "{} steps: extrapolated vs plain correction: TCP ≤ {dp:e} m, ≤ {dr:e} rad",
        a.len()
    );
    assert!(dp <= 1e-12, "TCP positions differ by {dp} m");
    assert!(dr <= 1e-12, "TCP orientations differ by {dr} rad");
}
