//! Command line of robot-proc.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use job::peer::PeerArgs;
use job::RobotModel;

/// Robot dynamics process of the virtual-machining co-simulation: drives a TX200 model (flexible multibody or
/// rigid) from TCP setpoints under the milling wrench, and publishes the actual TCP state every step.
#[derive(Debug, Parser)]
#[command(name = "robot-proc", version, after_help = ipc_types::process::EXIT_CODES_HELP)]
pub struct Cli {
    /// Log level (error, warn, info, debug, trace); RUST_LOG overrides.
    #[arg(long, global = true, default_value = "warn")]
    pub log_level: String,
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Join a co-simulation as its robot (iceoryx2 services `<prefix>/...`).
    Run {
        #[command(flatten)]
        peer: PeerArgs,
        /// Robot model (default: the job's robot.model, else flexible).
        #[arg(long, value_enum)]
        model: Option<RobotModel>,
        /// Flexible-model file (TOML, schema of the bundled robot-proc/models/tx200.toml, or a
        /// flexibility file naming a URDF as robot-proc/models/tx200-flex.toml) instead of the bundled
        /// TX200: a different robot = a different file. Its MDH table, inertias, payload mass, stiffness,
        /// damping and gravity are used; its base, payload.tcp_* and home_deg are replaced by the job's
        /// robot.base_*, robot.tool_offset_mm and robot.reference_configuration_deg (frame 0 = job base with
        /// the TX200 shoulder height). Malformed or physically impossible file → exit 2 naming the entry.
        #[arg(long, value_name = "PATH")]
        model_file: Option<PathBuf>,
        /// Coupling with the cutter: `strong` (default, the paper's strong explicit scheme: step n → n+1
        /// under the milling force of step n) or `jacobi` (step n → n+1 under the force of step n − 1, so that
        /// the robot integrates step n + 1 while the cutter computes the force of step n: one more step of
        /// delay on the force, about 1.3× faster on two cores; see BENCHMARKS.md for its difference).
        #[arg(long, value_enum, default_value = "strong")]
        coupling: robot_proc::node::Coupling,
    },
    /// Run on its own: setpoints CSV (and optional forces CSV) in, TCP-state CSV out.
    Standalone(StandaloneArgs),
    /// Analyse the flexible model at a joint configuration or a TCP pose (default: the job's reference
    /// configuration): TCP pose, 6×6 Cartesian stiffness and compliance, natural frequencies and damping ratios
    /// with the dominant DOF of each mode, static deflection under a TCP wrench, mass matrix.
    Analyse(AnalyseArgs),
    /// Fit the joint stiffness and damping of the model to measured TCP FRFs (CSV, per pose): stage 1 on the
    /// resonance peaks, stage 2 on the FRF curves; writes the fitted model file and a JSON report.
    Identify(crate::identify_cli::IdentifyArgs),
    /// The corrected trajectory as a robot program: joints.csv (IK of every setpoint from the job's reference
    /// configuration, with configuration flags) and corrected.val3 (Stäubli VAL3, decimated within
    /// --tolerance-um, Cartesian blending).
    Export(crate::export_cli::ExportArgs),
    /// Remove what dead processes of a co-simulation left in shared memory.
    Cleanup {
        /// Service prefix of the process set.
        #[arg(long)]
        prefix: String,
    },
}

