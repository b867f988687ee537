//! Errors of the robot library (one enum for the crate).

/// Everything that can go wrong in the robot library.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// A TCP pose has no inverse-kinematics solution.
    #[error("pose unreachable: {pose}: {reason}")]
    Unreachable { pose: String, reason: String },
    /// A pose can only be reached with a joint outside its range.
    #[error("pose {pose} needs joint {joint} = {value_deg:.3}° outside its range [{min_deg}°, {max_deg}°]")]
    OutOfLimits {
        pose: String,
        joint: usize,
        value_deg: f64,
        min_deg: f64,
        max_deg: f64,
    },
    /// A pose is (numerically) singular.
    #[error("pose {pose} is singular: {reason}")]
    Singular { pose: String, reason: String },
    /// A model parameter is invalid.
    #[error("invalid model parameter {name} = {value}: {reason}")]
    InvalidParameter {
        name: String,
        value: String,
        reason: String,
    },
    /// A joint would move faster than its maximal speed between two steps.
    #[error("step {step}: joint {joint} would move at {speed_deg_s:.3}°/s, above its maximal speed {max_deg_s:.3}°/s (pose {pose})")]
    JointSpeed {
        step: u64,
        joint: usize,
        speed_deg_s: f64,
        max_deg_s: f64,
        pose: String,
    },
    /// The integrator failed.
    #[error("integration failed at step {step}: {reason}")]
    Integration { step: u64, reason: String },
    /// A model file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// A model file could not be parsed.
    #[error("{file}:{line}: {message}")]
    Parse {
        file: String,
        line: usize,
        message: String,
    },
}
