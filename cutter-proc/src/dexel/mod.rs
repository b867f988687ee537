//! Tri-dexel workpiece engine (paper §2.1 and its ref. 23): the stock as three orthogonal grids of dexels,
//! tooth-resolved material removal, the uncut chip thickness read from the dexels and the forces of the shared
//! mechanistic model (Eqs. 2–4). See [`engine`] for the engine and its supported motions, [`removal`] and
//! [`chips`] for the method and its accuracy, [`mesh`] for a stock given as a closed triangle mesh (STL).

pub mod chips;
pub mod engine;
mod frame;
pub mod grid;
pub mod intervals;
pub mod mesh;
pub mod removal;
pub mod stl;

pub use engine::{DexelEngine, DexelParameters};
pub use grid::{DexelGrid, TriDexel};
pub use intervals::IntervalList;
pub use mesh::TriangleMesh;
