//! `summary.json` — what the workflow records of a job, rewritten after every stage: the metrics of each stage
//! (cord error, paper Eq. 6; accumulated error, Eq. 7; RMS, share below the threshold, distribution of Fig. 5),
//! the gains of the paper's Table 2, every co-simulation run, the feedrate stage's report (§2.2) and the
//! window-size study (§3) — and the terminal tables printed at the end of a run.
//!
//! The JSON is `serde_json::to_string_pretty` of [`Summary`], whose keys come out in the order of the fields
//! declared here (`stages` is keyed by the stage name, hence in alphabetical order).

use std::collections::BTreeMap;
use std::path::Path;

use job::Stage;
use serde::Serialize;

use crate::metrics::{Gains, StageMetrics};
use crate::record::write_file;
use crate::sections::SectionMetrics;

/// Record of one co-simulation of the workflow.
#[derive(Debug, Clone, Serialize)]
pub struct RunLog {
    /// Stage it belongs to.
    pub stage: Stage,
    /// Index within the stage.
    pub iteration: usize,
    /// Cord error (µm).
    pub cord_error_um: f64,
    /// Accumulated error (mm²).
    pub accumulated_error_mm2: f64,
    /// Share of stations below the threshold.
    pub share_below_threshold: f64,
    /// A line-search trial stopped before its end once it could no longer beat the run it was tried against
    /// (`workflow::runs`): the commanded abscissa where it stopped (mm). Its accumulated error is then the sum
    /// over the stations passed (a lower bound of the whole run's), its cord error and share below the
    /// threshold those of the part run. Absent for a run to its end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped_at_mm: Option<f64>,
    /// A run that rejoined its reference (`workflow::resim::Join`): the commanded abscissa where it did (mm);
    /// the rest of its records are the reference's, shifted in time. Absent for a run simulated to its end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joined_at_mm: Option<f64>,
    /// Wall time of the co-simulation (s): written to `timings.json`, not to `summary.json` (which stays
    /// byte-identical across reruns).
    #[serde(skip)]
    pub wall_s: f64,
    /// The steps it co-simulated (the rest copied from a reference, or never run when it stopped): written to
    /// `timings.json` only.
    #[serde(skip)]
    pub steps_run: usize,
}

/// What the feedrate stage found and chose (`summary.json` → `feedrate`).
///
/// The fields are declared in alphabetical order on purpose: the report used to be stored as a
/// `serde_json::Value`, whose object keys are sorted, and `summary.json` keeps that order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FeedrateReport {
    /// The evaluation with every level at the nominal feed — the re-compensation of the sections alone, without
    /// any speed change: (accumulated error mm², cord error µm). The gain of the speed change itself is the
    /// optimised stage against this baseline.
    pub at_nominal_feed: Option<(f64, f64)>,
    /// Every objective evaluation: levels (mm/s), objective (the accumulated error, mm², times the cycle-time
    /// factor when a weight is given; `null` for an infeasible level set, never the optimiser's penalty value),
    /// cord error (µm; `null` when infeasible).
    pub evaluations: Vec<(Vec<f64>, Option<f64>, f64)>,
    /// Number of infeasible evaluations: level sets whose blends do not fit their troubled sections.
    pub infeasible: usize,
    /// Chosen speed levels (mm/s), one per section.
    pub levels_mm_s: Vec<f64>,
    /// Troubled sections (s in mm, peak error in µm).
    pub sections: Vec<(f64, f64, f64)>,
    /// Why the optimiser stopped ("no troubled area" when none was above the threshold).
    pub stop: String,
}

/// What became of a stage (`summary.json` → `statuses.<stage>`): a stage never fails silently.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StageStatus {
    /// `done` (initial run), `improved`, `no improvement` (the stage's result is the previous stage's
    /// trajectory) or `nothing to do` (e.g. no troubled area).
    pub status: &'static str,
    /// Why, with the figures that decided it.
    pub reason: String,
}

/// The robot's static sag under gravity along the job's path (`summary.json` → `gravity`), reported apart from
/// the machining error: what the controller's compensation (`robot.gravity_compensation`) takes out, and what
/// of it stays in the measured error.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GravityReport {
    /// The job's `robot.gravity_compensation`: `every_setpoint`, `first_setpoint` or `none`.
    pub compensation: String,
    /// Smallest and largest ‖sag‖ of the TCP along the path (µm), as the robot reported it.
    pub sag_um: [f64; 2],
    /// Largest change of the sag along the path from its value at the first setpoint (µm).
    pub drift_um: f64,
    /// The largest part of the sag left in the measured error (µm): 0 with `every_setpoint` (the controller's
    /// static model at each pose), the drift with `first_setpoint`, the largest sag with `none`.
    pub left_in_error_um: f64,
}

