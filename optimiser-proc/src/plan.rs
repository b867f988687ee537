//! Setpoints of a job: the commanded TCP motion sampled at dt from the trajectory formalism of paper §2.2
//! (`trajectory` crate: Hermite path through SE(3) nodes, jerk-limited LSPB speed profile in s, Eq. 5), with the
//! nominal (CAM) position at each step's commanded abscissa — the reference of the error e = nominal − actual.

use ipc_types::job::Job;
use ipc_types::{Header, Role, Setpoint};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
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

/// The job's trajectory: straight pass from `path.start_mm` to `path.end_mm` at v_f = f_z·z·N, from rest to
/// rest with the jerk-limited profile.
pub fn job_trajectory(job: &Job) -> Result<Trajectory, TrajectoryError> {
    let (a, b) = job.path_endpoints();
    let (a, b) = (Vector3::from(a), Vector3::from(b));
    let dir = (b - a).normalize();
    let params = PathParameters {
        node_spacing: job.path.node_spacing_mm.unwrap_or(1.0) * 1e-3,
        tool_orientation: tool_orientation(&Vector3::from(job.tool_axis()), &dir),
        ..Default::default()
    };
    let mut limits = ProfileLimits::default();
    if let Some(a) = job.path.max_acceleration_m_s2 {
        limits.a_max = a;
    }
    if let Some(j) = job.path.max_jerk_m_s3 {
        limits.j_max = j;
    }
    limits.v_max = limits.v_max.max(2.0 * job.feed_rate());
    Trajectory::straight_line(a, b, job.feed_rate(), &params, limits)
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
