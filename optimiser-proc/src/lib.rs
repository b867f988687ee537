//! Optimiser library: plans the commanded trajectory of a job, drives co-simulation runs over the contract,
//! records the TCP error and the milling forces, and (in later stages) compensates the path and optimises the
//! feedrate (paper §2.2). The transport is a parameter: iceoryx2 between processes or crossbeam in-process.

pub mod cosim;
pub mod engagement;
pub mod feedrate;
pub mod metrics;
pub mod plan;
pub mod plots;
pub mod reach;
pub mod record;
pub mod workflow;

pub use cosim::{Cosim, RunTrace};
pub use workflow::WorkflowError;
pub mod compensation;
pub mod stages;
