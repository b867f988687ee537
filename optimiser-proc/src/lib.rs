//! Optimiser library: plans the commanded trajectory of a job ([`plan`]), drives co-simulation runs over the
//! contract ([`cosim`]), records the TCP error and the milling forces of every step ([`record`]), and runs the
//! offline correction workflow of the paper's Fig. 1 ([`workflow`]): path compensation by mirroring
//! ([`compensation`]) and feedrate optimisation in troubled areas ([`feedrate`], §2.2), judged by the error
//! indices of [`metrics`] (Eqs. 6–7, Table 2) and drawn by [`plots`]; [`config`] resolves a run's settings once.
//! The transport is a parameter: iceoryx2 between processes or crossbeam in-process.

pub mod compensation;
pub mod config;
pub mod cosim;
pub mod feedrate;
pub mod ilc;
pub mod ilc_band;
pub mod line_search;
pub mod metrics;
pub mod outputs;
pub mod plan;
pub mod plots;
pub mod record;
pub mod sections;
pub mod vibration;
pub mod workflow;

pub use cosim::Cosim;
