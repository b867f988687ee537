//! Feedrate update in troubled areas — the algorithmic core of the paper's §2.2 and Fig. 2 (Dambly et al.,
//! "feedrate optimisation"): detection of the path sections whose (moving-averaged) TCP error stays above the
//! acceptance threshold ([`troubled`]), and the bounded Nelder–Mead simplex that chooses one local LSPB speed
//! level per section to minimise the accumulated error of Eq. 7 ([`simplex`]).
//!
//! Everything here is pure library code: the objective (re-compensation of the path in the sections plus the
//! co-simulation runs) is a closure supplied by the caller, so this module knows nothing of the co-simulation.
//! Units are SI throughout: path abscissa `s` in m, time `t` in s, error norms in m; the design variables of the
//! simplex are whatever the caller's objective takes (feeds in m/s for the paper's problem).

pub mod simplex;
pub mod troubled;

pub use simplex::{
    minimise, to_bounded, to_unbounded, Evaluation, NelderMeadParams, NelderMeadResult,
    OptimiseError, StopReason,
};
pub use troubled::{
    centred_moving_average, troubled_sections, TroubledAreaParams, TroubledSection,
};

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