/// The summary's gravity report from the robot's reported sag [min, max, drift] (m).
pub fn gravity_report(job: &job::Job, sag: Option<[f64; 3]>) -> Option<GravityReport> {
    let [min, max, drift] = sag?;
    let mode = job.gravity_compensation();
    let left = match mode {
        job::GravityCompensation::EverySetpoint => 0.0,
        job::GravityCompensation::FirstSetpoint => drift,
        job::GravityCompensation::None => max,
    };
    Some(GravityReport {
        compensation: mode.name().to_string(),
        sag_um: [min * 1e6, max * 1e6],
        drift_um: drift * 1e6,
        left_in_error_um: left * 1e6,
    })
}

/// One row of the window-size study (paper §3).
#[derive(Debug, Clone, Serialize)]
pub struct WindowStudyRow {
    /// Moving-average window (ms of trajectory time).
    pub window_ms: f64,
    /// Troubled sections found.
    pub sections: usize,
    /// Cord error after the feedrate stage (µm).
    pub cord_error_um: f64,
    /// Accumulated error after the feedrate stage (mm²).
    pub accumulated_error_mm2: f64,
    /// Share of stations below the threshold.
    pub share_below_threshold: f64,
    /// Cycle time (s).
    pub cycle_time_s: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Job file.
    pub job: String,
    /// Time step (s).
    pub dt_s: f64,
    /// Nominal feed (mm/s).
    pub feed_mm_s: f64,
    /// Error threshold (µm).
    pub threshold_um: f64,
    /// Station spacing of the accumulated error (mm).
    pub station_spacing_mm: f64,
    /// Common s-range of the accumulated-error stations, [s_in, s_out] (mm): the nominal engagement of the job.
    pub station_range_mm: Option<[f64; 2]>,
    /// The robot's static gravity sag along the path, when the robot reported one (a flexible model).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity: Option<GravityReport>,
    /// Program lines (first, last) of the passes that cut no material in the initial run (not sections).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub air_passes: Vec<[usize; 2]>,
    /// What became of each stage, keyed by [`Stage::name`].
    pub statuses: BTreeMap<String, StageStatus>,
    /// Metrics per stage, keyed by [`Stage::name`]: `compensated`, `initial`, `optimised` (in that order in
    /// the file).
    pub stages: BTreeMap<String, StageMetrics>,
    /// Table 2 gains (fractions), once the stages exist.
    pub gains: Gains,
    /// Every co-simulation run.
    pub runs: Vec<RunLog>,
    /// Number of co-simulations.
    pub co_simulations: usize,
    /// Wall time so far (s): written to `timings.json`, not to `summary.json`.
    #[serde(skip)]
    pub wall_s: f64,
    /// Steps co-simulated outside the runs of `runs`: stopped trials completed, a reference's run up to its
    /// checkpoints (`timings.json`).
    #[serde(skip)]
    pub other_steps: usize,
    /// Steps of the initial run's program (`timings.json`: the unit of its work ratio).
    #[serde(skip)]
    pub program_steps: usize,
    /// Feedrate stage details, once it ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub feedrate: Option<FeedrateReport>,
    /// Window-size study, when more than one window was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub window_study: Option<Vec<WindowStudyRow>>,
}

impl Summary {
    /// Write the summary as pretty-printed JSON to `path` (its folder created).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        write_file(path, &text)
    }

    /// `timings.json`: the wall times kept out of `summary.json` — the total so far (`wall_s`) and each
    /// co-simulation's (`runs`: stage, iteration, `wall_s`, in the order of `summary.json`'s `runs`) — and the
    /// steps co-simulated (`steps_run`, each run's and in all, and `work_ratio`: in runs of the program).
    pub fn timings_json(&self) -> std::io::Result<String> {
        #[derive(Serialize)]
        struct RunTiming {
            stage: Stage,
            iteration: usize,
            wall_s: f64,
            steps_run: usize,
        }
        #[derive(Serialize)]
        struct Timings {
            wall_s: f64,
            /// The optimiser's peak resident memory so far (MB, Linux `VmHWM`; absent elsewhere).
            #[serde(skip_serializing_if = "Option::is_none")]
            peak_rss_mb: Option<f64>,
            /// Every step co-simulated so far (the runs', completions and references' included) …
            steps_run: usize,
            /// … over the steps of one run of the program: the workflow's work in co-simulations, a
            /// measure that does not depend on the machine's load.
            work_ratio: f64,
            runs: Vec<RunTiming>,
        }
        let steps_run = self.runs.iter().map(|r| r.steps_run).sum::<usize>() + self.other_steps;
        let t = Timings {
            wall_s: self.wall_s,
            peak_rss_mb: peak_rss_mb(),
            steps_run,
            work_ratio: steps_run as f64 / self.program_steps.max(1) as f64,
            runs: self
                .runs
                .iter()
                .map(|r| RunTiming {
                    stage: r.stage,
                    iteration: r.iteration,
                    wall_s: r.wall_s,
                    steps_run: r.steps_run,
                })
                .collect(),
        };
        serde_json::to_string_pretty(&t).map_err(std::io::Error::other)
    }
}

