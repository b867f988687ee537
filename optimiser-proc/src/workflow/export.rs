//! Export of the corrected program — the result of the paper's offline correction (Fig. 1, "corrected
//! trajectory" sent to the robot): the path of the last stage with its compensated node positions and the
//! feedrate stage's speed levels (path compensation plus the feedrate update of §2.2), as G-code
//! (`corrected.nc`, [`crate::outputs::gcode`]: the original program with its feed moves rewritten) and as the
//! commanded TCP pose at every time step (`corrected_setpoints.csv`).

use ipc_types::Transport;
use job::Stage;

use super::{io_err, Simulated, StageError, Workflow};
use crate::outputs::gcode::ProgramExport;

/// Distance of the clearance points of a straight-path job back along the tool axis (m).
const CLEARANCE: f64 = 5e-3;

/// Chord tolerance of the rewritten feed moves (m): with the coordinates' rounding (0.1 µm in mm, 0.025 µm
/// in inch, at most 0.09 µm in space) every chord stays within 1 µm of the corrected path.
pub const CHORD_TOLERANCE: f64 = 0.8e-6;

/// Write the setpoints of `traj` at `dt` to `path` (`ipc_types::csv` setpoint columns), generated row by row.
fn write_setpoints(
    path: &std::path::Path,
    traj: &trajectory::Trajectory,
    dt: f64,
) -> std::io::Result<()> {
    use std::io::Write as _;
    let rows = crate::plan::stream(traj, dt).map_err(std::io::Error::other)?;
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "{}", ipc_types::csv::SETPOINT_COLUMNS)?;
    let mut line = String::with_capacity(512);
    for (sp, _) in rows {
        ipc_types::csv::write_line(&mut w, &mut line, |l| {
            ipc_types::csv::push_setpoint_row(l, &sp)
        })?;
    }
    w.flush()
}

impl<T: Transport> Workflow<'_, T> {
    /// The comment header of `corrected.nc`: what produced it (version, job, stage) and the tool.
    fn export_header(&self, stage: Stage) -> Vec<String> {
        let j = self.job;
        let mut h = vec![
            format!(
                "CORRECTED BY optimiser-proc {} - JOB {} - STAGE {stage}",
                env!("CARGO_PKG_VERSION"),
                self.summary.job
            ),
            format!(
                "FEED MOVES REWRITTEN AS G1 CHORDS WITHIN {:.1} UM OF THE CORRECTED PATH, OTHER LINES AS IN THE ORIGINAL",
                CHORD_TOLERANCE * 1e6 + 0.2
            ),
        ];
        let tool = |n: Option<u32>, d: f64, z: usize, helix: f64| {
            format!(
                "TOOL{} D{d} MM {z} FLUTES HELIX {helix} DEG",
                n.map(|n| format!(" T{n}")).unwrap_or_default()
            )
        };
        if j.tools.is_empty() {
            h.push(tool(None, j.tool.diameter_mm, j.flutes(), j.tool.helix_deg));
        }
        for t in &j.tools {
            h.push(tool(
                Some(t.number),
                t.diameter_mm,
                t.pitch_deg.len(),
                t.helix_deg,
            ));
        }
        h
    }

    /// Export the corrected program of the final stage `stage` — what goes to the robot:
    /// - `corrected.nc`: for a job given as a G-code program, that program with its feed moves rewritten as G1
    ///   chords of the corrected path within [`CHORD_TOLERANCE`] and the feedrate stage's F levels, every other
    ///   line as written (program frame and units: [`crate::outputs::gcode`]); for a straight-path job, the
    ///   pass in the job's world frame (mm), approached and left by rapids along the tool axis 5 mm above its
    ///   corrected ends.
    /// - `corrected_setpoints.csv`: the commanded TCP pose at every time step (world frame, `ipc_types::csv`
    ///   setpoint columns).
    /// - `final_tcp.csv`: the actual TCP state of every step of that stage's run (`ipc_types::csv` TCP columns,
    ///   world frame): the launcher cuts the machined part along it (`cutter-proc standalone --stl`).
    pub fn export(&mut self, stage: Stage, sim: &Simulated) -> Result<(), StageError> {
        let traj = &sim.trajectory;
        let setpoints = self.out.join("corrected_setpoints.csv");
        let dt = self.job.dt();
        // (The peers wait: the setpoints, the longest file, are written on a thread of their own while this one
        // writes the program and the report.)
        let (job, threshold) = (self.job, self.params.metrics.threshold_m);
        let (written, rest) = std::thread::scope(|sc| {
            let written = sc.spawn(|| write_setpoints(&setpoints, traj, dt));
            // (The report's figures of the final run read it back while the stages' figures are drawn.)
            let run = sc.spawn(|| report_run(sim, job, threshold));
            let rest = self.export_program(stage, sim).and_then(|()| {
                tracing::debug!("corrected program written");
                // (The report inlines the figures.)
                self.finish_figures()?;
                let run = run
                    .join()
                    .unwrap_or_else(|e| std::panic::resume_unwind(e))?;
                self.write_report(run)?;
                tracing::debug!("report written");
                Ok(())
            });
            let written = written
                .join()
                .unwrap_or_else(|e| std::panic::resume_unwind(e));
            (written, rest)
        });
        written.map_err(|e| io_err(&setpoints, e))?;
        self.wrote(&[&setpoints]);
        tracing::debug!("corrected setpoints written");
        rest
    }

    /// `corrected.nc` and `final_tcp.csv` of [`Self::export`].
    fn export_program(&mut self, stage: Stage, sim: &Simulated) -> Result<(), StageError> {
        let traj = &sim.trajectory;
        let header = self.export_header(stage);
        let text = match &self.job.program {
            Some(program) => {
                let file = std::path::Path::new(&program.file);
                let source = std::fs::read_to_string(file).map_err(|e| io_err(file, e))?;
                crate::outputs::gcode::corrected_program(&ProgramExport {
                    source: &source,
                    program,
                    trajectory: traj,
                    header: &header,
                    tolerance: CHORD_TOLERANCE,
                })
                .map_err(|e| io_err(file, e))?
                .text
            }
            None => {
                crate::outputs::gcode::straight_program(
                    traj,
                    &header,
                    self.job.feed_rate(),
                    self.job.tool_axis().into(),
                    CLEARANCE,
                    CHORD_TOLERANCE,
                )
                .0
            }
        };
        self.write_out("corrected.nc", &text)?;
        let p = self.out.join("final_tcp.csv");
        crate::record::RunFiles::keep_as(&sim.files.tcp_csv, &p).map_err(|e| io_err(&p, e))?;
        self.wrote(&[&p]);
        Ok(())
    }

    /// `report.html` ([`crate::outputs::report`]): the summary so far, the error per program line and the
    /// figures of the final stage's run (`run`, [`report_run`]), the plotters figures of the results folder
    /// inlined before them.
    fn write_report(&mut self, run: ReportRun) -> Result<(), StageError> {
        use crate::outputs::report::{report_html, Figure};
        let value = serde_json::to_value(&self.summary)
            .map_err(|e| io_err(&self.out.join("report.html"), e))?;
        let mut figures = Vec::new();
        for (stem, title) in crate::outputs::report::PLOTTED {
            let p = self.out.join(format!("{stem}.svg"));
            let svg = std::fs::read_to_string(&p).map_err(|e| io_err(&p, e))?;
            figures.push(Figure {
                title: title.into(),
                svg,
            });
        }
        figures.extend(run.figures);
        let html = report_html(&value, &run.lines, &figures);
        self.write_out("report.html", &html)
    }
}

