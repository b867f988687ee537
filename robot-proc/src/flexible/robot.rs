//! The flexible TX200 as a [`RobotSimulator`] (paper §2.1): each TCP command is turned into the prescribed
//! motor-side joint motion by the inverse kinematics of the rigid chain (analytic IK of
//! [`crate::kinematics::Kinematics`], polished by Newton on the model's own chain), and the 30 free DOF are
//! integrated by generalized-α under gravity and the TCP wrench. Start = static equilibrium, not a drop.
//!
//! Joint rates and accelerations come from the commanded TCP twist and acceleration through the rigid
//! geometric Jacobian: q̇ = J⁻¹ V, q̈ = J⁻¹ (A − J̇ q̇), J̇ q̇ being the TCP acceleration at q̈ = 0
//! (classical acceleration of the TCP point, world frame) — no finite differences, so no lag.

use nalgebra::{Cholesky, Const, Isometry3, Matrix6, Vector6};

use super::data::FlexibleData;
use super::dynamics::{
    compute_tcp_jacobian, forward_kinematics, forward_pass, forward_pass_at_same_positions,
    gravity_energy, kinetic_energy, rotation_error, set_state, tcp_acceleration, tcp_placement,
    tcp_pose, tcp_velocity,
};
use super::integrator::{
    consistent_acceleration, gen_alpha_step, iteration_matrix, FreeState, GenAlphaCoefficients,
    IntegratorParams,
};
use super::model::{FlexibleModel, FreeVector, N_ACT, N_FREE};
use super::statics::{static_equilibrium, ActuatedMotion, RestSolver};
use crate::error::RobotError;
use crate::kinematics::{format_pose, JointLimits, Kinematics, KinematicsParams, MdhJoint};
use crate::sim::{RobotSimulator, StepStats, TcpCommand, TcpSample, Wrench};

/// IK refinement: converged when the pose error max-norm (m, rad) is below this.
const IK_TOLERANCE: f64 = 1e-12;
/// IK refinement: accepted after the iteration cap when the error is below this (round-off floor).
const IK_ACCEPT: f64 = 1e-10;
/// IK refinement iteration cap.
const IK_MAX_ITERATIONS: usize = 8;

/// Inverse kinematics of the rigid (undeformed) chain of a [`FlexibleModel`].
#[derive(Debug, Clone)]
pub struct RigidIk {
    /// Analytic solver built from the model's MDH table, if its structure admits one.
    analytic: Option<Kinematics>,
}

impl RigidIk {
    /// Build from the model (falls back to Newton from the reference when the analytic IK does not apply).
    pub fn new(model: &FlexibleModel) -> Self {
        let joints = model.mdh.map(|r| MdhJoint {
            alpha: r.alpha,
            a: r.a,
            d: r.d,
            theta_offset: r.offset,
        });
        let limits = model.joint_range.map(|[min, max]| JointLimits { min, max });
        let params = KinematicsParams {
            joints,
            base_from_frame0: model.world_from_base,
            world_from_base: Isometry3::identity(),
            flange_from_tcp: model.flange_from_tcp,
            limits,
            max_speed: model.max_speed,
            max_acceleration: model.max_acceleration,
        };
        Self {
            analytic: Kinematics::new(params).ok(),
        }
    }

    /// Actuated joint angles reaching `pose` (world_from_tcp) with zero deformation, nearest `q_ref`.
    pub fn solve(
        &self,
        model: &FlexibleModel,
        data: &mut FlexibleData,
        pose: &Isometry3<f64>,
        q_ref: &Vector6<f64>,
    ) -> Result<Vector6<f64>, RobotError> {
        self.solve_at(model, data, pose, q_ref).map(|(q, _)| q)
    }

