//! Invalid input to the feedrate algorithms (troubled-area detection of §2.2 and the bounded Nelder–Mead of
//! Fig. 2), raised before any objective evaluation, and the finiteness check both share.

/// Invalid input to the troubled-area detection or to the optimiser (raised before any objective evaluation).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FeedrateError {
    /// Two arrays that must be sample-aligned have different lengths.
    #[error("{what}: lengths differ ({left} vs {right})")]
    LengthMismatch {
        /// Which arrays.
        what: &'static str,
        /// Length of the first.
        left: usize,
        /// Length of the second.
        right: usize,
    },
    /// An input array is empty.
    #[error("{what}: empty input")]
    Empty {
        /// Which array.
        what: &'static str,
    },
    /// An input value is NaN or infinite.
    #[error("{what}[{index}] = {value} is not finite")]
    NonFinite {
        /// Which array.
        what: &'static str,
        /// Sample index.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A coordinate that must be monotonic is not (`t` strictly increasing, `s` non-decreasing).
    #[error("{what} must be {order}: [{index}] = {value} after {previous}")]
    NotMonotonic {
        /// Which array.
        what: &'static str,
        /// "strictly increasing" or "non-decreasing".
        order: &'static str,
        /// Index of the offending sample.
        index: usize,
        /// Its value.
        value: f64,
        /// The value before it.
        previous: f64,
    },
    /// A scalar parameter is out of its admissible range.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// A box bound pair is not finite with lower < upper.
    #[error("bounds of variable {index}: need finite lower < upper, got [{lower}, {upper}]")]
    InvalidBounds {
        /// Variable index.
        index: usize,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// The initial point lies outside the box.
    #[error("initial point x0[{index}] = {value} lies outside [{lower}, {upper}]")]
    StartOutsideBounds {
        /// Variable index.
        index: usize,
        /// Its value.
        value: f64,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
}

/// Checks that every value of `v` is finite.
pub(crate) fn check_finite(what: &'static str, v: &[f64]) -> Result<(), FeedrateError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(FeedrateError::NonFinite {
            what,
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}
