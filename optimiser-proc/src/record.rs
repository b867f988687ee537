//! Per-step records of a run and their first metrics: the TCP error e(t) = nominal − actual (position only,
//! as the paper does for linear paths), the cutting interval [t_m0, t_mf] from the cutter's engagement flag,
//! the cord error (paper Eq. 6) and the RMS error over that interval.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Vector3;
use serde::Serialize;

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
}

impl StepRecord {
    /// e = nominal − actual (m).
    pub fn error(&self) -> Vector3<f64> {
        self.nominal - self.actual
    }
}

/// Join a plan and a run trace into records.
pub fn records(plan: &Plan, trace: &RunTrace) -> Vec<StepRecord> {
    plan.setpoints
        .iter()
        .zip(&plan.nominal)
        .zip(trace.tcp.iter().zip(&trace.force))
        .map(|((sp, nom), (tcp, f))| StepRecord {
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
        })
        .collect()
}

/// Column names of the per-run CSV.
pub const RUN_COLUMNS: &str = "t,s,feed,nominal_x,nominal_y,nominal_z,commanded_x,commanded_y,commanded_z,actual_x,actual_y,actual_z,error_x,error_y,error_z,error_norm,force_x,force_y,force_z,in_cut,max_chip,removed_volume";

/// The per-run CSV text (SI units; shortest round-trip float format, so equal runs give equal bytes).
pub fn run_csv(recs: &[StepRecord]) -> String {
    let mut s = String::with_capacity(recs.len() * 300);
    s.push_str(RUN_COLUMNS);
    s.push('\n');
    for r in recs {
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
        let _ = writeln!(s, ",{},{},{}", r.in_cut as u8, r.max_chip, r.removed_volume);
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

/// First metrics of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RunSummary {
    /// Steps simulated.
    pub steps: usize,
    /// Start of cutting t_m0 (s), if the tool cut at all.
    pub t_cut_start_s: Option<f64>,
    /// End of cutting t_mf (s).
    pub t_cut_end_s: Option<f64>,
    /// Cord error, paper Eq. 6: max ‖e‖ over [t_m0, t_mf] (µm).
    pub cord_error_um: f64,
    /// RMS of ‖e‖ over [t_m0, t_mf] (µm).
    pub rms_error_um: f64,
    /// Largest ‖e‖ over the whole run (µm).
    pub max_error_um: f64,
    /// Largest ‖F‖ (N).
    pub max_force_n: f64,
    /// Total removed volume (mm³).
    pub removed_volume_mm3: f64,
}

/// The cutting interval [first, last] step index where the cutter reported engagement.
pub fn cutting_interval(recs: &[StepRecord]) -> Option<(usize, usize)> {
    let first = recs.iter().position(|r| r.in_cut)?;
    let last = recs.iter().rposition(|r| r.in_cut)?;
    Some((first, last))
}

/// Summarise a run.
pub fn summarise(recs: &[StepRecord]) -> RunSummary {
    let interval = cutting_interval(recs);
    let (cord, rms) = match interval {
        Some((a, b)) => {
            let e: Vec<f64> = recs[a..=b].iter().map(|r| r.error().norm()).collect();
            let max = e.iter().cloned().fold(0.0, f64::max);
            let rms = (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt();
            (max, rms)
        }
        None => (0.0, 0.0),
    };
    RunSummary {
        steps: recs.len(),
        t_cut_start_s: interval.map(|(a, _)| recs[a].t),
        t_cut_end_s: interval.map(|(_, b)| recs[b].t),
        cord_error_um: cord * 1e6,
        rms_error_um: rms * 1e6,
        max_error_um: recs.iter().map(|r| r.error().norm()).fold(0.0, f64::max) * 1e6,
        max_force_n: recs.iter().map(|r| r.force.norm()).fold(0.0, f64::max),
        removed_volume_mm3: recs.iter().map(|r| r.removed_volume).sum::<f64>() * 1e9,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(t: f64, err: f64, in_cut: bool) -> StepRecord {
        StepRecord {
            t,
            s: 0.0,
            feed: 0.0,
            nominal: Vector3::new(err, 0.0, 0.0),
            commanded: Vector3::zeros(),
            actual: Vector3::zeros(),
            force: Vector3::new(3.0, 4.0, 0.0),
            in_cut,
            max_chip: 0.0,
            removed_volume: 1e-9,
        }
    }

    #[test]
    fn cord_and_rms_only_over_cutting_interval() {
        // Errors outside the cut (1 mm) must not count; inside: 3, 4 µm → cord 4, rms sqrt(12.5).
        let recs = vec![
            rec(0.0, 1e-3, false),
            rec(0.1, 3e-6, true),
            rec(0.2, 4e-6, true),
            rec(0.3, 1e-3, false),
        ];
        let s = summarise(&recs);
        assert!((s.cord_error_um - 4.0).abs() < 1e-9);
        assert!((s.rms_error_um - 12.5f64.sqrt()).abs() < 1e-9);
        assert_eq!(s.t_cut_start_s, Some(0.1));
        assert_eq!(s.t_cut_end_s, Some(0.2));
        assert!((s.max_error_um - 1000.0).abs() < 1e-9);
        assert!((s.max_force_n - 5.0).abs() < 1e-12);
        assert!((s.removed_volume_mm3 - 4.0).abs() < 1e-9);
    }
}
