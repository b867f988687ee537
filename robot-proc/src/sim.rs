//! The robot-simulator interface shared by every robot model (rigid, flexible).
//!
//! A model is driven in lock-step by the co-simulation (strong explicit coupling, paper §2.1):
//! `start` puts the robot at the first commanded TCP pose (static equilibrium for flexible models) and
//! returns the actual TCP state at t_0; each `step` integrates t_n → t_{n+1} with the milling wrench F_n
//! computed by the cutter from the state at t_n, and the command for t_{n+1}.
//!
//! Frames: the TCP frame sits at the tool tip centre, its +z axis along the tool axis from the spindle toward
//! the tip. All vectors are in the world frame, SI units.

use nalgebra::{Isometry3, Vector3};

use crate::error::RobotError;

/// A commanded TCP motion sample (from the trajectory, i.e. a setpoint).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TcpCommand {
    /// Commanded pose `world_from_tcp` (m).
    pub pose: Isometry3<f64>,
    /// Commanded linear velocity of the TCP point (m/s, world).
    pub linear_velocity: Vector3<f64>,
    /// Commanded angular velocity of the TCP frame (rad/s, world).
    pub angular_velocity: Vector3<f64>,
    /// Commanded linear acceleration (m/s², world).
    pub linear_acceleration: Vector3<f64>,
    /// Commanded angular acceleration (rad/s², world).
    pub angular_acceleration: Vector3<f64>,
}

/// Actual TCP state produced by a robot model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TcpSample {
    /// Actual pose `world_from_tcp`, deformation included (m).
    pub pose: Isometry3<f64>,
    /// Actual linear velocity of the TCP point (m/s, world).
    pub linear_velocity: Vector3<f64>,
    /// Actual angular velocity of the TCP frame (rad/s, world).
    pub angular_velocity: Vector3<f64>,
}

/// Wrench applied ON the tool at the TCP by the workpiece (the milling force), world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// Force (N, world).
    pub force: Vector3<f64>,
    /// Moment about the TCP point (N·m, world).
    pub moment: Vector3<f64>,
}

/// Statistics a model may report after a step (for logs and benchmarks).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepStats {
    /// Newton iterations used by the last step (0 for models without an implicit solve).
    pub newton_iterations: u32,
}

/// A robot model driven by TCP commands and loaded by a TCP wrench.
pub trait RobotSimulator: Send {
    /// Short name of the model (`"rigid"`, `"flexible"`), for logs.
    fn name(&self) -> &'static str;
    /// Reset the model and place it at the first command; `dt` is the fixed time step (s).
    /// Returns the actual TCP state at t_0.
    fn start(&mut self, first: &TcpCommand, dt: f64) -> Result<TcpSample, RobotError>;
    /// Integrate one step t_n → t_n+1 under `wrench` (computed at t_n) toward `next` (the command at t_n+1).
    fn step(&mut self, next: &TcpCommand, wrench: &Wrench) -> Result<TcpSample, RobotError>;
    /// Statistics of the last step.
    fn stats(&self) -> StepStats {
        StepStats::default()
    }
    /// The controller's static model: the TCP pose at rest under gravity alone (static equilibrium, no
    /// wrench) with the actuated joints at the inverse kinematics of `pose` on the undeformed chain. `None`
    /// for a model without static deflection (the rigid one). It does not change the model's dynamic state.
    fn rest_pose(&mut self, pose: &Isometry3<f64>) -> Option<Result<Isometry3<f64>, RobotError>> {
        let _ = pose;
        None
    }
    /// A copy of the model with its complete state (integrator state, Newton tangent, calibrations): a
    /// checkpoint that continues exactly as the original would. `None` for a model that cannot be copied (the
    /// robot process then declares no checkpoints).
    fn snapshot(&self) -> Option<Box<dyn RobotSimulator>> {
        None
    }
}
