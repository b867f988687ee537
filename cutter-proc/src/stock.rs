//! The raw workpiece: an axis-aligned box of the world frame (the stock of the job file).

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::CutterError;

/// Axis-aligned box stock, world frame (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StockBox {
    /// Lowest corner (m, world). Default (0, 0, −0.02).
    pub min: [f64; 3],
    /// Highest corner (m, world), every component > `min`. Default (0.1, 0.05, 0).
    pub max: [f64; 3],
}

impl Default for StockBox {
    fn default() -> Self {
        Self {
            min: [0.0, 0.0, -0.02],
            max: [0.1, 0.05, 0.0],
        }
    }
}

impl StockBox {
    /// Build and validate.
    pub fn new(min: [f64; 3], max: [f64; 3]) -> Result<Self, CutterError> {
        let b = Self { min, max };
        b.validate()?;
        Ok(b)
    }

    /// Every bound finite and max > min on each axis.
    pub fn validate(&self) -> Result<(), CutterError> {
        for i in 0..3 {
            if !(self.min[i].is_finite() && self.max[i].is_finite() && self.max[i] > self.min[i]) {
                return Err(CutterError::InvalidParameter {
                    name: format!("stock.min/max[{i}]"),
                    value: format!("{} / {}", self.min[i], self.max[i]),
                    reason: "bounds must be finite with max > min (m)".into(),
                });
            }
        }
        Ok(())
    }

    /// Closed-box membership.
    #[inline]
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }

    /// Edge lengths (m).
    pub fn extent(&self) -> Vector3<f64> {
        Vector3::new(
            self.max[0] - self.min[0],
            self.max[1] - self.min[1],
            self.max[2] - self.min[2],
        )
    }

    /// Volume (m³).
    pub fn volume(&self) -> f64 {
        let e = self.extent();
        e.x * e.y * e.z
    }
}
