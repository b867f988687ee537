//! Static equilibrium of the flexible robot (paper Eq. 1 with q̈ = q̇_x = 0): Newton on
//! r(x) = −g_x(q) − J_xᵀ W + h_x(prescribed motion) + K x = 0, with the tangent stiffness K_t = ∂r/∂x
//! from central finite differences (it contains the gravity-preload geometric stiffness).

use nalgebra::Vector6;

use super::data::FlexibleData;
use super::dynamics::{gather_free, rnea, set_state};
use super::model::{FlexibleModel, FreeMatrix, FreeVector, N_FREE};
use crate::error::RobotError;
use crate::sim::Wrench;

/// Prescribed motion of the actuated joints (motor side) at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatedMotion {
    /// Joint angles (rad).
    pub q: Vector6<f64>,
    /// Joint rates (rad/s).
    pub qd: Vector6<f64>,
    /// Joint accelerations (rad/s²).
    pub qdd: Vector6<f64>,
}

impl ActuatedMotion {
    /// At rest at `q`.
    pub fn at_rest(q: Vector6<f64>) -> Self {
        Self {
            q,
            qd: Vector6::zeros(),
            qdd: Vector6::zeros(),
        }
    }
}

/// Equation-of-motion residual of the free DOF: `M_x q̈ + h_x − g_x − J_xᵀ W + K x + D ẋ` (N, N·m).
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn residual(
    model: &FlexibleModel,
    data: &mut FlexibleData,
    act: &ActuatedMotion,
    x: &FreeVector,
    xd: &FreeVector,
    xdd: &FreeVector,
    wrench: &Wrench,
) -> FreeVector {
    set_state(model, data, &act.q, &act.qd, &act.qdd, x, xd, xdd);
    rnea(model, data, wrench, true);
    gather_free(model, &data.tau) + model.stiffness * x + model.damping * xd
}

/// Tangent stiffness K_t = ∂r/∂x at zero free velocity/acceleration (central differences, step 1e-7).
pub fn static_tangent(
    model: &FlexibleModel,
    data: &mut FlexibleData,
    act: &ActuatedMotion,
    x: &FreeVector,
    wrench: &Wrench,
) -> FreeMatrix {
    let z = FreeVector::zeros();
    let h = 1e-7;
    let mut kt = FreeMatrix::zeros();
    for k in 0..N_FREE {
        let mut xp = *x;
        xp[k] += h;
        let rp = residual(model, data, act, &xp, &z, &z, wrench);
        xp[k] -= 2.0 * h;
        let rm = residual(model, data, act, &xp, &z, &z, wrench);
        kt.set_column(k, &((rp - rm) / (2.0 * h)));
    }
    kt
}

/// Newton solve of the static (quasi-static for a moving command) equilibrium of the free DOF under gravity,
/// the prescribed motion `act` and `wrench`; starts from `x0`; converged when the correction's max-norm
/// ≤ `tolerance` (m or rad).
pub fn static_equilibrium(
    model: &FlexibleModel,
    data: &mut FlexibleData,
    act: &ActuatedMotion,
    wrench: &Wrench,
    x0: &FreeVector,
    tolerance: f64,
    max_iterations: u32,
) -> Result<FreeVector, RobotError> {
    let z = FreeVector::zeros();
    let mut x = *x0;
    for _ in 0..max_iterations {
        let r = residual(model, data, act, &x, &z, &z, wrench);
        let kt = static_tangent(model, data, act, &x, wrench);
        let lu = kt.lu();
        let dx = lu.solve(&(-r)).ok_or_else(|| RobotError::Integration {
            step: 0,
            reason: "static equilibrium: singular tangent stiffness".into(),
        })?;
        x += dx;
        if !x.iter().all(|v| v.is_finite()) {
            break;
        }
        if dx.amax() <= tolerance {
            return Ok(x);
        }
    }
    Err(RobotError::Integration {
        step: 0,
        reason: format!(
            "static equilibrium did not converge in {max_iterations} Newton iterations"
        ),
    })
}
