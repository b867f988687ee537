//! Setpoints of a job: the commanded TCP motion sampled at dt from the trajectory formalism of paper §2.2
//! (`trajectory` crate: Hermite path through SE(3) nodes, jerk-limited LSPB speed profile in s, Eq. 5), with the
//! nominal (CAM) position at each step's commanded abscissa — the reference of the error e = nominal − actual.
//! The path is the job's straight pass or its G-code program (`[path] program`, ISO 6983 subset) placed in the
//! world by the job's program frame.

use ipc_types::job::{Job, JobError, JobSource};
use ipc_types::{Header, Role, Setpoint};
use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use trajectory::{PathParameters, ProfileLimits, SetpointSample, Trajectory, TrajectoryError};

/// Commanded setpoints and the nominal positions they were derived from.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Setpoints, one per step (step index n, time n·dt).
    pub setpoints: Vec<Setpoint>,
    /// Nominal TCP position at each step's commanded abscissa (m, world) — the error reference.
    pub nominal: Vec<Vector3<f64>>,
    /// Time step (s).
    pub dt: f64,
}

/// Tool orientation with +z along `axis` and +x along the feed direction projected normal to it.
pub fn tool_orientation(axis: &Vector3<f64>, feed_dir: &Vector3<f64>) -> UnitQuaternion<f64> {
    let z = axis.normalize();
    let mut x = feed_dir - z * z.dot(feed_dir);
    if x.norm() < 1e-9 {
        // Feed along the tool axis: any normal direction will do; pick one deterministically.
        x = if z.x.abs() < 0.9 {
            Vector3::x() - z * z.x
        } else {
            Vector3::y() - z * z.y
        };
    }
    let x = x.normalize();
    let y = z.cross(&x);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(
        &[x, y, z],
    )))
}

/// Placement of the job's program frame in the world: `path.program_origin_mm`, `path.program_rpy_deg`
/// (R = Rz(yaw)·Ry(pitch)·Rx(roll), the convention of `robot.base_rpy_deg`); identity by default.
pub fn world_from_program(job: &Job) -> Isometry3<f64> {
    let o = job.path.program_origin();
    let [r, p, y] = job
        .path
        .program_rpy_deg
        .unwrap_or([0.0; 3])
        .map(f64::to_radians);
    Isometry3::from_parts(
        Translation3::new(o[0], o[1], o[2]),
        UnitQuaternion::from_euler_angles(r, p, y),
    )
}

/// Path construction parameters and profile limits of a job for a path whose initial feed direction is
/// `feed_dir` (world) and whose fastest programmed feed is `top_feed` (m/s).
fn settings(job: &Job, feed_dir: &Vector3<f64>, top_feed: f64) -> (PathParameters, ProfileLimits) {
    let params = PathParameters {
        node_spacing: job.path.node_spacing_mm.unwrap_or(1.0) * 1e-3,
        tool_orientation: tool_orientation(&Vector3::from(job.tool_axis()), feed_dir),
        world_from_program: world_from_program(job),
    };
    let mut limits = ProfileLimits::default();
    if let Some(a) = job.path.max_acceleration_m_s2 {
        limits.a_max = a;
    }
    if let Some(j) = job.path.max_jerk_m_s3 {
        limits.j_max = j;
    }
    // Room above the nominal feed for the feedrate optimisation (bounds up to 1.5 × nominal).
    limits.v_max = limits.v_max.max(2.0 * job.feed_rate()).max(2.0 * top_feed);
    (params, limits)
}

/// The job's trajectory, from rest to rest with the jerk-limited profile:
/// - straight job: the pass `path.start_mm` → `path.end_mm` at v_f = f_z·z·N;
/// - program job: the machining pass of `path.program` (read by [`Job::parse`]) placed by
///   [`world_from_program`], at the feeds of its F words (one profile level per run of equal F).
///
/// The tool orientation is fixed: +z along `path.tool_axis`, +x along the initial feed direction (the first
/// feed move not parallel to the axis) projected normal to it.
pub fn job_trajectory(job: &Job) -> Result<Trajectory, TrajectoryError> {
    let Some(program) = &job.path.parsed_program else {
        if job.path.program.is_some() {
            return Err(TrajectoryError::InvalidPath {
                message:
                    "the job's path.program was not read (load the job with Job::parse / Job::load)"
                        .into(),
            });
        }
        let (a, b) = job.path_endpoints();
        let (a, b) = (Vector3::from(a), Vector3::from(b));
        let (params, limits) = settings(job, &(b - a).normalize(), 0.0);
        return Trajectory::straight_line(a, b, job.feed_rate(), &params, limits);
    };
    let iso = world_from_program(job);
    let axis = Vector3::from(job.tool_axis());
    let dirs: Vec<Vector3<f64>> = program
        .feed_blocks()
        .map(|b| (iso.rotation * b.derivative_at(0.0)).normalize())
        .collect();
    let feed_dir = dirs
        .iter()
        .find(|d| d.cross(&axis).norm() > 1e-6)
        .or(dirs.first())
        .copied()
        .unwrap_or_else(Vector3::x);
    let top_feed = program
        .feed_blocks()
        .filter_map(|b| b.feed)
        .fold(0.0, f64::max);
    for w in &program.warnings {
        tracing::warn!("{}:{}: G-code: {}", program.file, w.line, w.message);
    }
    let (params, limits) = settings(job, &feed_dir, top_feed);
    let traj = Trajectory::from_program(program, &params, limits)?;
    report_mismatch(job, program);
    Ok(traj)
}