    /// [`RigidIk::solve`], and whether `data` holds the undeformed chain at rest at the returned angles
    /// ([`set_state`] with zero rates and deformation, then [`forward_kinematics`]), as the last check of the
    /// Newton refinement leaves it when it converges.
    fn solve_at(
        &self,
        model: &FlexibleModel,
        data: &mut FlexibleData,
        pose: &Isometry3<f64>,
        q_ref: &Vector6<f64>,
    ) -> Result<(Vector6<f64>, bool), RobotError> {
        let mut q = match &self.analytic {
            Some(k) => Vector6::from(k.ik_nearest(pose, &(*q_ref).into())?),
            None => *q_ref,
        };
        let target_r = pose.rotation.to_rotation_matrix().into_inner();
        let z = FreeVector::zeros();
        let mut err = f64::INFINITY;
        for _ in 0..IK_MAX_ITERATIONS {
            set_state(
                model,
                data,
                &q,
                &Vector6::zeros(),
                &Vector6::zeros(),
                &z,
                &z,
                &z,
            );
            forward_kinematics(model, data);
            let now = tcp_placement(model, data);
            let mut e = Vector6::zeros();
            e.fixed_rows_mut::<3>(0)
                .copy_from(&(pose.translation.vector - now.pos));
            e.fixed_rows_mut::<3>(3)
                .copy_from(&rotation_error(&target_r, &now.rot));
            err = e.amax();
            if err < IK_TOLERANCE {
                return self.check_limits(model, pose, q).map(|q| (q, true));
            }
            compute_tcp_jacobian(model, data);
            let ja = actuated_jacobian(model, data);
            let dq = ja.lu().solve(&e).ok_or_else(|| RobotError::Singular {
                pose: format_pose(pose),
                reason: "rigid Jacobian is singular".into(),
            })?;
            q += dq;
        }
        if err < IK_ACCEPT {
            return self.check_limits(model, pose, q).map(|q| (q, false));
        }
        Err(RobotError::Unreachable {
            pose: format_pose(pose),
            reason: format!("IK Newton refinement stalled at a pose error of {err:e} (m / rad)"),
        })
    }

    fn check_limits(
        &self,
        model: &FlexibleModel,
        pose: &Isometry3<f64>,
        q: Vector6<f64>,
    ) -> Result<Vector6<f64>, RobotError> {
        for i in 0..N_ACT {
            let [min, max] = model.joint_range[i];
            if !(q[i] >= min - 1e-12 && q[i] <= max + 1e-12) {
                return Err(RobotError::OutOfLimits {
                    pose: format_pose(pose),
                    joint: i + 1,
                    value_deg: q[i].to_degrees(),
                    min_deg: min.to_degrees(),
                    max_deg: max.to_degrees(),
                });
            }
        }
        Ok(q)
    }

    /// Prescribed joint motion for a TCP command: IK, then q̇ = J⁻¹V, q̈ = J⁻¹(A − J̇q̇) on the rigid chain.
    pub fn motion(
        &self,
        model: &FlexibleModel,
        data: &mut FlexibleData,
        cmd: &TcpCommand,
        q_ref: &Vector6<f64>,
    ) -> Result<ActuatedMotion, RobotError> {
        let (q, at_q) = self.solve_at(model, data, &cmd.pose, q_ref)?;
        let z = FreeVector::zeros();
        if !at_q {
            set_state(
                model,
                data,
                &q,
                &Vector6::zeros(),
                &Vector6::zeros(),
                &z,
                &z,
                &z,
            );
            forward_kinematics(model, data);
        }
        compute_tcp_jacobian(model, data);
        let lu = actuated_jacobian(model, data).lu();
        let mut v = Vector6::zeros();
        v.fixed_rows_mut::<3>(0).copy_from(&cmd.linear_velocity);
        v.fixed_rows_mut::<3>(3).copy_from(&cmd.angular_velocity);
        let singular = || RobotError::Singular {
            pose: format_pose(&cmd.pose),
            reason: "rigid Jacobian is singular".into(),
        };
        let qd = lu.solve(&v).ok_or_else(singular)?;
        set_state(model, data, &q, &qd, &Vector6::zeros(), &z, &z, &z);
        forward_pass_at_same_positions(model, data, false);
        let (bl, ba) = tcp_acceleration(model, data);
        let mut acc = Vector6::zeros();
        acc.fixed_rows_mut::<3>(0)
            .copy_from(&(cmd.linear_acceleration - bl));
        acc.fixed_rows_mut::<3>(3)
            .copy_from(&(cmd.angular_acceleration - ba));
        let qdd = lu.solve(&acc).ok_or_else(singular)?;
        Ok(ActuatedMotion { q, qd, qdd })
    }
}

