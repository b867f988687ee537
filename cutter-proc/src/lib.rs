//! Cutting library (paper §2.1, Eqs. 2–4): Altintas mechanistic milling-force model over axial tool slices,
//! with the uncut chip thickness from an analytic engagement model or a tri-dexel workpiece, plus the IPC
//! adapter of the cutter process.
//!
//! Library (models and algorithms; no IPC):
//! * [`tool`]: tool geometry, cutting coefficients, discretisation, the paper's case.
//! * [`mechanistic`]: the one implementation of Eqs. 2–4 (element forces, rotation, wrench at the TCP).
//! * [`engine`]: the [`CutterEngine`] interface shared by every engine.
//! * [`analytic`]: `AnalyticEngine`, h = f_z·sin φ against a box stock.
//! * [`dexel`]: `DexelEngine`, tri-dexel workpiece, tooth-resolved removal, chip thickness read from the
//!   dexels, STL export of the machined stock, a stock given as a closed triangle mesh (STL import).
//! * [`stock`]: the box stock of the job.
//! * [`engagement`]: where the nominal tool meets the initial stock along the nominal path (pure geometry).
//! * [`error`]: [`CutterError`], the library's one error type (carrying [`MeshError`] of a mesh stock).
//!
//! Job side (read the job through the `job` crate; no IPC):
//! * [`setup`]: job → cutting case and engine ([`job::Engine`]), the sliced band height.
//! * [`checks`]: the cutter's own check of the job before the first step (tool meets the stock, cut within
//!   the flutes and the sliced band), giving the engagement the cutter reports.
//!
//! IPC adapter (the co-simulation contract, `ipc-types`):
//! * [`node`]: TcpState / MillingForce ↔ library conversions, the step loop `CutterLoop` (with the check's
//!   report in the handshake), standalone mode, engine diagnostics in the log.
//!
//! The binary (`src/main.rs`, with its command line `cli.rs` and modes `modes.rs`) parses the command line and
//! dispatches to these modules.

pub mod analytic;
pub mod angle;
pub mod checks;
pub mod dexel;
pub mod engagement;
pub mod engine;
pub mod error;
pub mod mechanistic;
pub mod node;
pub mod setup;
pub mod stock;
pub mod tool;

pub use analytic::AnalyticEngine;
pub use dexel::{DexelEngine, DexelParameters, TriangleMesh};
pub use engine::{CutResult, CutterEngine, EngineDiagnostics, ToolState};
pub use error::{CutterError, MeshError};
pub use mechanistic::{MechanisticModel, WrenchSum};
pub use stock::StockBox;
pub use tool::{
    paper_case, CutterCase, CuttingCoefficients, CuttingParameters, EdgeForceLength, Tool,
};
