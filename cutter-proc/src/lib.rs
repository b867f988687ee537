//! Cutting library (paper §2.1, Eqs. 2–4): Altintas mechanistic milling-force model over axial tool slices,
//! with the uncut chip thickness from an analytic engagement model or a tri-dexel workpiece.
//! Knows nothing of IPC; `node` (binary side) adapts it to the co-simulation contract.
//!
//! * [`tool`]: tool geometry, cutting coefficients, discretisation, the paper's case.
//! * [`mechanistic`]: the one implementation of Eqs. 2–4 (element forces, rotation, wrench at the TCP).
//! * [`analytic`]: `AnalyticEngine`, h = f_z·sin φ against a box stock.
//! * [`dexel`]: `DexelEngine`, tri-dexel workpiece, tooth-resolved removal, chip thickness read from the
//!   dexels, STL export of the machined stock.
//! * [`stock`]: the box stock of the job.

pub mod analytic;
pub mod dexel;
pub mod engine;
pub mod error;
pub mod mechanistic;
pub mod node;
pub mod stock;
pub mod tool;

pub use analytic::AnalyticEngine;
pub use dexel::{DexelEngine, DexelParameters};
pub use engine::{CutResult, CutterEngine, EngineDiagnostics, ToolState};
pub use error::CutterError;
pub use mechanistic::{MechanisticModel, WrenchSum};
pub use stock::StockBox;
pub use tool::{paper_case, CutterCase, CuttingCoefficients, CuttingParameters, Tool};