/// The 6×6 actuated columns of `data.jacobian`.
pub fn actuated_jacobian(model: &FlexibleModel, data: &FlexibleData) -> Matrix6<f64> {
    Matrix6::from_fn(|r, c| data.jacobian[(r, model.act_index[c])])
}

/// Flexible multibody robot driven by TCP commands (implements [`RobotSimulator`]).
#[derive(Debug, Clone)]
pub struct FlexibleRobot {
    model: FlexibleModel,
    data: Box<FlexibleData>,
    params: IntegratorParams,
    coeffs: GenAlphaCoefficients,
    ik: RigidIk,
    dt: f64,
    time: f64,
    step: u64,
    act: ActuatedMotion,
    state: FreeState,
    iteration: Option<Cholesky<f64, Const<N_FREE>>>,
    since_refresh: u32,
    stats: StepStats,
    started: bool,
    /// The controller's static model ([`RobotSimulator::rest_pose`]) and the joint angles of its last pose.
    rest: Box<RestSolver>,
    rest_q: Vector6<f64>,
}

impl FlexibleRobot {
    /// New robot from a validated model and integrator parameters (validated here).
    pub fn new(model: FlexibleModel, params: IntegratorParams) -> Result<Self, RobotError> {
        params.validate()?;
        let data = Box::new(FlexibleData::new(&model));
        let ik = RigidIk::new(&model);
        let act = ActuatedMotion::at_rest(model.home);
        Ok(Self {
            coeffs: GenAlphaCoefficients::from_rho_inf(params.rho_inf),
            data,
            params,
            ik,
            dt: 1e-4,
            time: 0.0,
            step: 0,
            act,
            state: FreeState::default(),
            iteration: None,
            since_refresh: 0,
            stats: StepStats::default(),
            started: false,
            rest: Box::new(RestSolver::new(&model)),
            rest_q: model.home,
            model,
        })
    }

    /// The bundled TX200 with default integrator parameters.
    pub fn tx200_default() -> Result<Self, RobotError> {
        Self::new(FlexibleModel::tx200_default()?, IntegratorParams::default())
    }

    /// The model.
    pub fn model(&self) -> &FlexibleModel {
        &self.model
    }
    /// The integrator parameters.
    pub fn params(&self) -> &IntegratorParams {
        &self.params
    }
    /// Simulated time since `start` (s).
    pub fn time(&self) -> f64 {
        self.time
    }
    /// Steps taken since `start`.
    pub fn step_count(&self) -> u64 {
        self.step
    }
    /// Current prescribed actuated motion.
    pub fn actuated(&self) -> &ActuatedMotion {
        &self.act
    }
    /// Current state of the free DOF.
    pub fn free_state(&self) -> &FreeState {
        &self.state
    }

    /// Replace the free state (x, ẋ) at the current actuated motion, with consistent accelerations
    /// (zero wrench) — e.g. to start a free vibration. Requires `start` first.
    pub fn set_free_state(&mut self, x: FreeVector, xd: FreeVector) -> Result<(), RobotError> {
        let xdd = consistent_acceleration(
            &self.model,
            &mut self.data,
            &self.act,
            &x,
            &xd,
            &Wrench::default(),
        )?;
        self.state = FreeState { x, xd, xdd, a: xdd };
        self.refresh_iteration_matrix()?;
        Ok(())
    }

    /// Mechanical energy: kinetic + gravity potential + spring energy (J) of the current state.
    pub fn energy(&mut self) -> f64 {
        let s = self.load_current_state();
        kinetic_energy(&self.model, &self.data)
            + gravity_energy(&self.model, &self.data)
            + self.model.spring_energy(&s.x)
    }

    /// The actual TCP state of the current state.
    pub fn sample(&mut self) -> TcpSample {
        self.load_current_state();
        self.sample_from_data()
    }

    /// Put the current actuated motion and free state into the workspace and run the kinematic pass;
    /// returns the free state.
    fn load_current_state(&mut self) -> FreeState {
        let s = self.state;
        set_state(
            &self.model,
            &mut self.data,
            &self.act.q,
            &self.act.qd,
            &self.act.qdd,
            &s.x,
            &s.xd,
            &s.xdd,
        );
        forward_pass(&self.model, &mut self.data, false);
        s
    }

