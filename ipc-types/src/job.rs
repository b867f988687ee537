//! The job file (TOML) shared by every process of a co-simulation: tool, cutting conditions, stock, robot
//! placement, path, simulation step. Each process reads the same file and takes its part, so a swapped-in
//! process only needs this schema and the messages.
//!
//! Units at this boundary are the shop-floor ones written in each key's name (mm, deg, rpm, MPa, N/mm, s);
//! [`Job`] accessors convert to SI once. Unknown keys, missing fields, wrong types and out-of-range values are
//! errors naming the file, the line and the key (exit code 2 in the binaries).
//!
//! The path is a straight pass (`path.start_mm`, `path.end_mm`) or a G-code program (`path.program`, relative to
//! the job file's folder) that [`Job::parse`] reads and parses once (`trajectory::gcode`, ISO 6983 subset), so
//! that every process sees the same path and a G-code error is bad input too, located in the program file.

use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::Deserialize;

/// Errors reading a job file.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The file cannot be read.
    #[error("cannot read job file {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// TOML syntax or schema error (unknown key, missing field, wrong type).
    #[error("{file}:{line}: {message}")]
    Parse {
        file: String,
        line: usize,
        message: String,
    },
    /// A value outside its allowed range.
    #[error("{file}:{line}: {key} = {value} is invalid: allowed {allowed}")]
    Invalid {
        file: String,
        line: usize,
        key: String,
        value: String,
        allowed: String,
    },
}

impl JobError {
    /// An out-of-range error located at `key` (dotted path) in the source.
    pub fn invalid(
        src: &JobSource,
        key: &str,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        JobError::Invalid {
            file: src.file.clone(),
            line: src.line_of(key),
            key: key.to_string(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// The text of a job file with what is needed to point at a line.
#[derive(Debug, Clone)]
pub struct JobSource {
    /// File name as given.
    pub file: String,
    /// Full text.
    pub text: String,
}

impl JobSource {
    /// 1-based line of a byte offset.
    pub fn line_at(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())]
            .bytes()
            .filter(|b| *b == b'\n')
            .count()
            + 1
    }

    /// 1-based line where the dotted `key` is defined (its table header if the key is missing, else line 1).
    pub fn line_of(&self, key: &str) -> usize {
        let Ok(doc) = toml_edit::Document::parse(self.text.as_str()) else {
            return 1;
        };
        let mut item: &toml_edit::Item = doc.as_item();
        let mut best: Option<Range<usize>> = None;
        for part in key.split('.') {
            let next = match item {
                toml_edit::Item::Table(t) => t.get(part),
                toml_edit::Item::Value(toml_edit::Value::InlineTable(t)) => {
                    t.get(part).map(|_| &item[part])
                }
                _ => None,
            };
            match next {
                Some(n) => {
                    let span = match n {
                        toml_edit::Item::Table(t) => t.span(),
                        other => other.span(),
                    };
                    // For a key inside a table, prefer the key's own span.
                    if let toml_edit::Item::Table(t) = item {
                        if let Some((k, _)) = t.get_key_value(part) {
                            if let Some(ks) = k.span() {
                                best = Some(ks);
                                item = n;
                                continue;
                            }
                        }
                    }
                    if span.is_some() {
                        best = span;
                    }
                    item = n;
                }
                None => break,
            }
        }
        best.map(|r| self.line_at(r.start)).unwrap_or(1)
    }
}

/// Simulation settings.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    /// Time step dt (s); paper: 1e-4.
    pub dt_s: f64,
}

/// Cutting tool (flat-end mill).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ToolSection {
    /// Diameter (mm).
    pub diameter_mm: f64,
    /// Pitch angles between consecutive flutes (deg); one per flute, summing to 360.
    pub pitch_deg: Vec<f64>,
    /// Helix angle (deg).
    pub helix_deg: f64,
    /// Flute (cutting) length (mm).
    pub flute_length_mm: f64,
}

/// Cutting conditions and force model coefficients (paper Eq. 2).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CuttingSection {
    /// Spindle speed N (rpm).
    pub spindle_speed_rpm: f64,
    /// Feed per tooth f_z (mm/tooth); feed rate = f_z · flutes · N.
    pub feed_per_tooth_mm: f64,
    /// Number of axial tool slices.
    pub axial_slices: usize,
    /// Shear coefficients K_tc, K_rc, K_ac (MPa = N/mm²).
    pub shear_coefficients_mpa: [f64; 3],
    /// Edge coefficients K_te, K_re, K_ae (N/mm).
    pub edge_coefficients_n_per_mm: [f64; 3],
    /// Cutting engine for cutter-proc: "analytic" or "dexel" (default: the binary's default).
    #[serde(default)]
    pub engine: Option<String>,
    /// Dexel spacing (mm) of the tri-dexel engine (default: the engine's default).
    #[serde(default)]
    pub dexel_spacing_mm: Option<f64>,
    /// Height of the axial band above the tool tip cut into `axial_slices` slices (mm); material above it makes
    /// no force. Default: the stock's height above the tool tip at the path start plus 0.5 mm.
    #[serde(default)]
    pub sliced_height_mm: Option<f64>,
}

