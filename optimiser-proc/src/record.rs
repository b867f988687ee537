//! Per-step records of a run: the commanded and actual TCP positions with the TCP error e(t) = nominal − actual
//! (position only, as the paper does for linear paths), the milling force and the cutter's engagement flag —
//! and the per-run CSV that writes them. The error indices computed from them are in [`crate::metrics`].

use std::fmt::Write as _;
use std::path::Path;

use ipc_types::{Machine, MillingForce, SpindleMode, TcpState};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::cosim::RunTrace;
use crate::plan::Plan;

/// One step of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// Time (s).
    pub t: f64,
    /// Commanded abscissa (m).
    pub s: f64,
    /// Commanded feed (m/s).
    pub feed: f64,
    /// Nominal position (m).
    pub nominal: Vector3<f64>,
    /// Commanded position (m) — differs from nominal once the path is compensated.
    pub commanded: Vector3<f64>,
    /// Actual TCP position (m).
    pub actual: Vector3<f64>,
    /// Milling force on the tool (N).
    pub force: Vector3<f64>,
    /// Engagement flag.
    pub in_cut: bool,
    /// Largest chip thickness (m).
    pub max_chip: f64,
    /// Removed volume this step (m³).
    pub removed_volume: f64,
    /// Spindle torque the cut demands (N·m): τ = −M·z_tcp, the milling moment about the TCP (cutter-proc's
    /// `MillingForce.moment`, the moment of the workpiece on the tool) along the tool axis z_tcp (from the
    /// spindle toward the tip). A right-hand cutter turning clockwise seen from the spindle (M3) spins about
    /// +z_tcp, and the cut resists it: positive while cutting.
    pub spindle_torque: f64,
    /// Spindle power the cut demands (W): τ·Ω with Ω the step's spindle speed (rad/s; 0 with the spindle
    /// stopped).
    pub spindle_power: f64,
}

impl StepRecord {
    /// e = nominal − actual (m).
    pub fn error(&self) -> Vector3<f64> {
        self.nominal - self.actual
    }
}

/// The spindle speed of a step (rad/s): the program's when it commands one, else the job's `job_speed`; 0 with
/// the spindle stopped.
pub fn spindle_speed(m: &Machine, job_speed: f64) -> f64 {
    match m.spindle() {
        SpindleMode::Stopped => 0.0,
        SpindleMode::Clockwise | SpindleMode::CounterClockwise if m.spindle_speed > 0.0 => {
            m.spindle_speed
        }
        _ => job_speed,
    }
}

/// Spindle torque (N·m) and power (W) of a step ([`StepRecord::spindle_torque`]): the moment `f.moment` along
/// the tool axis of the actual TCP pose, at the spindle speed of the step.
pub fn spindle_load(tcp: &TcpState, f: &MillingForce, job_speed: f64) -> (f64, f64) {
    let [x, y, z, w] = tcp.orientation;
    let q = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
    let axis = q * Vector3::z();
    let torque = -Vector3::from(f.moment).dot(&axis);
    (torque, torque * spindle_speed(&tcp.machine, job_speed))
}

/// Join a plan and a run trace into records; `job_speed` is the job's spindle speed (rad/s), used where the
/// program commands none.
pub fn records(plan: &Plan, trace: &RunTrace, job_speed: f64) -> Vec<StepRecord> {
    plan.setpoints
        .iter()
        .zip(&plan.nominal)
        .zip(trace.tcp.iter().zip(&trace.force))
        .map(|((sp, nom), (tcp, f))| {
            let (spindle_torque, spindle_power) = spindle_load(tcp, f, job_speed);
            StepRecord {
                t: sp.header.time,
                s: sp.s,
                feed: sp.feed,
                nominal: *nom,
                commanded: Vector3::from(sp.position),
                actual: Vector3::from(tcp.position),
                force: Vector3::from(f.force),
                in_cut: f.in_cut != 0,
                max_chip: f.max_chip_thickness,
                removed_volume: f.removed_volume,
                spindle_torque,
                spindle_power,
            }
        })
        .collect()
}

/// Column names of the per-run CSV (SI; the unit ends each name).
pub const RUN_COLUMNS: &str = "t_s,s_m,feed_m_s,nominal_x_m,nominal_y_m,nominal_z_m,commanded_x_m,commanded_y_m,\
     commanded_z_m,actual_x_m,actual_y_m,actual_z_m,error_x_m,error_y_m,error_z_m,error_norm_m,force_x_n,force_y_n,\
     force_z_n,in_cut,max_chip_m,removed_volume_m3,spindle_torque_nm,spindle_power_w";

/// The per-run CSV text (SI units; shortest round-trip float format, so equal runs give equal bytes).
pub fn run_csv(recs: &[StepRecord]) -> String {
    run_csv_every(recs, 1)
}

/// [`run_csv`] decimated for long runs: every step where the tool cuts, every `every`-th step elsewhere, and the
/// last step (`every` = 1: every step).
pub fn run_csv_every(recs: &[StepRecord], every: usize) -> String {
    let every = every.max(1);
    let last = recs.len().saturating_sub(1);
    let mut s = String::with_capacity(recs.len() / every * 300);
    s.push_str(RUN_COLUMNS);
    s.push('\n');
    for (i, r) in recs.iter().enumerate() {
        if !(r.in_cut || i % every == 0 || i == last) {
            continue;
        }
        let e = r.error();
        let v = [
            r.t,
            r.s,
            r.feed,
            r.nominal.x,
            r.nominal.y,
            r.nominal.z,
            r.commanded.x,
            r.commanded.y,
            r.commanded.z,
            r.actual.x,
            r.actual.y,
            r.actual.z,
            e.x,
            e.y,
            e.z,
            e.norm(),
            r.force.x,
            r.force.y,
            r.force.z,
        ];
        for (i, x) in v.iter().enumerate() {
            if i > 0 {
                s.push(',');
            }
            let _ = write!(s, "{x}");
        }
        let _ = writeln!(
            s,
            ",{},{},{},{},{}",
            r.in_cut as u8, r.max_chip, r.removed_volume, r.spindle_torque, r.spindle_power
        );
    }
    s
}

/// Write a file, creating its folder.
pub fn write_file(path: &Path, text: &str) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(path, text)
}
