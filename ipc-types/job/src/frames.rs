//! Frames of a job, one convention for all: positions in the world frame (m); orientations given as
//! roll-pitch-yaw in degrees mean R = Rz(yaw)·Ry(pitch)·Rx(roll) (nalgebra's `UnitQuaternion::from_euler_angles`),
//! for the robot's floor mount (`robot.base_rpy_deg`) and the program frame (`path.program_rpy_deg`) alike.
//! Poses cross the process boundary as a position and a unit quaternion `[x, y, z, w]` (nalgebra's coordinate
//! order): [`pose_from_wire`] and [`pose_to_wire`] are the one conversion every process uses.

use nalgebra::{
    Isometry3, Matrix3, Point3, Quaternion, Rotation3, Translation3, UnitQuaternion, Vector3,
};

use crate::Job;

/// mm → m for a 3-vector.
pub fn mm3(v: [f64; 3]) -> [f64; 3] {
    [v[0] / 1000.0, v[1] / 1000.0, v[2] / 1000.0]
}

pub(crate) fn norm3(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// A placement from a position (mm) and roll-pitch-yaw angles (deg), in SI.
fn placement(position_mm: [f64; 3], rpy_deg: [f64; 3]) -> Isometry3<f64> {
    let p = mm3(position_mm);
    let [r, pitch, y] = rpy_deg.map(f64::to_radians);
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_euler_angles(r, pitch, y),
    )
}

/// A pose as the messages carry it (position in m, unit quaternion `[x, y, z, w]`, see `ipc_types::messages`)
/// as an isometry; the quaternion is re-normalised.
pub fn pose_from_wire(position: &[f64; 3], orientation: &[f64; 4]) -> Isometry3<f64> {
    let o = orientation;
    Isometry3::from_parts(
        Translation3::new(position[0], position[1], position[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(o[3], o[0], o[1], o[2])),
    )
}

/// An isometry as the messages carry it: position (m) and unit quaternion `[x, y, z, w]`.
pub fn pose_to_wire(pose: &Isometry3<f64>) -> ([f64; 3], [f64; 4]) {
    let q = pose.rotation.coords;
    (pose.translation.vector.into(), [q[0], q[1], q[2], q[3]])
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

impl Job {
    /// Placement of the program frame in the world: `path.program_origin_mm`, `path.program_rpy_deg`; identity
    /// by default (and for a straight job).
    pub fn world_from_program(&self) -> Isometry3<f64> {
        placement(
            self.path.program_origin_mm.unwrap_or([0.0; 3]),
            self.path.program_rpy_deg.unwrap_or([0.0; 3]),
        )
    }

    /// A program-frame point (m) in the world (m).
    pub fn world_point(&self, program: [f64; 3]) -> [f64; 3] {
        (self.world_from_program() * Point3::from(program)).into()
    }

    /// A world point (m) in the program frame (m): the inverse of [`Self::world_point`].
    pub fn program_point(&self, world: [f64; 3]) -> [f64; 3] {
        (self
            .world_from_program()
            .inverse_transform_point(&Point3::from(world)))
        .into()
    }

    /// Placement of a mesh stock's STL frame in the world: `stock.stl_origin_mm`, `stock.stl_rpy_deg`.
    pub fn world_from_stl(&self) -> Isometry3<f64> {
        placement(
            self.stock.stl_origin_mm.unwrap_or([0.0; 3]),
            self.stock.stl_rpy_deg.unwrap_or([0.0; 3]),
        )
    }

    /// Placement of the robot's floor mount in the world: `robot.base_position_mm`, `robot.base_rpy_deg`.
    pub fn world_from_base(&self) -> Isometry3<f64> {
        placement(self.robot.base_position_mm, self.robot.base_rpy_deg)
    }

    /// Placement of the TCP (tool tip) in the flange frame: the translation `robot.tool_offset_mm`.
    pub fn flange_from_tcp(&self) -> Isometry3<f64> {
        let t = mm3(self.robot.tool_offset_mm);
        Isometry3::translation(t[0], t[1], t[2])
    }

    /// Reference joint configuration of the job (rad): the first inverse-kinematics solution is chosen
    /// nearest to it.
    pub fn reference_configuration(&self) -> [f64; 6] {
        self.robot.reference_configuration_deg.map(f64::to_radians)
    }

    /// Unit tool axis (TCP +z) in the world.
    pub fn tool_axis(&self) -> [f64; 3] {
        let a = self.path.tool_axis;
        let n = norm3(a);
        [a[0] / n, a[1] / n, a[2] / n]
    }
}
