//! Setpoints of a job: the commanded TCP motion sampled at dt, with the nominal (CAM) position at each step.
//! Until the trajectory module takes over, the path is the job's straight segment at the constant feed
//! v_f = f_z·z·N from its start point.

use ipc_types::job::Job;
use ipc_types::{Header, Role, Setpoint};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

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
        x = if z.x.abs() < 0.9 { Vector3::x() - z * z.x } else { Vector3::y() - z * z.y };
    }
    let x = x.normalize();
    let y = z.cross(&x);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z])))
}

/// Straight path at constant feed, both ends included.
pub fn straight_plan(job: &Job) -> Plan {
    let (a, b) = job.path_endpoints();
    let (a, b) = (Vector3::from(a), Vector3::from(b));
    let length = (b - a).norm();
    let dir = (b - a) / length;
    let v = job.feed_rate();
    let dt = job.dt();
    let q = tool_orientation(&Vector3::from(job.tool_axis()), &dir);
    let qc = q.coords;
    let steps = job.straight_steps();
    let mut setpoints = Vec::with_capacity(steps as usize);
    let mut nominal = Vec::with_capacity(steps as usize);
    for n in 0..steps {
        let t = n as f64 * dt;
        let s = (v * t).min(length);
        let p = a + dir * s;
        let moving = s < length;
        let vel = if moving { dir * v } else { Vector3::zeros() };
        setpoints.push(Setpoint {
            header: Header::new(Role::Optimiser, 0, n, t),
            position: p.into(),
            orientation: [qc[0], qc[1], qc[2], qc[3]],
            linear_velocity: vel.into(),
            s,
            feed: if moving { v } else { 0.0 },
            ..Default::default()
        });
        nominal.push(p);
    }
    Plan { setpoints, nominal, dt }
}
