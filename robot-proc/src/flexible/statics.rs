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

/// Warm-started static equilibrium under gravity alone (zero wrench) at a sequence of nearby joint
/// configurations — the controller's static model evaluated at every setpoint of a path
/// ([`crate::gravity::GravityCompensated`]). Modified Newton on the same residual as [`static_equilibrium`]: the
/// tangent of an earlier configuration is kept (refreshed when a solve needs more than three iterations), and
/// each solve starts from the secant prediction of the last two solutions, x ≈ x_n + λ (x_n − x_{n−1}) with λ
/// the projection of q − q_n on q_n − q_{n−1} (x is smooth in q; along a path the configurations advance by
/// nearly equal steps, so the prediction error is the second difference of x, and a step of a few µm along
/// the path mostly converges in one residual evaluation instead of two or three from x_n). Its own workspace:
/// the dynamic state of the robot is not touched.
#[derive(Debug, Clone)]
pub struct RestSolver {
    data: Box<FlexibleData>,
    x: FreeVector,
    /// The joint angles of the solution `x` (`None`: `x` is a start given by [`RestSolver::reset`]).
    q: Option<Vector6<f64>>,
    /// The solution before `x` and its joint angles (the secant of the prediction).
    before: Option<(Vector6<f64>, FreeVector)>,
    lu: Option<nalgebra::LU<f64, nalgebra::Const<N_FREE>, nalgebra::Const<N_FREE>>>,
    /// Residual evaluations since construction, those of the tangent refreshes included.
    residuals: u64,
    /// Whether a solve starts from the secant prediction (default) or from the last solution.
    secant: bool,
}

/// Largest |λ| of the secant prediction: farther, the solve starts from the last solution.
const MAX_EXTRAPOLATION: f64 = 4.0;

impl RestSolver {
    /// A solver for `model`, starting from the undeformed state.
    pub fn new(model: &FlexibleModel) -> Self {
        Self {
            data: Box::new(FlexibleData::new(model)),
            x: FreeVector::zeros(),
            q: None,
            before: None,
            lu: None,
            residuals: 0,
            secant: true,
        }
    }

    /// Start each solve from the secant prediction (`true`, the default) or from the last solution alone
    /// (`false`; both converge to the same tolerance, `tests/step_cost.rs`).
    pub fn with_secant(mut self, on: bool) -> Self {
        self.secant = on;
        self
    }

    /// Residual evaluations (each one RNEA pass) of every solve since construction, the 2·30 of each tangent
    /// refresh included (the cost measure of `tests/step_cost.rs`).
    pub fn residual_evaluations(&self) -> u64 {
        self.residuals
    }

    /// Start the next solve from `x` and forget the tangent and the earlier solutions.
    pub fn reset(&mut self, x: &FreeVector) {
        self.x = *x;
        self.q = None;
        self.before = None;
        self.lu = None;
    }

    /// The start of the solve at `q`: the secant prediction from the last two solutions (struct doc), else the
    /// last solution.
    fn predict(&self, q: &Vector6<f64>) -> FreeVector {
        if let (true, Some(qn), Some((q1, x1))) = (self.secant, self.q, self.before) {
            let dq = qn - q1;
            let n2 = dq.norm_squared();
            if n2 > 0.0 {
                let lambda = (q - qn).dot(&dq) / n2;
                if lambda.abs() <= MAX_EXTRAPOLATION {
                    return self.x + (self.x - x1) * lambda;
                }
            }
        }
        self.x
    }

    /// The workspace (for the inverse kinematics that precedes a solve).
    pub fn data_mut(&mut self) -> &mut FlexibleData {
        &mut self.data
    }

    /// Free coordinates at static equilibrium under gravity with the actuated joints at `q`; converged when the
    /// correction's max-norm ≤ `tolerance` (m or rad).
    pub fn solve(
        &mut self,
        model: &FlexibleModel,
        q: &Vector6<f64>,
        tolerance: f64,
        max_iterations: u32,
    ) -> Result<FreeVector, RobotError> {
        let act = ActuatedMotion::at_rest(*q);
        let (z, w) = (FreeVector::zeros(), Wrench::default());
        let last = self.q.map(|qn| (qn, self.x));
        self.x = self.predict(q);
        for it in 0..max_iterations {
            if self.lu.is_none() || it == 3 {
                self.lu = Some(static_tangent(model, &mut self.data, &act, &self.x, &w).lu());
                self.residuals += 2 * N_FREE as u64;
            }
            let r = residual(model, &mut self.data, &act, &self.x, &z, &z, &w);
            self.residuals += 1;
            let dx = self
                .lu
                .as_ref()
                .and_then(|lu| lu.solve(&(-r)))
                .ok_or_else(|| RobotError::Integration {
                    step: 0,
                    reason: "static sag: singular tangent stiffness".into(),
                })?;
            self.x += dx;
            if !self.x.iter().all(|v| v.is_finite()) {
                break;
            }
            if dx.amax() <= tolerance {
                self.before = last;
                self.q = Some(*q);
                return Ok(self.x);
            }
        }
        self.lu = None;
        self.q = None;
        self.before = None;
        Err(RobotError::Integration {
            step: 0,
            reason: format!("static sag did not converge in {max_iterations} iterations"),
        })
    }

    /// The TCP pose of the deformed chain at joint angles `q` and free coordinates `x`.
    pub fn tcp_pose(
        &mut self,
        model: &FlexibleModel,
        q: &Vector6<f64>,
        x: &FreeVector,
    ) -> nalgebra::Isometry3<f64> {
        let z = FreeVector::zeros();
        let v = Vector6::zeros();
        super::dynamics::set_state(model, &mut self.data, q, &v, &v, x, &z, &z);
        super::dynamics::forward_kinematics(model, &mut self.data);
        super::dynamics::tcp_pose(model, &self.data)
    }
}
