//! `robot-proc export`: the corrected commanded trajectory (`corrected_setpoints.csv`) as a robot program
//! (`robot_proc::export`): `joints.csv` (every setpoint by the TX200's IK, followed continuously from the
//! job's reference configuration, with Stäubli's configuration flags), `corrected.val3` (a VAL3
//! application in readable form: data `fJob`, `tTool`, `mDesc[]`, `jStart`, `pPoint[]`, then `start()`) and
//! `corrected.mod` (an ABB RAPID module, `robot_proc::export_rapid`); `--language` picks the programs.
//!
//! `corrected.val3`, line by line (the README's "A robot program"): `frame NAME = {x, y, z, rx, ry, rz}`,
//! `tool NAME = {…}`, `mdesc NAME = {field value, …}`, `joint NAME = {q1, …, q6}`,
//! `pointRx pPoint[k] = {x, y, z, rx, ry, rz} {shoulder, elbow, wrist}`, `//` comments, then the program between
//! `begin` and `end` (`movej`, `movel(pPoint[k], tTool, mDesc[m])`, `waitEndMove()`).

use std::path::PathBuf;

use clap::Args;
use ipc_types::csv::setpoint_rows;
use ipc_types::exit_code;
use job::{pose_from_wire, Job};
use robot_proc::export::{
    val3_decimation, val3_text, write_joint_header, write_joint_rows, Config, Decimation,
    ExportStep, Val3Settings,
};
use robot_proc::export_rapid::{rapid_decimation, rapid_text, RapidSettings, ToolLoad};
use robot_proc::flexible::model::TX200_TOML;
use robot_proc::flexible::params::parse_model_file;
use robot_proc::kinematics::NUM_JOINTS;
use robot_proc::setup::kinematics_from_job;

/// Robot languages `robot-proc export` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Language {
    /// Stäubli VAL3 (`corrected.val3`).
    Val3,
    /// ABB RAPID (`corrected.mod`).
    Rapid,
    /// Both.
    All,
}

/// Options of `robot-proc export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// Job file (TOML): robot placement (robot.base_*), tool (robot.tool_offset_mm) and the reference
    /// configuration the IK starts from.
    #[arg(long)]
    pub job: PathBuf,
    /// Commanded setpoints (CSV of `optimiser-proc`, e.g. results/corrected_setpoints.csv).
    #[arg(long)]
    pub setpoints: PathBuf,
    /// Folder to write joints.csv, corrected.val3 and corrected.mod into (created).
    #[arg(long)]
    pub out: PathBuf,
    /// Path tolerance of the robot programs (µm): half for the decimation, half for the blending.
    #[arg(long, default_value_t = 5.0)]
    pub tolerance_um: f64,
    /// Orientation tolerance between the VAL3 / RAPID points (deg).
    #[arg(long, default_value_t = 0.01)]
    pub angle_tolerance_deg: f64,
    /// Robot program(s) to write beside joints.csv: val3 (corrected.val3), rapid (corrected.mod) or all.
    #[arg(long, value_enum, default_value_t = Language::All)]
    pub language: Language,
    /// Setpoints held at once (≥ 2): the programs are decimated window by window, each window's last setpoint
    /// a point of the programs; a program of at most this many setpoints is decimated as a whole.
    #[arg(long, default_value_t = robot_proc::export::WINDOW_STEPS)]
    pub window_steps: usize,
}

fn bad(msg: impl std::fmt::Display) -> i32 {
    eprintln!("robot-proc: error: {msg}");
    exit_code::BAD_INPUT
}

