//! Generalized-α time integration of the free DOF (Chung & Hulbert 1993, in the form of Arnold & Brüls 2007,
//! *Convergence of the generalized-α scheme for constrained mechanical systems*, Multibody Syst. Dyn. 18):
//!
//! x_{n+1} = x_n + h ẋ_n + h²(½ − β) a_n + h² β a_{n+1},  ẋ_{n+1} = ẋ_n + h(1 − γ) a_n + h γ a_{n+1},
//! (1 − α_m) a_{n+1} + α_m a_n = (1 − α_f) ẍ_{n+1} + α_f ẍ_n,  r(x_{n+1}, ẋ_{n+1}, ẍ_{n+1}) = 0,
//!
//! with the pseudo-acceleration a and α_m = (2ρ∞ − 1)/(ρ∞ + 1), α_f = ρ∞/(ρ∞ + 1), γ = ½ − α_m + α_f,
//! β = ¼(γ + ½)² (weights on step n, not the PETSc convention). Newton on ẍ_{n+1} with the iteration
//! matrix S = M + γ' D + β' K, β' = h²β(1 − α_f)/(1 − α_m), γ' = hγ(1 − α_f)/(1 − α_m)
//! (M frozen between refreshes; velocity- and geometric-stiffness terms left out, so it is a modified Newton).

use nalgebra::{Cholesky, Const};
use serde::Serialize;

use super::data::FlexibleData;
use super::dynamics::{crba, forward_kinematics, set_state};
use super::model::{FlexibleModel, FreeMatrix, FreeVector, N_FREE};
use super::statics::{residual, ActuatedMotion};
use crate::error::RobotError;
use crate::sim::Wrench;

// Defined with the model-file schema (its `[integrator]` section); re-exported so that the path
// `flexible::integrator::IntegratorParams` keeps resolving.
pub use super::params::IntegratorParams;

/// Generalized-α coefficients (Arnold–Brüls convention: α_m, α_f weight step n).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GenAlphaCoefficients {
    /// α_m (−).
    pub alpha_m: f64,
    /// α_f (−).
    pub alpha_f: f64,
    /// γ (−).
    pub gamma: f64,
    /// β (−).
    pub beta: f64,
}

impl GenAlphaCoefficients {
    /// Chung–Hulbert optimal coefficients for the spectral radius `rho_inf` ∈ [0, 1].
    pub fn from_rho_inf(rho_inf: f64) -> Self {
        let alpha_m = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0);
        let alpha_f = rho_inf / (rho_inf + 1.0);
        let gamma = 0.5 - alpha_m + alpha_f;
        let beta = 0.25 * (gamma + 0.5).powi(2);
        Self {
            alpha_m,
            alpha_f,
            gamma,
            beta,
        }
    }
    /// β' = h²β(1 − α_f)/(1 − α_m) = ∂x_{n+1}/∂ẍ_{n+1}.
    pub fn beta_prime(&self, h: f64) -> f64 {
        h * h * self.beta * (1.0 - self.alpha_f) / (1.0 - self.alpha_m)
    }
    /// γ' = hγ(1 − α_f)/(1 − α_m) = ∂ẋ_{n+1}/∂ẍ_{n+1}.
    pub fn gamma_prime(&self, h: f64) -> f64 {
        h * self.gamma * (1.0 - self.alpha_f) / (1.0 - self.alpha_m)
    }
}

/// State of the free DOF.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FreeState {
    /// Deformation coordinates x (rad, m).
    pub x: FreeVector,
    /// Their rates ẋ.
    pub xd: FreeVector,
    /// True accelerations ẍ.
    pub xdd: FreeVector,
    /// Generalized-α pseudo-accelerations a.
    pub a: FreeVector,
}

