//! The controller's compensation of the static sag under gravity (`robot.gravity_compensation`).
//!
//! A flexible robot at rest sags under its own weight (about 1.4 mm at the TX200 case pose with the bundled
//! model), and the sag changes along a path (−2.15 µm per mm of x in z at the case pose). Industrial machining
//! robots run with the controller's model-based compensation of static deflection (the absolute-accuracy
//! option): the commanded joint angles include the model's static sag at each pose. [`GravityCompensated`]
//! reproduces that controller around a model that knows its static equilibrium
//! ([`RobotSimulator::rest_pose`]): each command is replaced by `C ∘ cmd` (translation offset, rotation offset,
//! world frame), C being the correction such that the robot at rest under gravity puts the TCP exactly on the
//! command,
//!
//! rest(C ∘ p) = p,  found by the fixed point  C ← C + (p − rest(C ∘ p))  (rotation alike),
//!
//! which contracts by the sag's gradient along the pose (≈ 2·10⁻³). Three modes ([`job::GravityCompensation`]):
//! - `every_setpoint` (default): C is solved at every setpoint, its fixed point started from the linear
//!   extrapolation 2 C_n − C_{n−1} of the last two setpoints' corrections (the setpoints are one step apart:
//!   C changes by ≈ 8 nm a step on the paper's pass, its second difference by ≈ 10⁻¹³ m at constant speed and
//!   up to ≈ 10⁻¹¹ m in the ramps), so one fixed-point iteration (one static solve) meets the tolerance at
//!   constant speed where the previous correction alone needed two (first 0.5 s of the paper case: 1.05
//!   solves a step instead of 2.0; the TCP moves by < 2·10⁻¹⁴ m, `tests/step_cost.rs`). So with no cutting
//!   force the TCP follows its setpoints up to the robot's inertial response; what remains is dynamics and
//!   the milling deflection. The
//!   correction moves along the path, so its rate is added to the commanded velocity (backward difference
//!   over the step, v' = v + Ċ, ω' = C_R·ω + ω_C; its second derivative, ~10⁻⁵ m/s², is neglected).
//! - `first_setpoint`: C is solved at the first setpoint only and held: the change of the sag along the path
//!   (189 µm over the paper's 90 mm pass) stays in the error — a study of an uncompensated drift.
//! - `none`: no wrapper (the whole sag is error).
//!
//! [`gravity_sag_along`] evaluates the model's sag along a list of poses, [`job_gravity_sag`] along the job's
//! nominal path for the robot's Ready report (the summary gives it apart from the machining error).

use job::{GravityCompensation, Job, JobSource};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::error::RobotError;
use crate::sim::{RobotSimulator, StepStats, TcpCommand, TcpSample, Wrench};

/// Fixed-point iterations of the correction at the first setpoint (the full static equilibrium each).
const START_ITERATIONS: usize = 3;
/// Largest fixed-point iterations per setpoint along the path (warm-started).
const STEP_ITERATIONS: usize = 4;
/// The fixed point along the path is converged when the TCP at rest is this close to the command (m, rad).
const STEP_TOLERANCE: f64 = 1e-11;

/// A model whose commands carry the controller's static gravity compensation.
pub struct GravityCompensated {
    inner: Box<dyn RobotSimulator>,
    mode: GravityCompensation,
    offset: Vector3<f64>,
    rotation: UnitQuaternion<f64>,
    /// The correction at the setpoint before the last one (`None` right after `start`): with the last one it
    /// extrapolates the next correction, the start of its fixed point.
    previous: Option<(Vector3<f64>, UnitQuaternion<f64>)>,
    /// Whether the fixed point starts from the extrapolated correction (default) or from the last one.
    extrapolate: bool,
    dt: f64,
}

/// What [`gravity_sag_along`] found: the sag δ = rest(p) − p (TCP translation at rest under gravity with the
/// joints at the undeformed-chain IK of p) over the poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SagRange {
    /// Smallest ‖δ‖ (m).
    pub min: f64,
    /// Largest ‖δ‖ (m).
    pub max: f64,
    /// Largest ‖δ − δ_first‖ (m): what a calibration at the first pose leaves along the path.
    pub drift: f64,
}

impl GravityCompensated {
    /// Wrap a model; `mode` must not be [`GravityCompensation::None`] (then use the model itself).
    pub fn new(inner: Box<dyn RobotSimulator>, mode: GravityCompensation) -> Self {
        Self {
            inner,
            mode,
            offset: Vector3::zeros(),
            rotation: UnitQuaternion::identity(),
            previous: None,
            extrapolate: true,
            dt: 1e-4,
        }
    }

    /// Start each setpoint's fixed point from the linear extrapolation of the last two corrections (`true`, the
    /// default) or from the last correction alone (`false`, one fixed-point iteration more per step; the two
    /// agree within the fixed point's tolerance, `tests/gravity.rs`).
    pub fn with_extrapolation(mut self, on: bool) -> Self {
        self.extrapolate = on;
        self
    }

    /// The translation correction of the last command (m, world).
    pub fn offset(&self) -> Vector3<f64> {
        self.offset
    }

    fn corrected(&self, c: &TcpCommand) -> TcpCommand {
        let mut c2 = *c;
        c2.pose = Isometry3::from_parts(
            Translation3::from(c.pose.translation.vector + self.offset),
            self.rotation * c.pose.rotation,
        );
        c2.angular_velocity = self.rotation * c.angular_velocity;
        c2.angular_acceleration = self.rotation * c.angular_acceleration;
        c2
    }