/// Terminal table of the window-size study (one row per moving-average window), empty without a study.
pub fn window_study_table(s: &Summary) -> String {
    let Some(rows) = &s.window_study else {
        return String::new();
    };
    let mut t = format!(
        "{:<12} {:>9} {:>12} {:>18} {:>10} {:>10}\n",
        "window (ms)", "sections", "cord (µm)", "accumulated (mm²)", "< thr (%)", "cycle (s)"
    );
    for r in rows {
        t.push_str(&format!(
            "{:<12} {:>9} {:>12.1} {:>18.5} {:>10.1} {:>10.3}\n",
            r.window_ms,
            r.sections,
            r.cord_error_um,
            r.accumulated_error_mm2,
            r.share_below_threshold * 100.0,
            r.cycle_time_s
        ));
    }
    t
}

/// Terminal table of the stages (paper Table 2 style).
pub fn stages_table(s: &Summary) -> String {
    let mut t = String::new();
    t.push_str(&format!(
        "{:<12} {:>12} {:>16} {:>10} {:>12} {:>10}\n",
        "stage", "cord (µm)", "accumulated (mm²)", "RMS (µm)", "< thr (%)", "cycle (s)"
    ));
    for stage in Stage::ALL {
        let name = stage.name();
        if let Some(m) = s.stages.get(name) {
            t.push_str(&format!(
                "{:<12} {:>12.1} {:>16.5} {:>10.1} {:>12.1} {:>10.3}\n",
                name,
                m.cord_error_um,
                m.accumulated_error_mm2,
                m.rms_error_um,
                m.share_below_threshold * 100.0,
                m.cycle_time_s
            ));
        }
    }
    for stage in Stage::ALL {
        if let Some(st) = s.statuses.get(stage.name()) {
            t.push_str(&format!(
                "{}: {} — {}\n",
                stage.name(),
                st.status,
                st.reason
            ));
        }
    }
    t.push_str(&sections_table(s));
    let g = &s.gains;
    let pct = |v: Option<f64>| {
        v.map(|x| format!("{:.2} %", x * 100.0))
            .unwrap_or_else(|| "—".into())
    };
    t.push_str(&format!(
        "gains (Table 2)  cord vs initial {}, vs compensated {}; accumulated vs initial {}, vs compensated {}\n",
        pct(g.cord_vs_initial),
        pct(g.cord_vs_compensated),
        pct(g.acc_vs_initial),
        pct(g.acc_vs_compensated)
    ));
    t.push_str(&format!(
        "co-simulations {}, wall time {:.1} s\n",
        s.co_simulations, s.wall_s
    ));
    t
}

/// Terminal table of the cutting sections of the last stage (one row per machining pass with material, its
/// program lines — and N numbers where the program has them —, s-range and figures), empty for a single-pass
/// job; air passes are listed after it.
pub fn sections_table(s: &Summary) -> String {
    let last = Stage::ALL
        .iter()
        .rev()
        .find_map(|st| s.stages.get(st.name()).map(|m| (st.name(), m)));
    let Some((name, m)) = last else {
        return String::new();
    };
    let mut t = String::new();
    if m.sections.len() > 1 {
        t.push_str(&section_rows(name, &m.sections));
    }
    for a in &s.air_passes {
        t.push_str(&format!(
            "  air pass: lines {}–{} cut no material in the initial run (not a section)\n",
            a[0], a[1]
        ));
    }
    t
}