/// Iteration matrix S = M_xx + γ'D + β'K at `act.q`, `x`, Cholesky-factorised; `None` if not positive definite.
pub fn iteration_matrix(
    model: &FlexibleModel,
    data: &mut FlexibleData,
    act: &ActuatedMotion,
    x: &FreeVector,
    coeffs: &GenAlphaCoefficients,
    h: f64,
) -> Option<Cholesky<f64, Const<N_FREE>>> {
    let z = FreeVector::zeros();
    set_state(model, data, &act.q, &act.qd, &act.qdd, x, &z, &z);
    forward_kinematics(model, data);
    crba(model, data);
    let s = free_mass(model, data)
        + model.damping * coeffs.gamma_prime(h)
        + model.stiffness * coeffs.beta_prime(h);
    Cholesky::new(s)
}

/// The free–free block M_xx of `data.mass` (after [`crba`]).
pub fn free_mass(model: &FlexibleModel, data: &FlexibleData) -> FreeMatrix {
    FreeMatrix::from_fn(|r, c| data.mass[(model.free_index[r], model.free_index[c])])
}

/// Consistent accelerations ẍ = −M_xx⁻¹ r(x, ẋ, 0) of a state (to start the integrator from it).
pub fn consistent_acceleration(
    model: &FlexibleModel,
    data: &mut FlexibleData,
    act: &ActuatedMotion,
    x: &FreeVector,
    xd: &FreeVector,
    wrench: &Wrench,
) -> Result<FreeVector, RobotError> {
    let z = FreeVector::zeros();
    let r = residual(model, data, act, x, xd, &z, wrench);
    crba(model, data);
    let m = free_mass(model, data);
    let ch = Cholesky::new(m).ok_or_else(|| RobotError::Integration {
        step: 0,
        reason: "mass matrix of the free DOF is not positive definite".into(),
    })?;
    Ok(-ch.solve(&r))
}

/// One generalized-α step of the free DOF from `state` (t_n) to t_{n+1} under the prescribed motion `act`
/// (at t_{n+1}) and `wrench` (held over the step). Returns the Newton iterations used. `data` is left at
/// the last residual evaluation (within the tolerance of the returned state).
#[allow(clippy::too_many_arguments)]
pub fn gen_alpha_step(
    model: &FlexibleModel,
    data: &mut FlexibleData,
    iteration: &Cholesky<f64, Const<N_FREE>>,
    coeffs: &GenAlphaCoefficients,
    params: &IntegratorParams,
    h: f64,
    state: &mut FreeState,
    act: &ActuatedMotion,
    wrench: &Wrench,
    step: u64,
) -> Result<u32, RobotError> {
    let GenAlphaCoefficients {
        alpha_m,
        alpha_f,
        gamma,
        beta,
    } = *coeffs;
    let s0 = *state;
    // Predictor: ẍ_{n+1} = ẍ_n.
    let mut xdd = s0.xdd;
    let mut a = (s0.xdd * alpha_f + xdd * (1.0 - alpha_f) - s0.a * alpha_m) / (1.0 - alpha_m);
    let mut x = s0.x + s0.xd * h + s0.a * (h * h * (0.5 - beta)) + a * (h * h * beta);
    let mut xd = s0.xd + s0.a * (h * (1.0 - gamma)) + a * (h * gamma);
    let da = (1.0 - alpha_f) / (1.0 - alpha_m);
    let (bp, gp) = (coeffs.beta_prime(h), coeffs.gamma_prime(h));
    for it in 1..=params.max_newton_iterations {
        let mut r = residual(model, data, act, &x, &xd, &xdd, wrench);
        iteration.solve_mut(&mut r);
        let dxdd = -r;
        xdd += dxdd;
        a += dxdd * da;
        x += dxdd * bp;
        xd += dxdd * gp;
        let corr = (dxdd * bp).amax();
        if !corr.is_finite() {
            return Err(RobotError::Integration {
                step,
                reason: "Newton iterate is not finite".into(),
            });
        }
        if corr <= params.newton_tolerance {
            *state = FreeState { x, xd, xdd, a };
            return Ok(it);
        }
    }
    Err(RobotError::Integration {
        step,
        reason: format!(
            "Newton did not converge in {} iterations (dt = {h} s, rho_inf = {})",
            params.max_newton_iterations, params.rho_inf
        ),
    })
}
