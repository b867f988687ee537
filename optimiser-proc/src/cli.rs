//! Command line of optimiser-proc.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// Optimiser process of the virtual-machining co-simulation: plans the commanded trajectory of a job, streams
/// setpoints to the robot, records the TCP error and milling forces every step, and writes the results.
#[derive(Debug, Parser)]
#[command(name = "optimiser-proc", version, after_help = ipc_types::process::EXIT_CODES_HELP)]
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
    /// Drive a co-simulation (robot-proc and cutter-proc started with the same prefix and job).
    Run {
        /// Job file (TOML) shared by the process set.
        #[arg(long)]
        job: PathBuf,
        /// Service prefix of the process set.
        #[arg(long)]
        prefix: String,
        /// Results folder (created).
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Deadline for a peer's message during a run (s).
        #[arg(long, default_value_t = 5.0)]
        deadline_s: f64,
        /// Deadline for the peers to answer the handshake (s).
        #[arg(long, default_value_t = 30.0)]
        startup_s: f64,
        /// Busy-poll time before blocking on the wake event (µs); the optimiser is off the critical path.
        #[arg(long, default_value_t = 0)]
        spin_us: u64,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
        /// Last stage to run: initial, compensated or optimised.
        #[arg(long, default_value = "optimised")]
        until: String,
        /// Moving-average window(s) of the troubled-area detection (ms of trajectory time). Several values run the
        /// window-size study (paper §3): one feedrate optimisation per window, tabulated in window_study.csv; the
        /// best becomes the optimised stage.
        #[arg(long, value_delimiter = ',', default_value = "100")]
        windows_ms: Vec<f64>,
        /// Feed bounds of the local levels as fractions of the nominal feed: lo,hi.
        #[arg(long, value_delimiter = ',', default_value = "0.5,1.5")]
        feed_bounds: Vec<f64>,
        /// Objective evaluations allowed to Nelder–Mead.
        #[arg(long, default_value_t = 16)]
        max_evaluations: usize,
        /// Weight of the cycle time in the feedrate objective, f = e_acc·(1 + w·(T/T_comp − 1)); 0 = the paper's.
        #[arg(long, default_value_t = 0.0)]
        cycle_time_weight: f64,
    },
    /// Validate a job (schema, ranges, reachability) without running anything.
    Check {
        /// Job file (TOML).
        #[arg(long)]
        job: PathBuf,
    },
    /// Write the job's setpoints as CSV (input of `robot-proc standalone`).
    Setpoints {
        /// Job file (TOML).
        #[arg(long)]
        job: PathBuf,
        /// Output CSV.
        #[arg(long)]
        out: PathBuf,
    },
}
