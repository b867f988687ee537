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
    follow_ik, val3_program, write_joint_csv, Config, ExportStep, Val3Settings,
};
use robot_proc::export_rapid::{rapid_program, RapidSettings, ToolLoad};
use robot_proc::flexible::model::TX200_TOML;
use robot_proc::flexible::params::parse_model_file;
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
    let mut steps: Vec<ExportStep> = Vec::new();
    for r in rows {
        let (line, s) = match r {
            Ok(x) => x,
            Err(e) => return bad(e),
        };
        steps.push(ExportStep {
            t: s.header.time,
            pose: pose_from_wire(&s.position, &s.orientation),
            feed: s.feed,
            machine: (s.machine.tool, s.machine.spindle, s.machine.spindle_speed),
            line,
        });
    }
    if steps.is_empty() {
        return bad(format!("{file}:2: no setpoint"));
    }
    let kin = kinematics_from_job(&job);
    let poses: Vec<_> = steps.iter().map(|s| s.pose).collect();
    let q = follow_ik(&kin, &poses, &job.reference_configuration());
    drop(poses);
    let q = match q {
        Ok(q) => q,
        Err((i, e)) => {
            return bad(format!(
                "{file}:{}: setpoint at t = {} s is not reached following the path from the job's robot.reference_configuration_deg ({}): {e}",
                steps[i].line,
                steps[i].t,
                a.job.display()
            ))
        }
    };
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
    let changes = |lang: &str, step: usize, from: Config, to: Config| {
        bad(format!(
            "{file}:{}: the robot's configuration changes from {{{from}}} to {{{to}}} along the path (a {lang} linear move cannot change it): choose robot.reference_configuration_deg in {} or the placement so that it does not",
            steps[step].line,
            a.job.display()
        ))
    };
    let mut files = Vec::new();
    let mut said = Vec::new();
    if a.language != Language::Rapid {
        let prog = match val3_program(&kin, &steps, &q, &set) {
            Ok(p) => p,
            Err(c) => return changes("VAL3", c.step, c.from, c.to),
        };
        said.push(format!(
            "{} VAL3 points (largest distance to the polyline {:.3} µm)",
            prog.kept.len(),
            prog.deviation * 1e6
        ));
        files.push(("corrected.val3", prog.text));
    }
    if a.language != Language::Val3 {
        let load = match parse_model_file(TX200_TOML, "models/tx200.toml") {
            Ok(m) => ToolLoad {
                mass: m.payload.mass_kg,
                com: m.payload.com_mm.map(|x| x * 1e-3),
                inertia: m.payload.inertia_kg_m2,
            },
            Err(e) => {
                eprintln!("robot-proc: error: {e}");
                return exit_code::RUN_FAILED;
            }
        };
        let rset = RapidSettings {
            tolerance: set.tolerance,
            angle_tolerance: set.angle_tolerance,
            approach_speed: 0.05,
            load,
            source: set.source.clone(),
        };
        let prog = match rapid_program(&kin, &steps, &q, &rset) {
            Ok(p) => p,
            Err(c) => return changes("RAPID", c.step, c.from, c.to),
        };
        said.push(format!(
            "{} RAPID points (largest distance to the polyline {:.3} µm)",
            prog.kept.len(),
            prog.deviation * 1e6
        ));
        files.push(("corrected.mod", prog.text));
    }
    if let Err(e) = std::fs::create_dir_all(&a.out) {
        eprintln!("robot-proc: error: cannot create {}: {e}", a.out.display());
        return exit_code::RUN_FAILED;
    }
    let p = a.out.join("joints.csv");
    let written = std::fs::File::create(&p).and_then(|f| {
        let mut w = std::io::BufWriter::with_capacity(1 << 16, f);
        write_joint_csv(&mut w, &kin, &steps, &q)?;
        std::io::Write::flush(&mut w)
    });
    if let Err(e) = written {
        eprintln!("robot-proc: error: cannot write {}: {e}", p.display());
        return exit_code::RUN_FAILED;
    }
    for (name, body) in files {
        let p = a.out.join(name);
        if let Err(e) = std::fs::write(&p, body) {
            eprintln!("robot-proc: error: cannot write {}: {e}", p.display());
            return exit_code::RUN_FAILED;
        }
    }
    eprintln!(
        "robot-proc export: {} setpoints → {}, {}",
        steps.len(),
        said.join(", "),
        a.out.display()
    );
    exit_code::OK
}

/// The file name of a path (the path itself when it has none).
fn name_of(p: &std::path::Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}
