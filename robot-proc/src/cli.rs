//! Command line of robot-proc.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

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
        /// Job file (TOML) shared by the process set.
        #[arg(long)]
        job: PathBuf,
        /// Service prefix of the process set.
        #[arg(long)]
        prefix: String,
        /// Robot model: flexible or rigid (default: the job's robot.model, else flexible).
        #[arg(long)]
        model: Option<String>,
        /// Deadline for a peer's message during a run (s).
        #[arg(long, default_value_t = 5.0)]
        deadline_s: f64,
        /// Busy-poll time before blocking on the wake event (µs).
        #[arg(long, default_value_t = 20)]
        spin_us: u64,
    },
    /// Run on its own: setpoints CSV (and optional forces CSV) in, TCP-state CSV out.
    Standalone {
        /// Job file (TOML).
        #[arg(long)]
        job: PathBuf,
        /// Setpoints CSV (columns of ipc_types::csv::SETPOINT_COLUMNS).
        #[arg(long)]
        setpoints: PathBuf,
        /// Milling forces CSV applied at the TCP (step n's force drives step n → n+1); zero if omitted.
        #[arg(long)]
        forces: Option<PathBuf>,
        /// Output TCP-state CSV.
        #[arg(long)]
        out: PathBuf,
        /// Robot model: flexible or rigid.
        #[arg(long)]
        model: Option<String>,
    },
    /// Analyse the flexible model at a joint configuration (default: the job's reference configuration): TCP
    /// pose, 6×6 Cartesian stiffness and compliance, natural frequencies and damping ratios with the dominant
    /// DOF of each mode, static deflection under a TCP wrench, mass matrix.
    Analyse {
        /// Job file (TOML): robot placement and tool offset.
        #[arg(long)]
        job: PathBuf,
        /// Joint configuration (deg), six comma-separated values.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        q_deg: Option<Vec<f64>>,
        /// TCP force (N, world) for the static deflection: fx,fy,fz.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        force_n: Option<Vec<f64>>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Remove what dead processes of a co-simulation left in shared memory.
    Cleanup {
        /// Service prefix of the process set.
        #[arg(long)]
        prefix: String,
    },
}
