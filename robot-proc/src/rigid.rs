//! Rigid robot model: infinitely stiff links and joints, perfect joint servos. The joints follow the
//! inverse kinematics of the commanded TCP pose exactly (the solution nearest the previous configuration),
//! the actual TCP is FK(q) and its velocity the geometric-Jacobian map J(q)·q̇ (paper §2.1, Eq. 1 with no
//! deformation DOF: the baseline against which the flexible model's deviation is measured).
//!
//! The milling wrench is ignored: a rigid robot does not deflect (it is accepted only to satisfy the
//! [`RobotSimulator`] contract). The joint rates are q̇ = J(q)⁻¹·(commanded linear, angular velocity), so
//! the reported TCP velocity equals the commanded twist whenever J is regular; at a singular J the rates
//! fall back to the backward difference (q_{n+1} − q_n)/dt.

use nalgebra::{Isometry3, Vector6};

use crate::error::RobotError;
use crate::kinematics::{format_pose, Kinematics, NUM_JOINTS, TX200_MILLING_POSTURE};
use crate::sim::{RobotSimulator, TcpCommand, TcpSample, Wrench};

/// Rigid robot (model + state). Build with [`RigidRobot::new`] or [`RigidRobot::with_reference`].
#[derive(Debug, Clone)]
pub struct RigidRobot {
    model: Kinematics,
    /// Configuration the first IK solution is chosen nearest to (rad).
    q_start_ref: [f64; NUM_JOINTS],
    q: [f64; NUM_JOINTS],
    qd: [f64; NUM_JOINTS],
    dt: f64,
    step: u64,
    started: bool,
}

impl RigidRobot {
    /// Rigid robot whose first configuration is the IK solution nearest the TX200 natural milling posture
    /// q = (0, 45°, 90°, 0, 45°, 0).
    pub fn new(model: Kinematics) -> Self {
        Self {
            model,
            q_start_ref: TX200_MILLING_POSTURE,
            q: TX200_MILLING_POSTURE,
            qd: [0.0; NUM_JOINTS],
            dt: 0.0,
            step: 0,
            started: false,
        }
    }

    /// Rigid robot whose first configuration is the IK solution nearest `q_ref` (rad; finite, in range).
    pub fn with_reference(model: Kinematics, q_ref: [f64; NUM_JOINTS]) -> Result<Self, RobotError> {
        model.check_limits(&q_ref)?;
        let mut r = Self::new(model);
        r.q_start_ref = q_ref;
        r.q = q_ref;
        Ok(r)
    }

    /// The kinematic model.
    pub fn model(&self) -> &Kinematics {
        &self.model
    }
    /// Current joint positions (rad).
    pub fn joint_positions(&self) -> &[f64; NUM_JOINTS] {
        &self.q
    }
    /// Current joint rates (rad/s).
    pub fn joint_velocities(&self) -> &[f64; NUM_JOINTS] {
        &self.qd
    }
    /// Index of the last completed step (0 after `start`).
    pub fn step_index(&self) -> u64 {
        self.step
    }

    /// Joint rates from the commanded twist, q̇ = J⁻¹·(v, ω); `None` when J is singular.
    fn rates_from_twist(&self, cmd: &TcpCommand) -> Option<[f64; NUM_JOINTS]> {
        let j = self.model.jacobian(&self.q);
        let twist = Vector6::new(
            cmd.linear_velocity.x,
            cmd.linear_velocity.y,
            cmd.linear_velocity.z,
            cmd.angular_velocity.x,
            cmd.angular_velocity.y,
            cmd.angular_velocity.z,
        );
        let qd = j.lu().solve(&twist)?;
        qd.iter()
            .all(|v| v.is_finite())
            .then(|| [qd[0], qd[1], qd[2], qd[3], qd[4], qd[5]])
    }

    fn sample(&self) -> TcpSample {
        let pose: Isometry3<f64> = self.model.fk(&self.q);
        let j = self.model.jacobian(&self.q);
        let v = j * Vector6::from_column_slice(&self.qd);
        TcpSample {
            pose,
            linear_velocity: v.fixed_rows::<3>(0).into_owned(),
            angular_velocity: v.fixed_rows::<3>(3).into_owned(),
        }
    }
}

fn finite_command(cmd: &TcpCommand) -> bool {
    [cmd.linear_velocity, cmd.angular_velocity]
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()))
}

impl RobotSimulator for RigidRobot {
    fn snapshot(&self) -> Option<Box<dyn RobotSimulator>> {
        Some(Box::new(self.clone()))
    }

    fn name(&self) -> &'static str {
        "rigid"
    }

    fn start(&mut self, first: &TcpCommand, dt: f64) -> Result<TcpSample, RobotError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(RobotError::InvalidParameter {
                name: "dt".into(),
                value: dt.to_string(),
                reason: "time step must be finite and > 0 s".into(),
            });
        }
        if !finite_command(first) {
            return Err(RobotError::Integration {
                step: 0,
                reason: "commanded velocity is not finite".into(),
            });
        }
        self.q = self.model.ik_nearest(&first.pose, &self.q_start_ref)?;
        self.dt = dt;
        self.step = 0;
        self.started = true;
        self.qd = self.rates_from_twist(first).unwrap_or([0.0; NUM_JOINTS]);
        Ok(self.sample())
    }

    /// One step toward `next`; `_wrench` is ignored (rigid). Fails with `JointSpeed` naming the step and
    /// joint if the IK solution moved a joint faster than its maximal speed over dt.
    fn step(&mut self, next: &TcpCommand, _wrench: &Wrench) -> Result<TcpSample, RobotError> {
        if !self.started {
            return Err(RobotError::Integration {
                step: self.step + 1,
                reason: "step called before start".into(),
            });
        }
        let step = self.step + 1;
        if !finite_command(next) {
            return Err(RobotError::Integration {
                step,
                reason: "commanded velocity is not finite".into(),
            });
        }
        let q_new = self.model.ik_nearest(&next.pose, &self.q)?;
        let vmax = self.model.max_speed();
        let mut fd = [0.0; NUM_JOINTS];
        for i in 0..NUM_JOINTS {
            fd[i] = (q_new[i] - self.q[i]) / self.dt;
            if fd[i].abs() > vmax[i] {
                return Err(RobotError::JointSpeed {
                    step,
                    joint: i + 1,
                    speed_deg_s: fd[i].abs().to_degrees(),
                    max_deg_s: vmax[i].to_degrees(),
                    pose: format_pose(&next.pose),
                });
            }
        }
        self.q = q_new;
        self.step = step;
        self.qd = self.rates_from_twist(next).unwrap_or(fd);
        Ok(self.sample())
    }
}
