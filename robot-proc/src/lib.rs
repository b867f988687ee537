//! Robot dynamics library (paper §2.1, Eq. 1): Stäubli TX200 kinematics, inverse kinematics and the robot
//! models (rigid, flexible multibody) driven by TCP commands and loaded by the milling wrench.
//! Knows nothing of IPC; `node` (binary side) adapts it to the co-simulation contract.

pub mod error;
pub mod flexible;
pub mod gravity;
pub mod kinematics;
pub mod node;
pub mod rigid;
pub mod sample_models;
pub mod sim;

pub use error::RobotError;
pub use flexible::{FlexibleModel, FlexibleRobot};
pub use kinematics::{
    format_pose, IkSolutions, JointLimits, Kinematics, KinematicsParams, MdhJoint,
};
pub use rigid::RigidRobot;
pub use sim::{RobotSimulator, StepStats, TcpCommand, TcpSample, Wrench};
