//! The sections of a job file as written (TOML, shop-floor units in the key names: mm, deg, rpm, MPa, N/mm, s).
//! Optional keys are `Option`s whose defaults are documented on each field; [`crate::Job`] converts to SI.

use serde::Deserialize;

use crate::kinds::{EdgeForceLength, Engine, GravityCompensation, RobotModel};

/// A whole job file as written; [`crate::Job::parse`] validates it and reads its program.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub(crate) struct JobFile {
    pub simulation: SimulationSection,
    pub tool: ToolSection,
    pub cutting: CuttingSection,
    pub stock: StockSection,
    pub robot: RobotSection,
    pub path: PathSection,
    #[serde(default)]
    pub compensation: Option<CompensationSection>,
    /// The tool table (`[[tools]]`), selected by the program's T word at M6; empty: the job's `[tool]` is
    /// every tool.
    #[serde(default)]
    pub tools: Vec<ToolEntry>,
}

/// One tool of the tool table (`[[tools]]`): a flat end mill selected by the program's `T<number> M6`. Its
/// cutting coefficients default to the job's `[cutting]` ones (same material). The tool tip is the TCP of every
/// tool (the program's Z is the tool tip, G43 H): the robot's `tool_offset_mm` holds for each.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ToolEntry {
    /// T number (1 … 9999).
    pub number: u32,
    /// Diameter (mm).
    pub diameter_mm: f64,
    /// Pitch angles between consecutive flutes (deg); one per flute, summing to 360.
    pub pitch_deg: Vec<f64>,
    /// Helix angle (deg).
    pub helix_deg: f64,
    /// Flute (cutting) length (mm).
    pub flute_length_mm: f64,
    /// Shear coefficients K_tc, K_rc, K_ac (MPa) of this tool in the job's material. Default: `[cutting]`'s.
    #[serde(default)]
    pub shear_coefficients_mpa: Option<[f64; 3]>,
    /// Edge coefficients K_te, K_re, K_ae (N/mm). Default: `[cutting]`'s.
    #[serde(default)]
    pub edge_coefficients_n_per_mm: Option<[f64; 3]>,
    /// Length of this tool beyond the reference tool of `robot.tool_offset_mm` (mm, along the TCP +z axis,
    /// spindle → tip; negative for a shorter tool): the robot's TCP while this tool is in the spindle. Default 0.
    #[serde(default)]
    pub length_offset_mm: Option<f64>,
}

/// Simulation settings.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    /// Time step dt (s); paper: 1e-4. At least 8 steps per tooth passage (the smallest pitch at the spindle
    /// speed) are needed, fewer than 16 are warned of.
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
    /// Edge coefficients K_te, K_re, K_ae (N/mm): force per unit length of the length
    /// `edge_force_length` names.
    pub edge_coefficients_n_per_mm: [f64; 3],
    /// What the edge coefficients are per unit of, in a slice of height dz: "edge" — the helical edge length
    /// dS = dz / cos β, as the paper's Eq. 2 writes it (the default) — or "axial" — the height dz, as
    /// calibrations of the mean force per unit axial depth of cut (Altintas, *Manufacturing Automation*, §2.3)
    /// fit them. With "edge" a helix β raises every edge force by 1/cos β (+15.5 % at 30°).
    #[serde(default)]
    pub edge_force_length: Option<EdgeForceLength>,
    /// Cutting engine for cutter-proc: "analytic" or "dexel" (default: the binary's default, dexel).
    #[serde(default)]
    pub engine: Option<Engine>,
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
    /// Minimum corner of a box stock (mm). Required without `stl`, refused with it.
    #[serde(default)]
    pub min_mm: Option<[f64; 3]>,
    /// Maximum corner of a box stock (mm). Required without `stl`, refused with it.
    #[serde(default)]
    pub max_mm: Option<[f64; 3]>,
    /// A closed triangle mesh of the stock (STL, ASCII or binary, in mm), relative to the job file's folder;
    /// placed in the world by `stl_origin_mm` / `stl_rpy_deg`. A mesh that is not closed is refused.
    #[serde(default)]
    pub stl: Option<String>,
    /// Where the STL's origin lies in the world (mm). Only with `stl`; default [0, 0, 0].
    #[serde(default)]
    pub stl_origin_mm: Option<[f64; 3]>,
    /// Orientation of the STL's axes in the world, roll-pitch-yaw (deg, as `robot.base_rpy_deg`). Only with
    /// `stl`; default [0, 0, 0].
    #[serde(default)]
    pub stl_rpy_deg: Option<[f64; 3]>,
}

/// Robot placement and tool mounting.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// Robot model for robot-proc: "rigid" or "flexible" (default: the binary's default, flexible).
    #[serde(default)]
    pub model: Option<RobotModel>,
    /// The controller's compensation of the static sag under gravity (flexible model): "every_setpoint" (the
    /// default: the controller's static model at each pose, the TCP follows its setpoints up to the inertial
    /// response), "first_setpoint" (calibrated once at the first setpoint, the sag's change along the path
    /// stays in the error) or "none" (the whole sag is error).
    #[serde(default)]
    pub gravity_compensation: Option<GravityCompensation>,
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
    /// G-code program of the tool path, a file name relative to the job file's folder (or absolute): the whole
    /// program is simulated from its first feed move to its last one, rapids between passes included. Default:
    /// none (straight).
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
    /// Speed of the rapid (G0) moves of a program along the path (mm/s), reached under the same acceleration
    /// and jerk limits; the profile stops at both ends of every rapid. Default 100 (6 m/min).
    #[serde(default)]
    pub rapid_speed_mm_s: Option<f64>,
    /// Contour tolerance of the corner blends of a program (mm): corners between feed moves are rounded
    /// inside the corner by curvature-continuous blends that stay within this distance of the programmed
    /// geometry; 0 = exact stop at every corner. Default 0.01.
    #[serde(default)]
    pub corner_tolerance_mm: Option<f64>,
}

/// Path compensation settings (mirroring).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CompensationSection {
    /// Update law: "ilc" (model-based iterative learning control, the default) or "mirror" (the paper's).
    #[serde(default)]
    pub method: Option<crate::CompensationMethod>,
    /// Largest number of accepted iterations (mirroring: co-simulations after the initial run; ILC: at most
    /// twice as many co-simulations, line search included). Default 6.
    #[serde(default)]
    pub max_iterations: Option<usize>,
    /// Step lengths of the ILC's line search after a rejected α = 1: "halving" (α = ½, ¼, the default) or
    /// "secant" (the linear model of the rejected trial's response).
    #[serde(default)]
    pub line_search: Option<crate::LineSearch>,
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