    fn sample_from_data(&self) -> TcpSample {
        let pose = tcp_pose(&self.model, &self.data);
        let (linear_velocity, angular_velocity) = tcp_velocity(&self.model, &self.data);
        TcpSample {
            pose,
            linear_velocity,
            angular_velocity,
        }
    }

    fn refresh_iteration_matrix(&mut self) -> Result<(), RobotError> {
        let s = iteration_matrix(
            &self.model,
            &mut self.data,
            &self.act,
            &self.state.x,
            &self.coeffs,
            self.dt,
        );
        self.iteration = Some(s.ok_or_else(|| RobotError::Integration {
            step: self.step,
            reason: "iteration matrix is not positive definite".into(),
        })?);
        self.since_refresh = 0;
        Ok(())
    }
}

impl RobotSimulator for FlexibleRobot {
    fn snapshot(&self) -> Option<Box<dyn RobotSimulator>> {
        Some(Box::new(self.clone()))
    }

    fn name(&self) -> &'static str {
        "flexible"
    }

    fn start(&mut self, first: &TcpCommand, dt: f64) -> Result<TcpSample, RobotError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(RobotError::InvalidParameter {
                name: "dt".into(),
                value: dt.to_string(),
                reason: "must be positive".into(),
            });
        }
        self.dt = dt;
        self.time = 0.0;
        self.step = 0;
        self.stats = StepStats::default();
        let home = self.model.home;
        self.act = self.ik.motion(&self.model, &mut self.data, first, &home)?;
        let x = static_equilibrium(
            &self.model,
            &mut self.data,
            &self.act,
            &Wrench::default(),
            &FreeVector::zeros(),
            self.params.static_tolerance,
            self.params.static_max_iterations,
        )?;
        self.state = FreeState {
            x,
            ..FreeState::default()
        };
        self.rest.reset(&x);
        self.rest_q = self.act.q;
        self.refresh_iteration_matrix()?;
        self.started = true;
        Ok(self.sample())
    }

    fn step(&mut self, next: &TcpCommand, wrench: &Wrench) -> Result<TcpSample, RobotError> {
        if !self.started {
            return Err(RobotError::Integration {
                step: self.step + 1,
                reason: "step called before start".into(),
            });
        }
        let step = self.step + 1;
        let q_ref = self.act.q;
        self.act = self.ik.motion(&self.model, &mut self.data, next, &q_ref)?;
        if self.since_refresh >= self.params.tangent_refresh_steps || self.iteration.is_none() {
            self.refresh_iteration_matrix()?;
        }
        let Some(iteration) = self.iteration.as_ref() else {
            return Err(RobotError::Integration {
                step,
                reason: "no iteration matrix".into(),
            });
        };
        let its = gen_alpha_step(
            &self.model,
            &mut self.data,
            iteration,
            &self.coeffs,
            &self.params,
            self.dt,
            &mut self.state,
            &self.act,
            wrench,
            step,
        )?;
        self.since_refresh += 1;
        if its > 3 {
            self.since_refresh = self.params.tangent_refresh_steps;
        }
        self.step = step;
        self.time = step as f64 * self.dt;
        self.stats = StepStats {
            newton_iterations: its,
        };
        Ok(self.sample_from_data())
    }

    fn stats(&self) -> StepStats {
        self.stats
    }

    fn rest_pose(&mut self, pose: &Isometry3<f64>) -> Option<Result<Isometry3<f64>, RobotError>> {
        let q_ref = self.rest_q;
        let q = match self
            .ik
            .solve(&self.model, self.rest.data_mut(), pose, &q_ref)
        {
            Ok(q) => q,
            Err(e) => return Some(Err(e)),
        };
        let x = match self.rest.solve(
            &self.model,
            &q,
            self.params.static_tolerance,
            self.params.static_max_iterations,
        ) {
            Ok(x) => x,
            Err(e) => return Some(Err(e)),
        };
        self.rest_q = q;
        Some(Ok(self.rest.tcp_pose(&self.model, &q, &x)))
    }
}