/// The rows of [`sections_table`] for the sections of stage `name`: lines, N numbers (a column only where the
/// program numbers its blocks, "—" for a block without one), s-range and figures.
fn section_rows(name: &str, sections: &[SectionMetrics]) -> String {
    let numbered = sections.iter().any(|x| x.n.iter().any(Option::is_some));
    let n_label = |n: Option<u32>| n.map_or_else(|| "—".to_string(), |n| format!("N{n}"));
    let n_col = |x: &SectionMetrics| match numbered {
        true => format!(
            " {:<14}",
            format!("{}–{}", n_label(x.n[0]), n_label(x.n[1]))
        ),
        false => String::new(),
    };
    let mut t = format!(
        "sections ({name}): {:<14}{} {:>20} {:>12} {:>18} {:>9}\n",
        "lines",
        if numbered {
            format!(" {:<14}", "N")
        } else {
            String::new()
        },
        "s (mm)",
        "cord (µm)",
        "accumulated (mm²)",
        "stations"
    );
    for (k, x) in sections.iter().enumerate() {
        t.push_str(&format!(
            "  #{:<16} {:<14}{} {:>20} {:>12.1} {:>18.5} {:>9}\n",
            k + 1,
            format!("{}–{}", x.lines[0], x.lines[1]),
            n_col(x),
            format!("{:.1} – {:.1}", x.s_mm[0], x.s_mm[1]),
            x.cord_error_um,
            x.accumulated_error_mm2,
            x.stations
        ));
    }
    t
}

/// This process's peak resident set size (MB): `VmHWM` of `/proc/self/status` (Linux).
pub fn peak_rss_mb() -> Option<f64> {
    proc_status_mb("VmHWM:")
}

/// This process's resident set size now (MB): `VmRSS` of `/proc/self/status` (Linux).
pub fn rss_mb() -> Option<f64> {
    proc_status_mb("VmRSS:")
}

fn proc_status_mb(key: &str) -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(key))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section(lines: [usize; 2], n: [Option<u32>; 2]) -> SectionMetrics {
        SectionMetrics {
            lines,
            n,
            s_mm: [5.1, 49.9],
            cord_error_um: 64.2,
            accumulated_error_mm2: 0.9,
            stations: 449,
        }
    }

    #[test]
    fn section_rows_show_n_numbers_only_for_a_numbered_program() {
        let t = section_rows(
            "initial",
            &[
                section([17, 18], [Some(65), Some(70)]),
                section([29, 31], [Some(115), None]),
            ],
        );
        let rows: Vec<&str> = t.lines().collect();
        assert_eq!(rows.len(), 3, "{t}");
        assert!(rows[0].contains(" N ") && rows[0].contains("lines"), "{t}");
        assert!(
            rows[1].contains("17–18") && rows[1].contains("N65–N70"),
            "{t}"
        );
        assert!(
            rows[2].contains("29–31") && rows[2].contains("N115–—"),
            "{t}"
        );
        let plain = section_rows(
            "initial",
            &[section([3, 4], [None, None]), section([8, 9], [None, None])],
        );
        assert!(!plain.contains('N') && !plain.contains('—'), "{plain}");
        assert!(plain.lines().nth(1).unwrap().contains("3–4"), "{plain}");
    }

    /// The typed report writes exactly what the `serde_json::Value` it replaced wrote: same keys, same order,
    /// same numbers (NaN as null), in `summary.json`'s pretty form.
    #[test]
    fn feedrate_report_writes_as_the_value_it_replaced() {
        let reports = [
            FeedrateReport {
                at_nominal_feed: Some((0.037506948532096344, 23.139813829699005)),
                evaluations: vec![
                    (vec![37.5, 41.25], Some(0.0375), 23.1),
                    (vec![18.75, 56.25], None, f64::NAN),
                ],
                infeasible: 1,
                levels_mm_s: vec![37.5, 41.25],
                sections: vec![(4.1, 9.75, 31.8), (12.0, 18.0, 12.5)],
                stop: "MaxEvaluations after 4 evaluations".into(),
            },
            FeedrateReport {
                at_nominal_feed: None,
                evaluations: Vec::new(),
                infeasible: 0,
                levels_mm_s: Vec::new(),
                sections: Vec::new(),
                stop: "no troubled area: the moving-averaged error stays below the threshold"
                    .into(),
            },
        ];
        for r in &reports {
            let typed = serde_json::to_string_pretty(r).unwrap();
            let value = serde_json::to_string_pretty(&serde_json::to_value(r).unwrap()).unwrap();
            assert_eq!(typed, value);
        }
    }
}