/// Workpiece stock, an axis-aligned box in the world frame.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StockSection {
    /// Minimum corner (mm).
    pub min_mm: [f64; 3],
    /// Maximum corner (mm).
    pub max_mm: [f64; 3],
}

/// Robot placement and tool mounting.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// Robot model for robot-proc: "rigid" or "flexible" (default: the binary's default).
    #[serde(default)]
    pub model: Option<String>,
    /// Position of the robot's floor mount in the world (mm).
    pub base_position_mm: [f64; 3],
    /// Orientation of the floor mount, roll-pitch-yaw (deg).
    pub base_rpy_deg: [f64; 3],
    /// Translation flange → TCP (tool tip) in the flange frame (mm): spindle + tool length.
    pub tool_offset_mm: [f64; 3],
    /// Joint configuration the first inverse-kinematics solution is chosen nearest to (deg).
    pub reference_configuration_deg: [f64; 6],
}

/// Tool path: either a straight pass `start_mm` → `end_mm` at the job's feed v_f = f_z·z·N, or a G-code
/// `program` (ISO 6983 subset, `trajectory::gcode`) placed in the world by `program_origin_mm` /
/// `program_rpy_deg`, at the feeds of its F words. Exactly one of the two forms is given.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PathSection {
    /// Start of the straight TCP path (mm, world). Required without `program`, refused with it.
    #[serde(default)]
    pub start_mm: Option<[f64; 3]>,
    /// End of the straight TCP path (mm, world). Required without `program`, refused with it.
    #[serde(default)]
    pub end_mm: Option<[f64; 3]>,
    /// G-code program of the tool path, a file name relative to the job file's folder (or absolute). One
    /// machining pass: rapids only before the first and after the last feed move. Default: none (straight).
    #[serde(default)]
    pub program: Option<String>,
    /// Origin of the program frame in the world (mm). Only with `program`; default [0, 0, 0].
    #[serde(default)]
    pub program_origin_mm: Option<[f64; 3]>,
    /// Orientation of the program frame in the world, roll-pitch-yaw (deg; R = Rz(yaw)·Ry(pitch)·Rx(roll), as
    /// `robot.base_rpy_deg`). Only with `program`; default [0, 0, 0].
    #[serde(default)]
    pub program_rpy_deg: Option<[f64; 3]>,
    /// Direction of the tool axis (TCP +z, spindle → tip) in the world; normalised on read.
    pub tool_axis: [f64; 3],
    /// Largest length of an elementary Hermite section between two nodes (mm). Default 1.
    #[serde(default)]
    pub node_spacing_mm: Option<f64>,
    /// Path acceleration limit of the jerk-limited LSPB profile (m/s²). Default 1.
    #[serde(default)]
    pub max_acceleration_m_s2: Option<f64>,
    /// Path jerk limit of the profile (m/s³). Default 10.
    #[serde(default)]
    pub max_jerk_m_s3: Option<f64>,
    /// The parsed `program` (program frame, SI), filled by [`Job::parse`]; not a key of the file.
    #[serde(skip)]
    pub parsed_program: Option<trajectory::Program>,
}

impl PathSection {
    /// Rotation world ← program (row-major), R = Rz(yaw)·Ry(pitch)·Rx(roll) of `program_rpy_deg`.
    pub fn program_rotation(&self) -> [[f64; 3]; 3] {
        let [r, p, y] = self
            .program_rpy_deg
            .unwrap_or([0.0; 3])
            .map(f64::to_radians);
        let (sr, cr) = r.sin_cos();
        let (sp, cp) = p.sin_cos();
        let (sy, cy) = y.sin_cos();
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    }

    /// Origin of the program frame in the world (m).
    pub fn program_origin(&self) -> [f64; 3] {
        mm3(self.program_origin_mm.unwrap_or([0.0; 3]))
    }

