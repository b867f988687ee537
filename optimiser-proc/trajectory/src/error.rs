//! Error type of the trajectory crate: one `thiserror` enum whose variants carry the context a user needs
//! to find the faulty input (file and line for G-code, abscissae for speed-profile overlays, names for
//! parameters).

use std::path::PathBuf;

/// Every failure the trajectory crate reports. Nothing in this crate panics on input-driven paths.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    /// The G-code file could not be read.
    #[error("cannot read G-code file {path}: {source}")]
    Io {
        /// File that was being read.
        path: PathBuf,
        /// Underlying I/O error.
        source: std::io::Error,
    },
    /// A G-code block is malformed, unsupported or geometrically inconsistent.
    #[error("{file}:{line}: {message}")]
    Parse {
        /// File name (or the label given to `parse_str`).
        file: String,
        /// 1-based source line number.
        line: usize,
        /// What is wrong, quoting the offending word.
        message: String,
    },
    /// Several G-code blocks are malformed, unsupported or inconsistent: every error of the program (at most
    /// [`crate::gcode::MAX_ERRORS`]), one `file:line: message` line each. A program with a single error is
    /// [`TrajectoryError::Parse`].
    #[error("{}", located_lines(file, errors, *omitted))]
    ParseMany {
        /// File name (or the label given to `parse_str`).
        file: String,
        /// The errors in source order.
        errors: Vec<GcodeError>,
        /// Errors found beyond the reported ones.
        omitted: usize,
    },
    /// A parameter is out of its admissible range.
    #[error("invalid parameter `{name}`: {message}")]
    InvalidParameter {
        /// Name of the parameter (field name).
        name: &'static str,
        /// Why the value is rejected, with the value.
        message: String,
    },
    /// The geometry cannot be turned into a machining path (empty, degenerate, reversing, rapid inside).
    #[error("invalid path: {message}")]
    InvalidPath {
        /// What is wrong, with the source line where known.
        message: String,
    },
    /// A node index is out of range.
    #[error("node index {index} out of range (path has {count} nodes)")]
    NodeIndex {
        /// Requested index.
        index: usize,
        /// Number of nodes of the path.
        count: usize,
    },
    /// A node edit has the wrong number of entries.
    #[error("expected {expected} node values, got {got}")]
    NodeCount {
        /// Number of nodes of the path.
        expected: usize,
        /// Number of values given.
        got: usize,
    },
    /// A speed-profile overlay intersects a transition (S-curve blend) already in the profile.
    #[error(
        "overlay [{s_a} m, {s_b} m] overlaps the speed transition on [{other_start} m, {other_end} m]"
    )]
    OverlayOverlap {
        /// Start of the requested section (m).
        s_a: f64,
        /// End of the requested section (m).
        s_b: f64,
        /// Start of the transition it hits (m).
        other_start: f64,
        /// End of the transition it hits (m).
        other_end: f64,
    },
    /// A speed-profile overlay section is too short for its two jerk-limited blends, or lies outside the path.
    #[error("overlay [{s_a} m, {s_b} m] at level {level} m/s is infeasible: {message}")]
    OverlayInfeasible {
        /// Start of the requested section (m).
        s_a: f64,
        /// End of the requested section (m).
        s_b: f64,
        /// Requested speed level (m/s).
        level: f64,
        /// Why (required vs available length, limits...).
        message: String,
    },
    /// Internal inconsistency of a speed profile: its transitions do not chain (one does not start at the
    /// abscissa or the speed the profile has reached, or the last does not end at rest at the path length).
    /// A bug, never an input error; reported instead of a silent jump of the speed.
    #[error("inconsistent speed profile: {message}")]
    ProfileInconsistent {
        /// Which transition, where, and the speeds that disagree.
        message: String,
    },
}

/// One located error of a G-code program (see [`TrajectoryError::ParseMany`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GcodeError {
    /// 1-based source line number.
    pub line: usize,
    /// What is wrong, quoting the offending word.
    pub message: String,
}

/// The text of several located errors: a count, then one `file:line: message` line per error, then how many
/// were left out.
pub fn located_lines(file: &str, errors: &[GcodeError], omitted: usize) -> String {
    let mut out = format!("{} errors in {file}:", errors.len() + omitted);
    for e in errors {
        out.push_str(&format!("\n{file}:{}: {}", e.line, e.message));
    }
    if omitted > 0 {
        out.push_str(&format!(
            "\n{file}: … and {omitted} more (the first {} are shown)",
            errors.len()
        ));
    }
    out
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, TrajectoryError>;