/// Run `robot-proc export`.
pub fn run(a: &ExportArgs) -> i32 {
    for (name, v) in [
        ("--tolerance-um", a.tolerance_um),
        ("--angle-tolerance-deg", a.angle_tolerance_deg),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return bad(format!("{name} = {v} is invalid: a positive number"));
        }
    }
    if a.window_steps < 2 {
        return bad(format!(
            "--window-steps = {} is invalid: a whole number ≥ 2",
            a.window_steps
        ));
    }
    let (job, _src) = match Job::load(&a.job) {
        Ok(j) => j,
        Err(e) => return bad(e),
    };
    let file = a.setpoints.display().to_string();
    // Read row by row: a long program's setpoint file is gigabytes.
    let reader = match std::fs::File::open(&a.setpoints) {
        Ok(f) => std::io::BufReader::with_capacity(1 << 16, f),
        Err(e) => return bad(format!("cannot read {file}: {e}")),
    };
    let rows = match setpoint_rows(&file, reader) {
        Ok(r) => r,
        Err(e) => return bad(e),
    };
    let kin = kinematics_from_job(&job);
    let set = Val3Settings {
        tolerance: a.tolerance_um * 1e-6,
        angle_tolerance: a.angle_tolerance_deg.to_radians(),
        // File names only: the program's text does not depend on where the results folder is (results are
        // byte-identical across reruns into other folders).
        source: format!(
            "{} (job {})",
            name_of(std::path::Path::new(&file)),
            name_of(&a.job)
        ),
        ..Val3Settings::default()
    };
    let rset = if a.language == Language::Val3 {
        None
    } else {
        match parse_model_file(TX200_TOML, "models/tx200.toml") {
            Ok(m) => Some(RapidSettings {
                tolerance: set.tolerance,
                angle_tolerance: set.angle_tolerance,
                approach_speed: 0.05,
                load: ToolLoad {
                    mass: m.payload.mass_kg,
                    com: m.payload.com_mm.map(|x| x * 1e-3),
                    inertia: m.payload.inertia_kg_m2,
                },
                source: set.source.clone(),
            }),
            Err(e) => {
                eprintln!("robot-proc: error: {e}");
                return exit_code::RUN_FAILED;
            }
        }
    };
    if let Err(e) = std::fs::create_dir_all(&a.out) {
        eprintln!("robot-proc: error: cannot create {}: {e}", a.out.display());
        return exit_code::RUN_FAILED;
    }
    // joints.csv is written as the windows go, under a temporary name: a failed export leaves no robot file.
    let joints = a.out.join("joints.csv");
    let partial = a.out.join("joints.csv.partial");
    let mut val3 = (a.language != Language::Rapid).then(|| val3_decimation(&set));
    let mut rapid = rset.as_ref().map(rapid_decimation);
    let streamed = stream(
        &kin,
        rows,
        &partial,
        a.window_steps,
        &job.reference_configuration(),
        |first, steps, q| {
            for d in val3.iter_mut().chain(rapid.iter_mut()) {
                d.push(first, steps, q);
            }
        },
    );
    let fail = |code: i32| {
        let _ = std::fs::remove_file(&partial);
        code
    };
    match streamed {
        Ok(0) => return fail(bad(format!("{file}:2: no setpoint"))),
        Ok(_) => {}
        Err(Failure::Input(msg)) => return fail(bad(msg)),
        Err(Failure::Unreached { line, t, err }) => {
            return fail(bad(format!(
                "{file}:{line}: setpoint at t = {t} s is not reached following the path from the job's robot.reference_configuration_deg ({}): {err}",
                a.job.display()
            )))
        }
        Err(Failure::Write(e)) => {
            eprintln!("robot-proc: error: cannot write {}: {e}", partial.display());
            return fail(exit_code::RUN_FAILED);
        }
    }
    let changes = |lang: &str, line: usize, from: Config, to: Config| {
        fail(bad(format!(
            "{file}:{line}: the robot's configuration changes from {{{from}}} to {{{to}}} along the path (a {lang} linear move cannot change it): choose robot.reference_configuration_deg in {} or the placement so that it does not",
            a.job.display()
        )))
    };
    let line_of = |d: &Decimation, step: usize| {
        d.kept
            .iter()
            .find(|p| p.index == step)
            .map_or(step + 2, |p| p.step.line)
    };
    let mut files = Vec::new();
    let mut said = Vec::new();
    let mut steps = 0;
    if let Some(d) = &val3 {
        let prog = match val3_text(&kin, d, &set) {
            Ok(p) => p,
            Err(c) => return changes("VAL3", line_of(d, c.step), c.from, c.to),
        };
        said.push(format!(
            "{} VAL3 points (largest distance to the polyline {:.3} µm)",
            prog.kept.len(),
            prog.deviation * 1e6
        ));
        files.push(("corrected.val3", prog.text));
        steps = d.steps;
    }
    if let (Some(d), Some(rset)) = (&rapid, &rset) {
        let prog = match rapid_text(&kin, d, rset) {
            Ok(p) => p,
            Err(c) => return changes("RAPID", line_of(d, c.step), c.from, c.to),
        };
        said.push(format!(
            "{} RAPID points (largest distance to the polyline {:.3} µm)",
            prog.kept.len(),
            prog.deviation * 1e6
        ));
        files.push(("corrected.mod", prog.text));
        steps = d.steps;
    }
    for (name, body) in files {
        let p = a.out.join(name);
        if let Err(e) = std::fs::write(&p, body) {
            eprintln!("robot-proc: error: cannot write {}: {e}", p.display());
            return fail(exit_code::RUN_FAILED);
        }
    }
    if let Err(e) = std::fs::rename(&partial, &joints) {
        eprintln!("robot-proc: error: cannot write {}: {e}", joints.display());
        return fail(exit_code::RUN_FAILED);
    }
    eprintln!(
        "robot-proc export: {steps} setpoints → {}, {}",
        said.join(", "),
        a.out.display()
    );
    exit_code::OK
}