/// What the report shows of the final stage's run: its figures (milling force over time, the toolpath coloured by
/// the error, the largest error per program line) and the rows of its error per program line.
struct ReportRun {
    figures: Vec<crate::outputs::report::Figure>,
    lines: Vec<crate::outputs::report::LineRow>,
}

/// [`ReportRun`] of `sim`, read back from its run CSV (at most [`super::MAX_READ_ROWS`] rows); `threshold_m`:
/// the error threshold, the least top of the toolpath's colour scale.
fn report_run(sim: &Simulated, job: &job::Job, threshold_m: f64) -> Result<ReportRun, StageError> {
    use crate::outputs::report::{line_chart, toolpath_chart, Figure};
    let recs = &crate::record::read_run_csv(&sim.files.run_csv, super::MAX_READ_ROWS)
        .map_err(|e| io_err(&sim.files.run_csv, e))?;
    let mut figures = Vec::new();
    let force = |k: usize| -> Vec<(f64, f64)> {
        recs.iter()
            .map(|r| (r.t, if k < 3 { r.force[k] } else { r.force.norm() }))
            .collect()
    };
    figures.push(Figure {
        title: "Milling force over time (final stage)".into(),
        svg: line_chart(
            "t (s)",
            "force (N)",
            &[
                ("fx_n", "#1f77b4", force(0)),
                ("fy_n", "#ff7f0e", force(1)),
                ("fz_n", "#2ca02c", force(2)),
                ("|f|_n", "#000000", force(3)),
            ],
        ),
    });
    let cut: Vec<(f64, f64, f64)> = recs
        .iter()
        .filter(|r| r.in_cut)
        .map(|r| (r.actual.x * 1e3, r.actual.y * 1e3, r.error().norm() * 1e6))
        .collect();
    let max_um = cut.iter().map(|p| p.2).fold(threshold_m * 1e6, f64::max);
    figures.push(Figure {
        title: "Toolpath in XY coloured by the error (final stage, in cut)".into(),
        svg: toolpath_chart(&cut, max_um),
    });
    // Error per program line: the largest in-cut |e| over each feed block's span. (The records are in the
    // order of s, which a run only advances: each span is found by bisection, not by a pass over the run.)
    let program = job.program.as_ref();
    let sorted = recs.is_sorted_by(|a, b| a.s <= b.s);
    let mut lines = Vec::new();
    for b in sim
        .trajectory
        .path
        .block_spans()
        .iter()
        .filter(|b| !b.rapid)
    {
        let span = if sorted {
            let lo = recs.partition_point(|r| r.s < b.s_start);
            let hi = recs.partition_point(|r| r.s <= b.s_end);
            &recs[lo..hi.max(lo)]
        } else {
            &recs[..]
        };
        let e = span
            .iter()
            .filter(|r| r.in_cut && r.s >= b.s_start && r.s <= b.s_end)
            .map(|r| r.error().norm())
            .fold(f64::NAN, f64::max);
        if e.is_finite() {
            lines.push((
                b.line,
                program.and_then(|p| p.sequence_number(b.line)),
                b.s_start * 1e3,
                b.s_end * 1e3,
                e * 1e6,
            ));
        }
    }
    figures.push(Figure {
        title: "Largest error per program line (final stage)".into(),
        svg: line_chart(
            "program line",
            "max |e| (µm)",
            &[(
                "max_error_um",
                "#d62728",
                lines.iter().map(|l| (l.0 as f64, l.4)).collect(),
            )],
        ),
    });
    Ok(ReportRun { figures, lines })
}