/// Warn when the program's F or S differ from the job's cutting reference (f_z·z·N, N).
fn report_mismatch(job: &Job, program: &trajectory::Program) {
    let vf = job.feed_rate();
    if let Some(b) = program
        .feed_blocks()
        .find(|b| b.feed.is_some_and(|f| (f - vf).abs() > 1e-6 * vf))
    {
        tracing::warn!(
            "{}:{}: programmed feed {:.2} mm/s differs from the job's f_z·z·N = {:.2} mm/s (the reference of \
             the feedrate stage)",
            program.file,
            b.line,
            b.feed.unwrap_or(0.0) * 1e3,
            vf * 1e3
        );
    }
    let n = job.spindle_speed();
    if let Some(b) = program
        .feed_blocks()
        .find(|b| b.spindle_speed.is_some_and(|s| (s - n).abs() > 1e-6 * n))
    {
        tracing::warn!(
            "{}:{}: programmed spindle speed {:.0} rpm differs from the job's {:.0} rpm (the cutter uses the job's)",
            program.file,
            b.line,
            b.spindle_speed.unwrap_or(0.0) * 30.0 / std::f64::consts::PI,
            job.cutting.spindle_speed_rpm
        );
    }
}

/// A [`job_trajectory`] error as a job error (exit code 2): G-code errors name the program file and line; a
/// program the path construction refuses (rapid between feed moves, reversal, feeds beyond the limits) is an
/// error at `path.program` quoting the program's own file:line; a straight-path error is at `path`.
pub fn trajectory_job_error(job: &Job, src: &JobSource, e: TrajectoryError) -> JobError {
    match (e, &job.path.program) {
        (
            TrajectoryError::Parse {
                file,
                line,
                message,
            },
            _,
        ) => JobError::Parse {
            file,
            line,
            message,
        },
        (e, Some(name)) => {
            let file = job
                .path
                .parsed_program
                .as_ref()
                .map_or(name.as_str(), |p| p.file.as_str());
            JobError::invalid(
                src,
                "path.program",
                format!("{name:?}"),
                format!("one machining pass of {file} the trajectory accepts; {e}"),
            )
        }
        (e, None) => JobError::invalid(src, "path", "(trajectory)", e.to_string()),
    }
}

/// [`job_trajectory`] with its errors as job errors ([`trajectory_job_error`]).
pub fn checked_job_trajectory(job: &Job, src: &JobSource) -> Result<Trajectory, JobError> {
    job_trajectory(job).map_err(|e| trajectory_job_error(job, src, e))
}

/// Encode one trajectory sample as a setpoint of step `n`.
pub fn setpoint(n: u64, s: &SetpointSample) -> Setpoint {
    let q = s.pose.rotation.coords;
    Setpoint {
        header: Header::new(Role::Optimiser, 0, n, s.t),
        position: s.pose.translation.vector.into(),
        orientation: [q[0], q[1], q[2], q[3]],
        linear_velocity: s.linear_velocity.into(),
        angular_velocity: s.angular_velocity.into(),
        linear_acceleration: s.linear_acceleration.into(),
        angular_acceleration: s.angular_acceleration.into(),
        s: s.s,
        feed: s.s_dot,
    }
}

/// Sample a trajectory at dt into a plan.
pub fn plan_from(traj: &Trajectory, dt: f64) -> Result<Plan, TrajectoryError> {
    let samples = traj.sample(dt)?;
    let setpoints = samples
        .iter()
        .enumerate()
        .map(|(n, s)| setpoint(n as u64, s))
        .collect();
    let nominal = samples
        .iter()
        .map(|s| traj.nominal_position_at(s.s))
        .collect();
    Ok(Plan {
        setpoints,
        nominal,
        dt,
    })
}
