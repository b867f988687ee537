//! Feedrate update in troubled areas — the algorithmic core of the paper's §2.2 and Fig. 2 (Dambly et al.,
//! "feedrate optimisation"): detection of the path sections whose (moving-averaged) TCP error stays above the
//! acceptance threshold ([`troubled`]), and the bounded Nelder–Mead simplex that chooses one local LSPB speed
//! level per section to minimise the accumulated error of Eq. 7 ([`simplex`]).
//!
//! Everything here is pure library code: the objective (re-compensation of the path in the sections plus the
//! co-simulation runs) is a closure supplied by the caller, so this module knows nothing of the co-simulation.
//! Units are SI throughout: path abscissa `s` in m, time `t` in s, error norms in m; the design variables of the
//! simplex are whatever the caller's objective takes (feeds in m/s for the paper's problem).

mod error;
pub mod simplex;
pub mod troubled;

pub use error::FeedrateError;

pub use simplex::{
    minimise, to_bounded, to_unbounded, Evaluation, NelderMeadParams, NelderMeadResult,
    OptimiseError, StopReason,
};
pub use troubled::{
    centred_moving_average, troubled_sections, TroubledAreaParams, TroubledSection,
};
