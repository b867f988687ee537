//! Preallocated workspace of the flexible multibody algorithms (Model/Data split, Pinocchio style):
//! joint placements, body velocities/accelerations/forces, the mass matrix and the TCP Jacobian.

use nalgebra::{Matrix6, SMatrix, Vector3};

use super::model::{ChainMatrix, ChainVector, FlexibleModel, N_CHAIN};
use super::spatial::Placement;

/// Mutable buffers for one [`FlexibleModel`]; create once with [`FlexibleData::new`], reuse every step.
#[derive(Debug, Clone)]
pub struct FlexibleData {
    /// Chain coordinates (rad / m), actuated and free interleaved in chain order.
    pub q: ChainVector,
    /// Chain velocities.
    pub qd: ChainVector,
    /// Chain accelerations.
    pub qdd: ChainVector,
    /// `parent_from_child` of each chain joint after its motion.
    pub joint_pose: Vec<Placement>,
    /// `world_from_body` of each chain body.
    pub world_pose: Vec<Placement>,
    /// Body angular velocity (body coordinates, rad/s).
    pub vel_w: Vec<Vector3<f64>>,
    /// Body-origin velocity (body coordinates, m/s).
    pub vel_v: Vec<Vector3<f64>>,
    /// Spatial angular acceleration (body coordinates).
    pub acc_w: Vec<Vector3<f64>>,
    /// Spatial linear acceleration (body coordinates).
    pub acc_v: Vec<Vector3<f64>>,
    /// Spatial force moment transmitted by each joint (body coordinates).
    pub force_n: Vec<Vector3<f64>>,
    /// Spatial force transmitted by each joint (body coordinates).
    pub force_f: Vec<Vector3<f64>>,
    /// Generalised joint forces from [`super::dynamics::rnea`].
    pub tau: ChainVector,
    /// Joint-space mass matrix from [`super::dynamics::crba`].
    pub mass: ChainMatrix,
    /// Composite inertias (CRBA workspace).
    pub composite: Vec<Matrix6<f64>>,
    /// Motion transforms child_X_parent (CRBA workspace).
    pub xform: Vec<Matrix6<f64>>,
    /// Geometric TCP Jacobian, rows (v_tcp; ω) in the world frame, columns in chain order.
    pub jacobian: SMatrix<f64, 6, N_CHAIN>,
}

impl FlexibleData {
    /// Buffers sized for `model`.
    pub fn new(model: &FlexibleModel) -> Self {
        let n = model.chain.len();
        Self {
            q: ChainVector::zeros(),
            qd: ChainVector::zeros(),
            qdd: ChainVector::zeros(),
            joint_pose: vec![Placement::identity(); n],
            world_pose: vec![Placement::identity(); n],
            vel_w: vec![Vector3::zeros(); n],
            vel_v: vec![Vector3::zeros(); n],
            acc_w: vec![Vector3::zeros(); n],
            acc_v: vec![Vector3::zeros(); n],
            force_n: vec![Vector3::zeros(); n],
            force_f: vec![Vector3::zeros(); n],
            tau: ChainVector::zeros(),
            mass: ChainMatrix::zeros(),
            composite: vec![Matrix6::zeros(); n],
            xform: vec![Matrix6::zeros(); n],
            jacobian: SMatrix::zeros(),
        }
    }
}