/// Options of `robot-proc standalone`.
#[derive(Debug, Args)]
pub struct StandaloneArgs {
    /// Job file (TOML).
    #[arg(long)]
    pub job: PathBuf,
    /// Setpoints CSV (columns of ipc_types::csv::SETPOINT_COLUMNS).
    #[arg(long)]
    pub setpoints: PathBuf,
    /// Milling forces CSV applied at the TCP (step n's force drives step n → n+1); zero if omitted.
    #[arg(long)]
    pub forces: Option<PathBuf>,
    /// Output TCP-state CSV.
    #[arg(long)]
    pub out: PathBuf,
    /// Robot model (default: the job's robot.model, else flexible).
    #[arg(long, value_enum)]
    pub model: Option<RobotModel>,
    /// Flexible-model file (TOML, schema of the bundled robot-proc/models/tx200.toml, or a
    /// flexibility file naming a URDF as robot-proc/models/tx200-flex.toml) instead of the bundled
    /// TX200: a different robot = a different file. Its MDH table, inertias, payload mass, stiffness,
    /// damping and gravity are used; its base, payload.tcp_* and home_deg are replaced by the job's
    /// robot.base_*, robot.tool_offset_mm and robot.reference_configuration_deg (frame 0 = job base with
    /// the TX200 shoulder height). Malformed or physically impossible file → exit 2 naming the entry.
    #[arg(long, value_name = "PATH")]
    pub model_file: Option<PathBuf>,
}

/// Options of `robot-proc analyse`.
#[derive(Debug, Args)]
pub struct AnalyseArgs {
    /// Job file (TOML): robot placement and tool offset.
    #[arg(long)]
    pub job: PathBuf,
    /// Flexible-model file (TOML, schema of the bundled robot-proc/models/tx200.toml, or a
    /// flexibility file naming a URDF as robot-proc/models/tx200-flex.toml) instead of the bundled
    /// TX200: a different robot = a different file. Its MDH table, inertias, payload mass, stiffness,
    /// damping and gravity are used; its base, payload.tcp_* and home_deg are replaced by the job's
    /// robot.base_*, robot.tool_offset_mm and robot.reference_configuration_deg (frame 0 = job base with
    /// the TX200 shoulder height). Malformed or physically impossible file → exit 2 naming the entry.
    #[arg(long, value_name = "PATH")]
    pub model_file: Option<PathBuf>,
    /// Joint configuration (deg), six comma-separated values.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub q_deg: Option<Vec<f64>>,
    /// TCP position (mm, world) of the undeformed chain, i.e. the commanded pose: x,y,z. The joints are the
    /// inverse kinematics nearest the job's reference configuration; the analysed (actual) TCP then differs
    /// from it by the gravity sag. Unreachable pose → exit 2 naming it.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        conflicts_with = "q_deg",
        value_name = "X,Y,Z"
    )]
    pub tcp_mm: Option<Vec<f64>>,
    /// TCP orientation (deg, world) with --tcp-mm: roll,pitch,yaw, R = Rz(yaw)·Ry(pitch)·Rx(roll) (the
    /// convention of the job's robot.base_rpy_deg). Default: the TCP orientation of the undeformed chain at
    /// the job's reference configuration.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        requires = "tcp_mm",
        conflicts_with = "q_deg",
        value_name = "R,P,Y"
    )]
    pub tcp_rpy_deg: Option<Vec<f64>>,
    /// TCP force (N, world) for the static deflection: fx,fy,fz.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub force_n: Option<Vec<f64>>,
    /// TCP moment (N·m, world, about the TCP point) for the static deflection: mx,my,mz (zero if omitted;
    /// with or without --force-n).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub moment_nm: Option<Vec<f64>>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Chatter stability lobes at the analysed pose (Altintas–Budak zero-order solution) for the job's tool,
    /// shear coefficients and the radial engagement of its straight pass on its box stock: prints the
    /// critical depth at the job's spindle speed (and whether the job's ap is below it) and the lowest one.
    #[arg(long)]
    pub lobes: bool,
    /// Spindle speed range of the lobes (rpm): lo,hi. Default: a quarter to twice the job's speed.
    #[arg(long, value_delimiter = ',', requires = "lobes", value_name = "LO,HI")]
    pub rpm_range: Option<Vec<f64>>,
    /// Write the lobe diagram (CSV: rpm, a_lim_mm, lobe) to this file.
    #[arg(long, requires = "lobes", value_name = "FILE")]
    pub lobes_csv: Option<PathBuf>,
}
