//! The controller's static gravity compensation (`robot.gravity_compensation`, `robot_proc::gravity`):
//! (a) at rest the compensated robot puts the TCP on the first setpoint in both modes (the bare one sags by more
//! than a millimetre); (b) with no cutting force along the paper case's pass, the default (every setpoint)
//! leaves only the inertial response — within 1 µm of the same run with gravity switched off in the model file
//! over the whole pass, and ≤ 2 µm at constant speed once the ramp's ring-down has decayed (0.75 s; the weightless
//! run rings the same) — while a calibration at the first
//! setpoint drifts by the sag's change along the path (≈ 0.2 mm); (c) the sag range the robot reports.

use std::path::PathBuf;

use job::{GravityCompensation, Job, JobSource, RobotModel};
use nalgebra::Vector3;
use robot_proc::gravity::{gravity_sag_along, GravityCompensated};
use robot_proc::sample_models::case_start_pose;
use robot_proc::setup::model_from_job_with;
use robot_proc::{FlexibleRobot, RobotSimulator, TcpCommand, Wrench};

fn at_rest() -> TcpCommand {
    TcpCommand {
        pose: case_start_pose(),
        linear_velocity: Vector3::zeros(),
        angular_velocity: Vector3::zeros(),
        linear_acceleration: Vector3::zeros(),
        angular_acceleration: Vector3::zeros(),
    }
}

#[test]
fn compensated_start_puts_the_tcp_on_the_setpoint() {
    let cmd = at_rest();
    let mut raw = FlexibleRobot::tx200_default().unwrap();
    let sag = (raw.start(&cmd, 1e-4).unwrap().pose.translation.vector
        - cmd.pose.translation.vector)
        .norm();
    assert!(sag > 1e-3, "uncompensated sag {sag} m");
    for mode in [
        GravityCompensation::EverySetpoint,
        GravityCompensation::FirstSetpoint,
    ] {
        let mut cal =
            GravityCompensated::new(Box::new(FlexibleRobot::tx200_default().unwrap()), mode);
        let s = cal.start(&cmd, 1e-4).unwrap();
        let e = (s.pose.translation.vector - cmd.pose.translation.vector).norm();
        assert!(e < 1e-9, "{mode}: TCP off the setpoint by {e} m");
        let r = (s.pose.rotation.inverse() * cmd.pose.rotation).angle();
        assert!(r < 1e-9, "{mode}: orientation off by {r} rad");
        assert!(
            (cal.offset().norm() - sag).abs() < 0.1 * sag,
            "the correction is about the sag"
        );
    }
}

fn paper_case(gravity: &str) -> (Job, JobSource) {
    let file =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../optimiser-proc/jobs/paper-case.toml");
    let text = std::fs::read_to_string(&file).unwrap().replace(
        "[robot]\n",
        &format!("[robot]\ngravity_compensation = \"{gravity}\"\n"),
    );
    let src = JobSource {
        file: file.display().to_string(),
        text,
    };
    (Job::parse(&src).unwrap(), src)
}

/// The bundled model file with gravity switched off, in a scratch folder.
fn weightless_model_file() -> PathBuf {
    let bundled = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/tx200.toml");
    let text = std::fs::read_to_string(bundled).unwrap();
    assert!(text.contains("gravity_m_s2 = [0.0, 0.0, -9.81]"));
    // One file per call: the tests of this binary run in parallel threads, and a file rewritten by one while
    // another reads it reads empty.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("robot-gravity-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join(format!("tx200-weightless-{k}.toml"));
    std::fs::write(
        &f,
        text.replace(
            "gravity_m_s2 = [0.0, 0.0, -9.81]",
            "gravity_m_s2 = [0.0, 0.0, 0.0]",
        ),
    )
    .unwrap();
    f
}

/// TCP position error ‖actual − command‖ (m) at every step of the job's nominal trajectory with no wrench,
/// and whether the step is at constant speed (between the ramps).
fn no_load_errors(
    job: &Job,
    src: &JobSource,
    model_file: Option<&std::path::Path>,
) -> Vec<(f64, bool)> {
    let traj = job.trajectory(src).unwrap();
    let sps: Vec<_> = trajectory::setpoints(&traj.path, &traj.profile, job.dt())
        .unwrap()
        .collect();
    let mut robot = model_from_job_with(job, RobotModel::Flexible, model_file).unwrap();
    let v_f = job.feed_rate();
    let mut out = Vec::with_capacity(sps.len());
    for (i, sp) in sps.iter().enumerate() {
        let cmd = TcpCommand {
            pose: sp.pose,
            linear_velocity: sp.linear_velocity,
            angular_velocity: sp.angular_velocity,
            linear_acceleration: sp.linear_acceleration,
            angular_acceleration: sp.angular_acceleration,
        };
        let s = if i == 0 {
            robot.start(&cmd, job.dt())
        } else {
            robot.step(&cmd, &Wrench::default())
        }
        .unwrap();
        let e = (s.pose.translation.vector - sp.pose.translation.vector).norm();
        let cruising = (sp.s_dot - v_f).abs() < 1e-9 && sp.s_ddot.abs() < 1e-9;
        out.push((e, cruising));
    }
    out
}

