//! Errors of the cutter library (one enum for the crate).

/// Everything that can go wrong in the cutter library.
#[derive(Debug, thiserror::Error)]
pub enum CutterError {
    /// A parameter is invalid.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        name: String,
        value: String,
        reason: String,
    },
    /// An input value is not finite or otherwise unusable.
    #[error("invalid input at t = {time} s: {reason}")]
    InvalidInput { time: f64, reason: String },
    /// An output file could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
}