    /// A program-frame point (m) in the world (m).
    pub fn world_from_program(&self, p: [f64; 3]) -> [f64; 3] {
        let r = self.program_rotation();
        let o = self.program_origin();
        std::array::from_fn(|i| o[i] + r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2])
    }

    /// A world point (m) in the program frame (m): the inverse of [`Self::world_from_program`].
    pub fn program_from_world(&self, w: [f64; 3]) -> [f64; 3] {
        let r = self.program_rotation();
        let o = self.program_origin();
        let d: [f64; 3] = std::array::from_fn(|i| w[i] - o[i]);
        std::array::from_fn(|j| r[0][j] * d[0] + r[1][j] * d[1] + r[2][j] * d[2])
    }

    /// Read and parse `program` relative to the folder of `src.file` into [`PathSection::parsed_program`].
    /// G-code errors are [`JobError::Parse`] naming the program file and its line; an unreadable file or a
    /// program without a feed move is [`JobError::Invalid`] at `path.program`. No-op for a straight path.
    pub fn load_program(&mut self, src: &JobSource) -> Result<(), JobError> {
        let Some(name) = &self.program else {
            return Ok(());
        };
        let dir = Path::new(&src.file).parent().unwrap_or(Path::new(""));
        let file = dir.join(name);
        let program = trajectory::parse_file(&file, &trajectory::ParseOptions::default()).map_err(
            |e| match e {
                trajectory::TrajectoryError::Parse {
                    file,
                    line,
                    message,
                } => JobError::Parse {
                    file,
                    line,
                    message,
                },
                other => JobError::invalid(
                    src,
                    "path.program",
                    format!("{name:?}"),
                    format!("a readable G-code file ({other})"),
                ),
            },
        )?;
        if !program.blocks.iter().any(trajectory::MotionBlock::is_feed) {
            return Err(JobError::invalid(
                src,
                "path.program",
                format!("{name:?}"),
                format!(
                    "a program with a feed move G1/G2/G3 ({} has none)",
                    file.display()
                ),
            ));
        }
        self.parsed_program = Some(program);
        Ok(())
    }
}

/// Path compensation settings (mirroring).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CompensationSection {
    /// Largest number of mirroring iterations (co-simulations after the initial run). Default 6.
    #[serde(default)]
    pub max_iterations: Option<usize>,
    /// Relaxation factor λ of the node update δ ← δ + λ·e. Default 1.
    #[serde(default)]
    pub relaxation: Option<f64>,
    /// Station spacing in s for the accumulated error, Eq. 7 (mm). Default 0.1.
    #[serde(default)]
    pub station_spacing_mm: Option<f64>,
    /// Acceptance threshold of the error (µm), the TX200 repeatability. Default 50.
    #[serde(default)]
    pub threshold_um: Option<f64>,
}

/// A whole job file.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Job {
    pub simulation: SimulationSection,
    pub tool: ToolSection,
    pub cutting: CuttingSection,
    pub stock: StockSection,
    pub robot: RobotSection,
    pub path: PathSection,
    /// Optional: path compensation settings.
    #[serde(default)]
    pub compensation: Option<CompensationSection>,
}

/// The dotted key (`section.key`) of a `key = value` line of a TOML text (1-based `line`), if it is one.
fn key_of_line(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let l = lines.get(line.checked_sub(1)?)?.trim();
    let (k, _) = l.split_once('=')?;
    let k = k.trim();
    if k.is_empty()
        || !k
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return None;
    }
    let section = lines[..line - 1].iter().rev().find_map(|l| {
        l.trim()
            .strip_prefix('[')
            .and_then(|r| r.split(']').next())
            .map(|s| s.trim_matches(['[', ' ']).to_string())
    });
    Some(match section {
        Some(s) if !s.is_empty() => format!("{s}.{k}"),
        _ => k.to_string(),
    })
}

fn check(
    src: &JobSource,
    key: &str,
    v: f64,
    ok: impl Fn(f64) -> bool,
    allowed: &str,
) -> Result<(), JobError> {
    if v.is_finite() && ok(v) {
        Ok(())
    } else {
        Err(JobError::invalid(src, key, v, allowed))
    }
}

