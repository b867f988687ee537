//! Robot dynamics of the co-simulation (paper §2.1, Eq. 1): Stäubli TX200 kinematics, inverse kinematics and
//! the robot models (rigid, flexible multibody) driven by TCP commands and loaded by the milling wrench.
//!
//! The library, which knows nothing of IPC: [`sim`] (the model interface: commands, samples, wrench),
//! [`kinematics`] (analytic FK/IK, joint limits), [`rigid`], [`flexible`] and [`gravity`] (the models),
//! [`sample_models`] (the paper's case set-up), [`setup`] (job → placed kinematics and model, model files),
//! [`checks`] (the robot's own check of a job: reach and joint limits along the planned path) and [`error`]
//! (one error enum, [`RobotError`]; the checks report located [`job::JobError`]s).
//!
//! The IPC adapter is [`node`] alone: message ↔ library conversions and the step loop that serves the
//! co-simulation contract of `ipc-types` (and the standalone loop over message records). The binary
//! (`src/main.rs`) is the command line around both.

pub mod chatter;
pub mod checks;
pub mod error;
pub mod export;
pub mod export_rapid;
pub mod export_stream;
pub mod flexible;
pub mod gravity;
pub mod identify;
pub mod kinematics;
pub mod node;
pub mod rigid;
pub mod sample_models;
pub mod setup;
pub mod sim;
pub mod tool_length;

pub use error::RobotError;
pub use flexible::{FlexibleModel, FlexibleRobot};
pub use kinematics::{
    format_pose, IkSolutions, JointLimits, Kinematics, KinematicsParams, MdhJoint,
};
pub use rigid::RigidRobot;
pub use sim::{RobotSimulator, StepStats, TcpCommand, TcpSample, Wrench};
