//! The job shared by every process of a co-simulation: tool, cutting conditions, stock, robot placement, path,
//! simulation step, compensation settings. Each process reads the same job file and takes its part, so a
//! swapped-in process needs only this crate and the contract (`ipc-types`).
//!
//! Units at the file boundary are the shop-floor ones written in each key's name (mm, deg, rpm, MPa, N/mm, s);
//! [`Job`] accessors convert to SI once. Unknown keys, missing fields, wrong types and out-of-range values are
//! errors naming the file, the line and the key (exit code 2 in the binaries).
//!
//! A [`Job`] is built whole at load time ([`Job::load`], [`Job::parse`]): the file is validated and its G-code
//! program (`path.program`, relative to the job file's folder; ISO 6983 subset, `trajectory::gcode`) is read
//! and parsed, so that every process sees the same path and a G-code error is bad input too, located in the
//! program file. What a job means physically — where its path reaches, where its tool meets the stock — is
//! checked by the process that owns the model (the robot, the cutter), not here.
//!
//! Modules: [`source`] (file text, located errors), [`schema`] (the sections as written), `validate` (range
//! checks), [`timestep`] (the time step against the spindle), [`frames`] (one RPY convention, program frame, robot placement), `path` (endpoints, points,
//! nominal trajectory), [`kinds`] (engine, robot model, stage), [`peer`] (what every binary shares at its
//! command line).

pub mod frames;
pub mod kinds;
mod path;
pub mod peer;
pub mod schema;
pub mod source;
pub mod timestep;
mod tools;
mod validate;

use std::path::Path;

pub use frames::{mm3, pose_from_wire, pose_to_wire, tool_orientation};
pub use kinds::{
    CompensationMethod, EdgeForceLength, Engine, GravityCompensation, LineSearch, RobotModel, Stage,
};
pub use path::{BYTES_PER_STEP, MAX_DURATION_S, MAX_STEPS};
pub use schema::{
    CompensationSection, CuttingSection, PathSection, RobotSection, SimulationSection,
    StockSection, ToolEntry, ToolSection,
};
pub use source::{JobError, JobSource};
pub use trajectory::Program;

/// A validated job, with its program read.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    pub simulation: SimulationSection,
    pub tool: ToolSection,
    pub cutting: CuttingSection,
    pub stock: StockSection,
    pub robot: RobotSection,
    pub path: PathSection,
    /// Optional: path compensation settings.
    pub compensation: Option<CompensationSection>,
    /// The parsed `path.program` (program frame, SI); `None` for a straight pass.
    pub program: Option<Program>,
    /// The tool table (`[[tools]]`), validated; empty: the job's `[tool]` is every tool.
    pub tools: Vec<ToolEntry>,
    /// The mesh stock's file (`stock.stl` relative to the job file's folder), checked to exist; `None` for a
    /// box stock. Read and checked (closed mesh) by the cutter.
    pub stock_stl: Option<std::path::PathBuf>,
}

impl Job {
    /// Read, parse and validate a job file. A folder is refused as such ([`JobError::Io`], "is a directory"),
    /// a file that is not UTF-8 text at the line of its first invalid byte ([`JobError::Parse`]).
    pub fn load(path: &Path) -> Result<(Job, JobSource), JobError> {
        let io = |source| JobError::Io {
            path: path.to_path_buf(),
            source,
        };
        if path.is_dir() {
            return Err(io(std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "is a directory, not a job file",
            )));
        }
        let bytes = std::fs::read(path).map_err(io)?;
        let file = path.display().to_string();
        let text = String::from_utf8(bytes).map_err(|e| {
            let bytes = e.as_bytes();
            let at = e.utf8_error().valid_up_to();
            let line_start = bytes[..at]
                .iter()
                .rposition(|b| *b == b'\n')
                .map_or(0, |i| i + 1);
            JobError::Parse {
                file: file.clone(),
                line: bytes[..at].iter().filter(|b| **b == b'\n').count() + 1,
                message: format!(
                    "invalid UTF-8 (byte 0x{:02x} at column {}): a job file is UTF-8 text",
                    bytes[at],
                    at - line_start + 1
                ),
            }
        })?;
        let src = JobSource { file, text };
        let job = Job::parse(&src)?;
        Ok((job, src))
    }

    /// Parse and validate job text; a `path.program` is read and parsed relative to the folder of `src.file`.
    pub fn parse(src: &JobSource) -> Result<Job, JobError> {
        let file: schema::JobFile = toml::from_str(&src.text).map_err(|e| src.toml_error(&e))?;
        file.validate(src)?;
        tools::validate(&file.tools, src)?;
        let program = path::load_program(&file.path, src)?;
        if let Some(p) = &program {
            tools::check_program(&file.tools, p, src)?;
        }
        timestep::check(&file, program.as_ref(), src)?;
        let stock_stl = match &file.stock.stl {
            Some(name) => {
                let dir = Path::new(&src.file).parent().unwrap_or(Path::new(""));
                let p = dir.join(name);
                if !p.is_file() {
                    return Err(JobError::invalid(
                        src,
                        "stock.stl",
                        format!("{name:?}"),
                        format!("a readable STL file ({} is not a file)", p.display()),
                    ));
                }
                Some(p)
            }
            None => None,
        };
        Ok(Job {
            simulation: file.simulation,
            tool: file.tool,
            cutting: file.cutting,
            stock: file.stock,
            robot: file.robot,
            path: file.path,
            compensation: file.compensation,
            program,
            tools: file.tools,
            stock_stl,
        })
    }

    /// Time step (s).
    pub fn dt(&self) -> f64 {
        self.simulation.dt_s
    }

    /// The controller's gravity compensation (`robot.gravity_compensation`, default every setpoint).
    pub fn gravity_compensation(&self) -> GravityCompensation {
        self.robot.gravity_compensation.unwrap_or_default()
    }

    /// What the edge coefficients are per unit of (`cutting.edge_force_length`, default the edge, Eq. 2).
    pub fn edge_force_length(&self) -> EdgeForceLength {
        self.cutting.edge_force_length.unwrap_or_default()
    }

    /// Number of flutes.
    pub fn flutes(&self) -> usize {
        self.tool.pitch_deg.len()
    }

    /// Spindle speed Ω (rad/s).
    pub fn spindle_speed(&self) -> f64 {
        self.cutting.spindle_speed_rpm * 2.0 * std::f64::consts::PI / 60.0
    }

    /// Nominal feed rate v_f = f_z · z · N (m/s).
    pub fn feed_rate(&self) -> f64 {
        self.cutting.feed_per_tooth_mm
            * 1e-3
            * self.flutes() as f64
            * self.cutting.spindle_speed_rpm
            / 60.0
    }
}