impl Job {
    /// Read, parse and validate a job file.
    pub fn load(path: &Path) -> Result<(Job, JobSource), JobError> {
        let text = std::fs::read_to_string(path).map_err(|source| JobError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let src = JobSource {
            file: path.display().to_string(),
            text,
        };
        let job = Job::parse(&src)?;
        Ok((job, src))
    }

    /// Parse and validate job text; a `path.program` is read and parsed relative to the folder of `src.file`.
    pub fn parse(src: &JobSource) -> Result<Job, JobError> {
        let mut job: Job = toml::from_str(&src.text).map_err(|e| {
            let line = e.span().map(|s| src.line_at(s.start)).unwrap_or(1);
            let mut message = e.message().trim().to_string();
            // A wrong value (e.g. a string for a number) is reported by toml without its key: name it.
            if let Some(key) = key_of_line(&src.text, line) {
                if !message.contains(&key) {
                    message = format!("{key}: {message}");
                }
            }
            JobError::Parse {
                file: src.file.clone(),
                line,
                message,
            }
        })?;
        job.validate(src)?;
        job.path.load_program(src)?;
        Ok(job)
    }

    /// Range checks of every value.
    pub fn validate(&self, src: &JobSource) -> Result<(), JobError> {
        check(
            src,
            "simulation.dt_s",
            self.simulation.dt_s,
            |v| v > 0.0 && v <= 1e-2,
            "0 < dt_s ≤ 0.01 s",
        )?;
        let t = &self.tool;
        check(
            src,
            "tool.diameter_mm",
            t.diameter_mm,
            |v| v > 0.0 && v <= 100.0,
            "0 < diameter ≤ 100 mm",
        )?;
        check(
            src,
            "tool.helix_deg",
            t.helix_deg,
            |v| (0.0..60.0).contains(&v),
            "0 ≤ helix < 60°",
        )?;
        check(
            src,
            "tool.flute_length_mm",
            t.flute_length_mm,
            |v| v > 0.0 && v <= 300.0,
            "0 < length ≤ 300 mm",
        )?;
        if t.pitch_deg.is_empty() || t.pitch_deg.len() > 12 {
            return Err(JobError::invalid(
                src,
                "tool.pitch_deg",
                format!("{:?}", t.pitch_deg),
                "1 to 12 flutes",
            ));
        }
        for (i, p) in t.pitch_deg.iter().enumerate() {
            if !(p.is_finite() && *p > 0.0) {
                return Err(JobError::invalid(
                    src,
                    "tool.pitch_deg",
                    format!("{p} (flute {i})"),
                    "pitch > 0°",
                ));
            }
        }
        let sum: f64 = t.pitch_deg.iter().sum();
        if (sum - 360.0).abs() > 1e-6 {
            return Err(JobError::invalid(
                src,
                "tool.pitch_deg",
                format!("{:?} (sum {sum})", t.pitch_deg),
                "pitches summing to 360°",
            ));
        }
        let c = &self.cutting;
        check(
            src,
            "cutting.spindle_speed_rpm",
            c.spindle_speed_rpm,
            |v| v > 0.0 && v <= 100_000.0,
            "0 < N ≤ 100000 rpm",
        )?;
        check(
            src,
            "cutting.feed_per_tooth_mm",
            c.feed_per_tooth_mm,
            |v| v > 0.0 && v <= 2.0,
            "0 < f_z ≤ 2 mm/tooth",
        )?;
        if !(1..=200).contains(&c.axial_slices) {
            return Err(JobError::invalid(
                src,
                "cutting.axial_slices",
                c.axial_slices,
                "1 ≤ slices ≤ 200",
            ));
        }
        for (i, k) in c.shear_coefficients_mpa.iter().enumerate() {
            check(
                src,
                "cutting.shear_coefficients_mpa",
                *k,
                |v| (0.0..=1e5).contains(&v),
                &format!("0 ≤ K_{}c ≤ 1e5 MPa", ["t", "r", "a"][i]),
            )?;
        }
        for (i, k) in c.edge_coefficients_n_per_mm.iter().enumerate() {
            check(
                src,
                "cutting.edge_coefficients_n_per_mm",
                *k,
                |v| (0.0..=1e4).contains(&v),
                &format!("0 ≤ K_{}e ≤ 1e4 N/mm", ["t", "r", "a"][i]),
            )?;
        }
        if let Some(e) = &c.engine {
            if e != "analytic" && e != "dexel" {
                return Err(JobError::invalid(
                    src,
                    "cutting.engine",
                    format!("{e:?}"),
                    "\"analytic\" or \"dexel\"",
                ));
            }
        }
        if let Some(s) = c.dexel_spacing_mm {
            check(
                src,
                "cutting.dexel_spacing_mm",
                s,
                |v| (0.005..=5.0).contains(&v),
                "0.005 ≤ spacing ≤ 5 mm",
            )?;
        }
        if let Some(h) = c.sliced_height_mm {
            let fl = self.tool.flute_length_mm;
            check(
                src,
                "cutting.sliced_height_mm",
                h,
                |v| v > 0.0 && v <= fl,
                &format!("0 < height ≤ flute length {fl} mm"),
            )?;
        }
        let s = &self.stock;
        for i in 0..3 {
            if !(s.min_mm[i].is_finite() && s.max_mm[i].is_finite() && s.max_mm[i] > s.min_mm[i]) {
                return Err(JobError::invalid(
                    src,
                    "stock.max_mm",
                    format!("{:?} with min_mm {:?}", s.max_mm, s.min_mm),
                    "max_mm > min_mm on every axis",
                ));
            }
        }
        let r = &self.robot;
        if let Some(m) = &r.model {
            if m != "rigid" && m != "flexible" {
                return Err(JobError::invalid(
                    src,
                    "robot.model",
                    format!("{m:?}"),
                    "\"rigid\" or \"flexible\"",
                ));
            }
        }
        for (key, v) in [
            ("robot.base_position_mm", &r.base_position_mm[..]),
            ("robot.base_rpy_deg", &r.base_rpy_deg[..]),
            ("robot.tool_offset_mm", &r.tool_offset_mm[..]),
            (
                "robot.reference_configuration_deg",
                &r.reference_configuration_deg[..],
            ),
            ("path.tool_axis", &self.path.tool_axis[..]),
        ]
        .into_iter()
        .chain(
            [
                ("path.start_mm", &self.path.start_mm),
                ("path.end_mm", &self.path.end_mm),
                ("path.program_origin_mm", &self.path.program_origin_mm),
                ("path.program_rpy_deg", &self.path.program_rpy_deg),
            ]
            .into_iter()
            .filter_map(|(k, v)| v.as_ref().map(|v| (k, &v[..]))),
        ) {
            if v.iter().any(|x| !x.is_finite()) {
                return Err(JobError::invalid(
                    src,
                    key,
                    format!("{v:?}"),
                    "finite numbers",
                ));
            }
        }
        for (key, v, lo, hi) in [
            (
                "path.node_spacing_mm",
                self.path.node_spacing_mm,
                0.01,
                100.0,
            ),
            (
                "path.max_acceleration_m_s2",
                self.path.max_acceleration_m_s2,
                1e-3,
                100.0,
            ),
            ("path.max_jerk_m_s3", self.path.max_jerk_m_s3, 1e-2, 1e4),
        ] {
            if let Some(v) = v {
                check(
                    src,
                    key,
                    v,
                    |x| (lo..=hi).contains(&x),
                    &format!("{lo} ≤ value ≤ {hi}"),
                )?;
            }
        }
        if let Some(c) = &self.compensation {
            if let Some(n) = c.max_iterations {
                if n > 100 {
                    return Err(JobError::invalid(
                        src,
                        "compensation.max_iterations",
                        n,
                        "0 ≤ iterations ≤ 100",
                    ));
                }
            }
            for (key, v, lo, hi) in [
                ("compensation.relaxation", c.relaxation, 0.05, 1.5),
                (
                    "compensation.station_spacing_mm",
                    c.station_spacing_mm,
                    1e-3,
                    10.0,
                ),
                ("compensation.threshold_um", c.threshold_um, 0.1, 10_000.0),
            ] {
                if let Some(v) = v {
                    check(
                        src,
                        key,
                        v,
                        |x| (lo..=hi).contains(&x),
                        &format!("{lo} ≤ value ≤ {hi}"),
                    )?;
                }
            }
        }
        self.validate_path_form(src)?;
        if norm3(self.path.tool_axis) < 1e-9 {
            return Err(JobError::invalid(
                src,
                "path.tool_axis",
                format!("{:?}", self.path.tool_axis),
                "a non-zero direction",
            ));
        }
        Ok(())
    }

    /// The path is either a program or a straight pass, never both.
    fn validate_path_form(&self, src: &JobSource) -> Result<(), JobError> {
        let p = &self.path;
        if let Some(name) = &p.program {
            for (key, given) in [
                ("path.start_mm", p.start_mm.is_some()),
                ("path.end_mm", p.end_mm.is_some()),
            ] {
                if given {
                    return Err(JobError::invalid(
                        src,
                        key,
                        "(given)",
                        "absent when path.program is given (the program holds the path)",
                    ));
                }
            }
            if name.trim().is_empty() {
                return Err(JobError::invalid(
                    src,
                    "path.program",
                    format!("{name:?}"),
                    "a G-code file name",
                ));
            }
            return Ok(());
        }
        for (key, given) in [
            ("path.program_origin_mm", p.program_origin_mm.is_some()),
            ("path.program_rpy_deg", p.program_rpy_deg.is_some()),
        ] {
            if given {
                return Err(JobError::invalid(
                    src,
                    key,
                    "(given)",
                    "only with path.program",
                ));
            }
        }
        let (Some(start), Some(end)) = (p.start_mm, p.end_mm) else {
            let key = if p.start_mm.is_none() {
                "path.start_mm"
            } else {
                "path.end_mm"
            };
            return Err(JobError::invalid(
                src,
                key,
                "(missing)",
                "a point [x, y, z] in mm (with path.start_mm and path.end_mm), or path.program",
            ));
        };
        if norm3(sub3(end, start)) < 1e-3 {
            return Err(JobError::invalid(
                src,
                "path.end_mm",
                format!("{end:?}"),
                "an end point distinct from path.start_mm",
            ));
        }
        Ok(())
    }

    /// Time step (s).
    pub fn dt(&self) -> f64 {
        self.simulation.dt_s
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

    /// Path start and end (m, world): the straight pass's ends, or the start of the program's first feed move
    /// and the end of its last one (leading and trailing rapids are not machined). For a job that did not go
    /// through [`Job::parse`] (program not read) or misses a point: NaN.
    pub fn path_endpoints(&self) -> ([f64; 3], [f64; 3]) {
        let p = &self.path;
        if let Some(prog) = &p.parsed_program {
            let mut feeds = prog.feed_blocks();
            if let (Some(first), Some(last)) = (feeds.next(), prog.feed_blocks().last()) {
                return (
                    p.world_from_program(first.start.into()),
                    p.world_from_program(last.end.into()),
                );
            }
        }
        let nan = [f64::NAN; 3];
        match p.program {
            Some(_) => (nan, nan),
            None => (
                p.start_mm.map(mm3).unwrap_or(nan),
                p.end_mm.map(mm3).unwrap_or(nan),
            ),
        }
    }

    /// Points of the machining path (m, world) in order, dense enough to bound its extent in any direction:
    /// the two ends of a straight pass; for a program, the ends of every feed block and points at most 1° apart
    /// on arcs (the extent between them is then exact to r·(1 − cos 0.5°) ≈ 4e-5·r). Empty for a job whose
    /// program was not read.
    pub fn path_points(&self) -> Vec<[f64; 3]> {
        let p = &self.path;
        let Some(prog) = &p.parsed_program else {
            let (a, b) = self.path_endpoints();
            return if p.program.is_some() {
                Vec::new()
            } else {
                vec![a, b]
            };
        };
        let mut out = Vec::new();
        for (k, b) in prog.feed_blocks().enumerate() {
            let n = match b.kind {
                trajectory::MotionKind::Arc { sweep, .. } => {
                    (sweep.abs().to_degrees().ceil() as usize).max(1)
                }
                _ => 1,
            };
            let first = usize::from(k > 0);
            for i in first..=n {
                out.push(p.world_from_program(b.point_at(i as f64 / n as f64).into()));
            }
        }
        out
    }

    /// Unit tool axis (TCP +z) in the world.
    pub fn tool_axis(&self) -> [f64; 3] {
        let a = self.path.tool_axis;
        let n = norm3(a);
        [a[0] / n, a[1] / n, a[2] / n]
    }

    /// Number of steps of a run at constant feed v_f over the straight path (both ends included); for a program
    /// job only an estimate (the chord between its ends at v_f; its F words set the real duration).
    pub fn straight_steps(&self) -> u64 {
        let (a, b) = self.path_endpoints();
        let duration = norm3(sub3(b, a)) / self.feed_rate();
        (duration / self.dt()).ceil() as u64 + 1
    }
}

/// mm → m for a 3-vector.
pub fn mm3(v: [f64; 3]) -> [f64; 3] {
    [v[0] / 1000.0, v[1] / 1000.0, v[2] / 1000.0]
}

fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm3(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    pub const SAMPLE: &str = r#"
[simulation]
dt_s = 1e-4

[tool]
diameter_mm = 10.0
pitch_deg = [170.0, 190.0]
helix_deg = 30.0
flute_length_mm = 25.0

[cutting]
spindle_speed_rpm = 11250.0
feed_per_tooth_mm = 0.1
axial_slices = 16
shear_coefficients_mpa = [733.5, 346.5, 127.9]
edge_coefficients_n_per_mm = [13.0, 10.0, 2.8]

[stock]
min_mm = [1350.0, 0.0, 300.0]
max_mm = [1450.0, 50.0, 330.0]

[robot]
base_position_mm = [0.0, 0.0, 0.0]
base_rpy_deg = [0.0, 0.0, 0.0]
tool_offset_mm = [0.0, 0.0, 250.0]
reference_configuration_deg = [0.0, 45.0, 90.0, 0.0, 45.0, 0.0]

[path]
start_mm = [1340.0, 5.0, 328.0]
end_mm = [1460.0, 5.0, 328.0]
tool_axis = [0.0, 0.0, -1.0]
"#;

    fn src(text: &str) -> JobSource {
        JobSource {
            file: "job.toml".into(),
            text: text.into(),
        }
    }

    #[test]
    fn sample_parses_and_converts() {
        let job = Job::parse(&src(SAMPLE)).expect("valid job");
        assert_eq!(job.flutes(), 2);
        assert!((job.feed_rate() - 0.0375).abs() < 1e-12);
        assert!((job.spindle_speed() - 11250.0 * std::f64::consts::PI / 30.0).abs() < 1e-9);
        assert_eq!(
            job.straight_steps(),
            (0.12 / 0.0375 / 1e-4_f64).ceil() as u64 + 1
        );
    }

    #[test]
    fn negative_feed_names_key_and_line() {
        let text = SAMPLE.replace("feed_per_tooth_mm = 0.1", "feed_per_tooth_mm = -0.1");
        let e = Job::parse(&src(&text)).unwrap_err().to_string();
        let line = line(&text, "feed_per_tooth_mm");
        assert!(e.contains("cutting.feed_per_tooth_mm"), "{e}");
        assert!(e.contains(&format!("job.toml:{line}:")), "{e}");
        assert!(e.contains("-0.1"), "{e}");
    }

    #[test]
    fn unknown_key_names_line() {
        let text = SAMPLE.replace("helix_deg = 30.0", "helix_deg = 30.0\nhelix_angle = 3");
        let e = Job::parse(&src(&text)).unwrap_err().to_string();
        let line = text
            .lines()
            .position(|l| l.starts_with("helix_angle"))
            .unwrap()
            + 1;
        assert!(e.contains("helix_angle"), "{e}");
        assert!(e.contains(&format!("job.toml:{line}:")), "{e}");
    }

    #[test]
    fn wrong_type_names_key_and_line() {
        let text = SAMPLE.replace("feed_per_tooth_mm = 0.1", "feed_per_tooth_mm = \"abc\"");
        let e = Job::parse(&src(&text)).unwrap_err().to_string();
        let line = line(&text, "feed_per_tooth_mm");
        assert!(
            e.contains(&format!(
                "job.toml:{line}: cutting.feed_per_tooth_mm: invalid type"
            )),
            "{e}"
        );
    }

    #[test]
    fn missing_field_is_named() {
        let text = SAMPLE.replace("axial_slices = 16\n", "");
        let e = Job::parse(&src(&text)).unwrap_err().to_string();
        assert!(e.contains("axial_slices"), "{e}");
        assert!(e.starts_with("job.toml:"), "{e}");
    }

    /// SAMPLE with `[path]` replaced by `path`, written with the given programs into a fresh folder.
    fn program_job(name: &str, path: &str, programs: &[(&str, &str)]) -> JobSource {
        let dir = std::env::temp_dir().join(format!("ipc-job-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for (f, t) in programs {
            std::fs::write(dir.join(f), t).unwrap();
        }
        let head = &SAMPLE[..SAMPLE.find("[path]").unwrap()];
        JobSource {
            file: dir.join("job.toml").display().to_string(),
            text: format!("{head}[path]\n{path}"),
        }
    }

    fn line(text: &str, prefix: &str) -> usize {
        text.lines().position(|l| l.starts_with(prefix)).unwrap() + 1
    }

    #[test]
    fn program_frame_round_trip() {
        // A rolled, pitched and yawed frame: world → program → world is the identity, and a hand value:
        // yaw 90° alone maps world (o + (0, 1, 0) m) to program (1, 0, 0) m.
        let path = |rpy: [f64; 3]| PathSection {
            start_mm: None,
            end_mm: None,
            program: None,
            program_origin_mm: Some([1000.0, -200.0, 300.0]),
            program_rpy_deg: Some(rpy),
            tool_axis: [0.0, 0.0, -1.0],
            node_spacing_mm: None,
            max_acceleration_m_s2: None,
            max_jerk_m_s3: None,
            parsed_program: None,
        };
        let p = path([20.0, -35.0, 130.0]);
        let w = [1.2, 0.3, -0.4];
        let back = p.world_from_program(p.program_from_world(w));
        for i in 0..3 {
            assert!((back[i] - w[i]).abs() < 1e-14, "{back:?}");
        }
        let q = path([0.0, 0.0, 90.0]).program_from_world([1.0, 0.8, 0.3]);
        for (i, hand) in [1.0, 0.0, 0.0].iter().enumerate() {
            assert!((q[i] - hand).abs() < 1e-14, "{q:?}");
        }
    }

    #[test]
    fn program_endpoints_in_the_world() {
        // Program frame at (1000, 0, 300) mm, yawed by 90°: program +x = world +y, program +y = world −x.
        // Rapid approach (dropped), a line, a half circle G3 of radius 5 mm about (10, 5) in program coordinates.
        let nc = "G21 G90\nG0 X0 Y0 Z0\nG1 X10. F600\nG3 X10. Y10. I0 J5.\nG0 Z20.\n";
        let src = program_job(
            "yaw",
            "program = \"p.nc\"\nprogram_origin_mm = [1000.0, 0.0, 300.0]\n\
             program_rpy_deg = [0.0, 0.0, 90.0]\ntool_axis = [0.0, 0.0, -1.0]\n",
            &[("p.nc", nc)],
        );
        let job = Job::parse(&src).expect("valid program job");
        let (a, b) = job.path_endpoints();
        // Hand values: (0, 0, 0) → (1.000, 0, 0.300); (10, 10, 0) mm → (1.000 − 0.010, 0.010, 0.300).
        for (got, hand) in [(a, [1.0, 0.0, 0.3]), (b, [0.99, 0.01, 0.3])] {
            for i in 0..3 {
                assert!((got[i] - hand[i]).abs() < 1e-12, "{got:?} vs {hand:?}");
            }
        }
        let pts = job.path_points();
        // 2 line ends + 180 one-degree arc steps.
        assert_eq!(pts.len(), 2 + 180);
        // The arc's apex, program (15, 5) mm, is the world point of largest y: 0.015 m.
        let ymax = pts.iter().map(|p| p[1]).fold(f64::MIN, f64::max);
        assert!((ymax - 0.015).abs() < 1e-12, "{ymax}");
        // pts[1..] lie on the arc: 5 mm from the image of its centre, program (10, 5) → world (0.995, 0.010).
        for p in &pts[1..] {
            let r = ((p[0] - 0.995).powi(2) + (p[1] - 0.010).powi(2)).sqrt();
            assert!(
                (r - 0.005).abs() < 1e-12 && (p[2] - 0.3).abs() < 1e-12,
                "{p:?}"
            );
        }
    }

    #[test]
    fn program_and_start_point_are_exclusive() {
        let path =
            "program = \"p.nc\"\nend_mm = [1460.0, 5.0, 328.0]\ntool_axis = [0.0, 0.0, -1.0]\n";
        let src = program_job("both", path, &[("p.nc", "G1 X1 F100\n")]);
        let e = Job::parse(&src).unwrap_err().to_string();
        let l = line(&src.text, "end_mm");
        assert!(e.contains(&format!("job.toml:{l}: path.end_mm")), "{e}");
        assert!(e.contains("absent when path.program is given"), "{e}");
    }

    #[test]
    fn straight_path_needs_its_points() {
        let text = SAMPLE.replace("start_mm = [1340.0, 5.0, 328.0]\n", "");
        let e = Job::parse(&src(&text)).unwrap_err().to_string();
        let l = line(&text, "[path]");
        assert!(e.contains(&format!("job.toml:{l}: path.start_mm")), "{e}");
        assert!(e.contains("path.program"), "{e}");
        let text = SAMPLE.replace("tool_axis", "program_rpy_deg = [0.0, 0.0, 1.0]\ntool_axis");
        let e = Job::parse(&src(&text)).unwrap_err().to_string();
        let l = line(&text, "program_rpy_deg");
        assert!(
            e.contains(&format!("job.toml:{l}: path.program_rpy_deg")),
            "{e}"
        );
    }

    #[test]
    fn program_errors_name_file_and_line() {
        let path = "program = \"p.nc\"\ntool_axis = [0.0, 0.0, -1.0]\n";
        let src = program_job("bad", path, &[("p.nc", "G21\n(ok)\nG1 X1 F100 A3\n")]);
        match Job::parse(&src).unwrap_err() {
            JobError::Parse {
                file,
                line,
                message,
            } => {
                assert!(
                    file.ends_with("p.nc") && line == 3 && message.contains("A3"),
                    "{file}:{line}: {message}"
                );
            }
            e => panic!("expected a G-code parse error, got {e}"),
        }
        let src = program_job("none", path, &[("p.nc", "G21\nG0 X1\n")]);
        let e = Job::parse(&src).unwrap_err().to_string();
        assert!(e.contains("path.program") && e.contains("feed move"), "{e}");
        let src = program_job("absent", path, &[]);
        let e = Job::parse(&src).unwrap_err().to_string();
        let l = line(&src.text, "program");
        assert!(
            e.contains(&format!(":{l}: path.program")) && e.contains("p.nc"),
            "{e}"
        );
    }

    #[test]
    fn pitch_sum_checked() {
        let text = SAMPLE.replace("[170.0, 190.0]", "[170.0, 180.0]");
        let e = Job::parse(&src(&text)).unwrap_err().to_string();
        assert!(e.contains("tool.pitch_deg") && e.contains("360"), "{e}");
    }
}
