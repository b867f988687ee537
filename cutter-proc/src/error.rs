//! Errors of the cutter library (one enum for the crate, plus [`MeshError`] for a stock given as a triangle mesh,
//! carried by [`CutterError::Mesh`]).

use std::fmt;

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
    /// The stock mesh cannot be read or is not a closed, outward-oriented solid (boxed: keeps the error small).
    #[error(transparent)]
    Mesh(Box<MeshError>),
}

impl From<MeshError> for CutterError {
    fn from(e: MeshError) -> Self {
        Self::Mesh(Box::new(e))
    }
}

/// A point printed in mm (the unit of the error messages of a mesh; the mesh itself is in m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mm(pub [f64; 3]);

impl Mm {
    /// The point `p` (m), printed in mm.
    pub fn from_m(p: [f64; 3]) -> Self {
        Self(p.map(|c| c * 1e3))
    }
}

impl fmt::Display for Mm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [x, y, z] = self.0;
        write!(f, "({x:.4}, {y:.4}, {z:.4}) mm")
    }
}

/// What is wrong with an edge of a mesh that should bound a solid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeFault {
    /// Used by one triangle only: a hole in the surface.
    Open,
    /// Used by more than two triangles.
    NonManifold(usize),
    /// Used by two triangles in the same direction: one of them is flipped.
    SameDirection,
}

impl fmt::Display for EdgeFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Open => write!(f, "is used by one triangle only (the surface has a hole)"),
            Self::NonManifold(n) => write!(f, "is used by {n} triangles (non-manifold)"),
            Self::SameDirection => write!(
                f,
                "is used by two triangles in the same direction (inconsistent orientation: a flipped triangle)"
            ),
        }
    }
}

/// A stock mesh that cannot be read, or is not a closed, outward-oriented solid. `name` is the file's path (or
/// the name given to a mesh built in memory); points are printed in mm, triangle indices count from 0.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file cannot be read.
    #[error("cannot read the STL file {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// The scale is not a finite positive number.
    #[error("invalid STL scale {0}: must be finite and > 0 (m per file unit, 1e-3 for mm)")]
    Scale(f64),
    /// ASCII STL: an unexpected or malformed token (line counted from 1).
    #[error("{name}:{line}: {expected}, found `{token}`")]
    Ascii {
        name: String,
        line: usize,
        token: String,
        expected: String,
    },
    /// Binary STL: the file's length does not match its triangle count (or it is no STL at all).
    #[error("{name}: {reason}")]
    BinaryLength { name: String, reason: String },
    /// A vertex coordinate is not finite (binary STL or a mesh built in memory; ASCII reports its line).
    #[error("{name}: triangle {triangle}: vertex {vertex} has a non-finite coordinate {value}")]
    NonFinite {
        name: String,
        triangle: usize,
        vertex: usize,
        value: f64,
    },
    /// No triangles.
    #[error("{name}: the mesh has no triangles")]
    Empty { name: String },
    /// A triangle of (nearly) zero area: two vertices merged, or thinner than the merge tolerance.
    #[error("{name}: triangle {triangle} is degenerate (zero area): vertices {} {} {}", .vertices[0], .vertices[1], .vertices[2])]
    Degenerate {
        name: String,
        triangle: usize,
        vertices: [Mm; 3],
    },
    /// Edges not shared by exactly two triangles in opposite directions; the first one (lowest triangle index)
    /// is named.
    #[error("{name}: the mesh is not a closed, consistently oriented surface: {count} bad edge(s), e.g. the edge {a} – {b} of triangle(s) {triangles:?} {fault}")]
    Edge {
        name: String,
        count: usize,
        a: Mm,
        b: Mm,
        triangles: Vec<usize>,
        fault: EdgeFault,
    },
    /// The divergence-theorem volume is not positive: the triangles face inward.
    #[error("{name}: signed volume {volume_mm3:.6} mm³ ≤ 0: the triangles face inward (inside-out mesh; the outward normal must follow the right-hand rule of the vertex order)")]
    InsideOut { name: String, volume_mm3: f64 },
}