/// Why [`stream`] stopped.
enum Failure {
    /// A setpoint row that does not read (located).
    Input(String),
    /// A setpoint the IK does not reach from the one before.
    Unreached {
        line: usize,
        t: f64,
        err: robot_proc::error::RobotError,
    },
    /// joints.csv cannot be written.
    Write(std::io::Error),
}

/// Read the setpoints `rows` in windows of at most `window` steps (consecutive windows sharing one step), solve
/// each window's IK continuing from the window before (the first from `q_ref`), write its rows of joints.csv to
/// `path`, and hand it to `each(first, steps, q)` (`steps[0]` is program step `first`). Holds one window.
/// Returns the number of setpoints.
fn stream(
    kin: &robot_proc::kinematics::Kinematics,
    rows: impl Iterator<Item = Result<(usize, ipc_types::messages::Setpoint), ipc_types::csv::CsvError>>,
    path: &std::path::Path,
    window: usize,
    q_ref: &[f64; NUM_JOINTS],
    mut each: impl FnMut(usize, &[ExportStep], &[[f64; NUM_JOINTS]]),
) -> Result<usize, Failure> {
    let f = std::fs::File::create(path).map_err(Failure::Write)?;
    let mut w = std::io::BufWriter::with_capacity(1 << 16, f);
    write_joint_header(&mut w).map_err(Failure::Write)?;
    let window = window.max(2);
    let mut steps: Vec<ExportStep> = Vec::with_capacity(window);
    let mut q: Vec<[f64; NUM_JOINTS]> = Vec::with_capacity(window);
    let (mut first, mut total, mut last) = (0, 0, *q_ref);
    let mut flush = |steps: &mut Vec<ExportStep>,
                     q: &mut Vec<[f64; NUM_JOINTS]>,
                     first: &mut usize,
                     end: bool|
     -> Result<(), Failure> {
        let solved = q.len();
        for s in &steps[solved..] {
            last = kin
                .ik_nearest(&s.pose, &last)
                .map_err(|err| Failure::Unreached {
                    line: s.line,
                    t: s.t,
                    err,
                })?;
            q.push(last);
        }
        write_joint_rows(&mut w, kin, &steps[solved..], &q[solved..]).map_err(Failure::Write)?;
        // (A window of only the step it shares with the one before adds nothing: `Decimation::push`.)
        each(*first, steps, q);
        if !end {
            // The window's last step is the next window's first.
            let n = steps.len() - 1;
            steps.drain(..n);
            q.drain(..n);
            *first += n;
        }
        Ok(())
    };
    for r in rows {
        let (line, s) = r.map_err(|e| Failure::Input(e.to_string()))?;
        steps.push(ExportStep {
            t: s.header.time,
            pose: pose_from_wire(&s.position, &s.orientation),
            feed: s.feed,
            machine: (s.machine.tool, s.machine.spindle, s.machine.spindle_speed),
            line,
        });
        total += 1;
        if steps.len() == window {
            flush(&mut steps, &mut q, &mut first, false)?;
        }
    }
    if total > 0 {
        flush(&mut steps, &mut q, &mut first, true)?;
    }
    std::io::Write::flush(&mut w).map_err(Failure::Write)?;
    Ok(total)
}

/// The file name of a path (the path itself when it has none).
fn name_of(p: &std::path::Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}
