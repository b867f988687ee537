//! Local speed-level overlays on the base profile (the paper's local lspb "applied on the top of the operation
//! speed profile"; see the [`super`] module doc): what an overlay is, [`Overlay`] and [`BlendPlacement`]. The
//! [`super::SpeedProfile`] methods that add, replace and clear them are in `overlay_edit.rs`.

use serde::{Deserialize, Serialize};

/// Where the blends of an overlay are placed relative to its section [s_a, s_b].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum BlendPlacement {
    /// Blends inside [s_a, s_b]: nothing outside the section changes (default).
    #[default]
    Inside,
    /// Level held on the whole [s_a, s_b]; blends before s_a and after s_b.
    Outside,
}

/// A local speed level on a section of the path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Overlay {
    /// Section start (m).
    pub s_a: f64,
    /// Section end (m), > s_a.
    pub s_b: f64,
    /// Speed level f_k (m/s), in (0, v_max].
    pub level: f64,
    /// Placement of the blends.
    #[serde(default)]
    pub placement: BlendPlacement,
}

impl Overlay {
    /// Overlay with the blends inside [s_a, s_b].
    pub fn inside(s_a: f64, s_b: f64, level: f64) -> Self {
        Self {
            s_a,
            s_b,
            level,
            placement: BlendPlacement::Inside,
        }
    }

    /// Overlay holding `level` on all of [s_a, s_b], blends outside.
    pub fn outside(s_a: f64, s_b: f64, level: f64) -> Self {
        Self {
            s_a,
            s_b,
            level,
            placement: BlendPlacement::Outside,
        }
    }
}