    /// Solve C at `target` from the current C by the warm-started fixed point on the model's rest pose.
    fn solve_at(&mut self, target: &Isometry3<f64>) -> Result<(), RobotError> {
        for _ in 0..STEP_ITERATIONS {
            let cmd = Isometry3::from_parts(
                Translation3::from(target.translation.vector + self.offset),
                self.rotation * target.rotation,
            );
            let Some(rest) = self.inner.rest_pose(&cmd) else {
                return Ok(());
            };
            let rest = rest?;
            let de = target.translation.vector - rest.translation.vector;
            let dr = target.rotation * rest.rotation.inverse();
            self.offset += de;
            self.rotation = dr * self.rotation;
            if de.amax() < STEP_TOLERANCE && dr.angle() < STEP_TOLERANCE {
                break;
            }
        }
        Ok(())
    }
}

impl RobotSimulator for GravityCompensated {
    fn snapshot(&self) -> Option<Box<dyn RobotSimulator>> {
        let inner = self.inner.snapshot()?;
        // Every other field is a value (Copy): the copy continues the calibration where this one is.
        Some(Box::new(GravityCompensated { inner, ..*self }))
    }

    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn start(&mut self, first: &TcpCommand, dt: f64) -> Result<TcpSample, RobotError> {
        self.offset = Vector3::zeros();
        self.rotation = UnitQuaternion::identity();
        self.previous = None;
        self.dt = dt;
        let mut s = self.inner.start(first, dt)?;
        for _ in 0..START_ITERATIONS {
            // Move the command by what is still missing at rest.
            self.offset += first.pose.translation.vector - s.pose.translation.vector;
            self.rotation = (first.pose.rotation * s.pose.rotation.inverse()) * self.rotation;
            s = self.inner.start(&self.corrected(first), dt)?;
        }
        Ok(s)
    }

    fn step(&mut self, next: &TcpCommand, wrench: &Wrench) -> Result<TcpSample, RobotError> {
        if self.mode != GravityCompensation::EverySetpoint {
            let c = self.corrected(next);
            return self.inner.step(&c, wrench);
        }
        let (o0, r0) = (self.offset, self.rotation);
        if let Some((o1, r1)) = self.previous.filter(|_| self.extrapolate) {
            // C_{n+1} ≈ 2 C_n − C_{n−1} (rotation: the last step's increment applied once more, world frame).
            self.offset = o0 + (o0 - o1);
            // (Renormalised: `inverse` is the conjugate, which would compound the round-off of the norm.)
            self.rotation = (r0 * r1.inverse()) * r0;
            self.rotation.renormalize();
        }
        self.previous = Some((o0, r0));
        self.solve_at(&next.pose)?;
        let mut c = self.corrected(next);
        c.linear_velocity += (self.offset - o0) / self.dt;
        c.angular_velocity += (self.rotation * r0.inverse()).scaled_axis() / self.dt;
        self.inner.step(&c, wrench)
    }

    fn stats(&self) -> StepStats {
        self.inner.stats()
    }

    fn rest_pose(&mut self, pose: &Isometry3<f64>) -> Option<Result<Isometry3<f64>, RobotError>> {
        self.inner.rest_pose(pose)
    }
}

/// The model's static sag along `poses` ([`SagRange`]); `None` for a model without static deflection or no
/// pose. Uses the model's static solver only (call it before `start`).
pub fn gravity_sag_along(
    model: &mut dyn RobotSimulator,
    poses: impl IntoIterator<Item = Isometry3<f64>>,
) -> Option<Result<SagRange, RobotError>> {
    let mut first = None;
    let mut r = SagRange {
        min: f64::INFINITY,
        max: 0.0,
        drift: 0.0,
    };
    for p in poses {
        let rest = match model.rest_pose(&p)? {
            Ok(rest) => rest,
            Err(e) => return Some(Err(e)),
        };
        let d = rest.translation.vector - p.translation.vector;
        let d0 = *first.get_or_insert(d);
        r.min = r.min.min(d.norm());
        r.max = r.max.max(d.norm());
        r.drift = r.drift.max((d - d0).norm());
    }
    first.map(|_| Ok(r))
}

/// At most this many path poses are evaluated by [`job_gravity_sag`] (every 100th sample, fewer on long paths).
pub const SAG_SAMPLES: usize = 2000;

/// The static gravity sag of `model` along the job's nominal path ([`SagRange`]), for the Ready report: every
/// 100th sample of the trajectory (at most [`SAG_SAMPLES`] poses) and the last one. `Ok(None)` for a model
/// without static deflection (the rigid one). Call it before the model's first `start`.
pub fn job_gravity_sag(
    job: &Job,
    src: &JobSource,
    model: &mut dyn RobotSimulator,
) -> Result<Option<SagRange>, RobotError> {
    let path_error = |reason: String| RobotError::InvalidParameter {
        name: "path".into(),
        value: "(nominal trajectory)".into(),
        reason,
    };
    let traj = job.trajectory(src).map_err(|e| path_error(e.to_string()))?;
    let n = (traj.profile.duration() / job.dt()).ceil() as usize + 1;
    let stride = (n / SAG_SAMPLES).max(100);
    let samples = trajectory::setpoints(&traj.path, &traj.profile, job.dt())
        .map_err(|e| path_error(e.to_string()))?;
    let poses = samples
        .enumerate()
        .filter(|(i, _)| i % stride == 0 || i + 1 == n)
        .map(|(_, s)| s.pose);
    gravity_sag_along(model, poses).transpose()
}
