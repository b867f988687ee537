//! Kinematic limits of the jerk-limited LSPB speed profile along the path (v_max, a_max, j_max).

use serde::{Deserialize, Serialize};

use crate::error::{Result, TrajectoryError};

/// Kinematic limits of the speed profile, along the path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ProfileLimits {
    /// Maximal path speed ṡ (m/s). Default 0.1 m/s (6 m/min; the paper's feed bounds are 0.5–1.5 × 37.5 mm/s).
    pub v_max: f64,
    /// Maximal path acceleration |s̈| (m/s²). Default 1.0 m/s² (estimate: gentle for a heavy milling robot;
    /// 0 → 37.5 mm/s in 0.12 s over 2.3 mm with the default jerk).
    pub a_max: f64,
    /// Maximal path jerk |s⃛| (m/s³). Default 10 m/s³ (estimate; a_max is reached after 0.1 s).
    pub j_max: f64,
}

impl Default for ProfileLimits {
    fn default() -> Self {
        Self {
            v_max: 0.1,
            a_max: 1.0,
            j_max: 10.0,
        }
    }
}

impl ProfileLimits {
    pub(super) fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("v_max", self.v_max),
            ("a_max", self.a_max),
            ("j_max", self.j_max),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(TrajectoryError::InvalidParameter {
                    name,
                    message: format!("must be finite and > 0, got {v}"),
                });
            }
        }
        Ok(())
    }
}