#[test]
fn with_no_load_the_default_leaves_only_the_inertial_response() {
    let (job, src) = paper_case("every_setpoint");
    assert_eq!(
        Job::parse(&JobSource {
            text: src
                .text
                .replace("gravity_compensation = \"every_setpoint\"\n", ""),
            ..src.clone()
        })
        .unwrap()
        .gravity_compensation(),
        GravityCompensation::EverySetpoint,
        "the default"
    );
    let weightless = weightless_model_file();
    let with_g = no_load_errors(&job, &src, None);
    let without_g = no_load_errors(&job, &src, Some(&weightless));
    assert_eq!(with_g.len(), without_g.len());
    let mut worst = 0.0f64;
    let mut ramps_max = 0.0f64;
    for ((a, cruising), (b, _)) in with_g.iter().zip(&without_g) {
        worst = worst.max((a - b).abs());
        if !*cruising {
            ramps_max = ramps_max.max(*b);
        }
    }
    // at constant speed: the ring-down of the acceleration ramp (modes of 11.8–33 Hz damped 1.2–3 %) decays
    // along the cruise, then the TCP is on its setpoints within 2 µm
    let first_cruise = with_g.iter().position(|e| e.1).unwrap();
    let cruise_max = |settle_s: f64| {
        let from = first_cruise + (settle_s / job.dt()) as usize;
        with_g[from..]
            .iter()
            .filter(|e| e.1)
            .map(|e| e.0)
            .fold(0.0, f64::max)
    };
    println!(
        "no load: |e_g − e_0| ≤ {:.3} µm over the pass; at constant speed e ≤ {:.3} µm (from 0.75 s after the \
         ramp {:.3} µm); ramps (gravity off) up to {:.1} µm",
        worst * 1e6,
        cruise_max(0.0) * 1e6,
        cruise_max(0.75) * 1e6,
        ramps_max * 1e6
    );
    assert!(
        worst <= 1e-6,
        "differs from the weightless run by {worst} m"
    );
    assert!(
        cruise_max(0.75) <= 2e-6,
        "at constant speed the TCP is {} m off",
        cruise_max(0.75)
    );
    assert!(
        ramps_max > 5e-6,
        "the ramps' inertial response ({ramps_max} m) stays"
    );
    // a calibration at the first setpoint leaves the sag's change along the path
    let (job1, src1) = paper_case("first_setpoint");
    let drift = no_load_errors(&job1, &src1, None)
        .iter()
        .map(|e| e.0)
        .fold(0.0, f64::max);
    println!(
        "first_setpoint: largest no-load error {:.1} µm",
        drift * 1e6
    );
    assert!(drift > 100e-6, "first-setpoint drift {drift} m");
}

#[test]
fn the_sag_along_the_path_is_reported() {
    let (job, src) = paper_case("every_setpoint");
    let traj = job.trajectory(&src).unwrap();
    let poses: Vec<_> = trajectory::setpoints(&traj.path, &traj.profile, job.dt())
        .unwrap()
        .step_by(500)
        .map(|s| s.pose)
        .collect();
    let mut robot = model_from_job_with(&job, RobotModel::Flexible, None).unwrap();
    let r = gravity_sag_along(robot.as_mut(), poses.iter().copied())
        .unwrap()
        .unwrap();
    println!(
        "sag {:.1} … {:.1} µm, drift {:.1} µm",
        r.min * 1e6,
        r.max * 1e6,
        r.drift * 1e6
    );
    // the model file states a sag of about 1.6 mm at the case pose; it changes by ≈ 0.2 mm over the pass
    assert!(r.min > 1.0e-3 && r.max < 2.5e-3, "{r:?}");
    assert!(r.drift > 0.1e-3 && r.drift < 0.4e-3, "{r:?}");
    // the weightless model has no sag; the rigid one has no static model
    let weightless = weightless_model_file();
    let mut robot = model_from_job_with(&job, RobotModel::Flexible, Some(&weightless)).unwrap();
    let r0 = gravity_sag_along(robot.as_mut(), poses.iter().copied())
        .unwrap()
        .unwrap();
    assert!(r0.max < 1e-12, "{r0:?}");
    let mut rigid = model_from_job_with(&job, RobotModel::Rigid, None).unwrap();
    assert!(gravity_sag_along(rigid.as_mut(), poses).is_none());
}
