//! Gravity calibration of the command, as a robot controller with a static deflection model does.
//!
//! A flexible robot at rest sags under its own weight (about 1.4 mm at the TX200 case pose with the bundled
//! model). Industrial controllers calibrated for absolute accuracy compensate that static sag; the errors this
//! tool corrects are those the machining adds on top. [`GravityCalibrated`] reproduces that controller: at the
//! first command it finds, by fixed-point iteration on the model's own static equilibrium, the constant pose
//! correction C such that the robot at rest under gravity puts the TCP exactly on the first setpoint, and then
//! applies C to every command: `cmd' = C ∘ cmd` (translation offset and rotation offset, world frame). Velocities
//! and accelerations are unchanged (C is constant). What remains — the change of the sag along the path, the
//! dynamics and the milling deflection — is simulated error. Without it (`none`), the initial error would be
//! dominated by the static sag, which no real cell would show.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::error::RobotError;
use crate::sim::{RobotSimulator, StepStats, TcpCommand, TcpSample, Wrench};

/// A model whose commands carry the static gravity calibration of the start pose.
pub struct GravityCalibrated {
    inner: Box<dyn RobotSimulator>,
    offset: Vector3<f64>,
    rotation: UnitQuaternion<f64>,
    /// Fixed-point iterations at start (default 3: the residual is below 1e-9 m for the TX200 case).
    pub iterations: usize,
}

impl GravityCalibrated {
    /// Wrap a model.
    pub fn new(inner: Box<dyn RobotSimulator>) -> Self {
        Self {
            inner,
            offset: Vector3::zeros(),
            rotation: UnitQuaternion::identity(),
            iterations: 3,
        }
    }

    /// The translation correction found at start (m, world).
    pub fn offset(&self) -> Vector3<f64> {
        self.offset
    }

    fn corrected(&self, c: &TcpCommand) -> TcpCommand {
        let mut c2 = *c;
        c2.pose = Isometry3::from_parts(
            Translation3::from(c.pose.translation.vector + self.offset),
            self.rotation * c.pose.rotation,
        );
        c2
    }
}

impl RobotSimulator for GravityCalibrated {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn start(&mut self, first: &TcpCommand, dt: f64) -> Result<TcpSample, RobotError> {
        self.offset = Vector3::zeros();
        self.rotation = UnitQuaternion::identity();
        let mut s = self.inner.start(first, dt)?;
        for _ in 0..self.iterations {
            // Move the command by what is still missing at rest.
            self.offset += first.pose.translation.vector - s.pose.translation.vector;
            self.rotation = (first.pose.rotation * s.pose.rotation.inverse()) * self.rotation;
            s = self.inner.start(&self.corrected(first), dt)?;
        }
        Ok(s)
    }

    fn step(&mut self, next: &TcpCommand, wrench: &Wrench) -> Result<TcpSample, RobotError> {
        let c = self.corrected(next);
        self.inner.step(&c, wrench)
    }

    fn stats(&self) -> StepStats {
        self.inner.stats()
    }
}
