//! Command line of optimiser-proc.

use std::path::PathBuf;
use std::time::Duration;

use clap::{Parser, Subcommand};
use ipc_types::WaitConfig;
use job::{Job, Stage};
use optimiser_proc::compensation::CompensationMethod;
use optimiser_proc::config::RunSettings;
use optimiser_proc::line_search::LineSearch;
use optimiser_proc::workflow::sets::Speculate;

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

/// How the optimiser joins a process set (robot-proc and cutter-proc started with the same prefix and job).
#[derive(Debug, Clone, clap::Args)]
pub struct ConnectArgs {
    /// Job file (TOML) shared by the process set.
    #[arg(long)]
    pub job: PathBuf,
    /// Service prefix of the process set.
    #[arg(long)]
    pub prefix: String,
    /// Deadline for a peer's message during a run (s).
    #[arg(long, allow_negative_numbers = true, default_value_t = 5.0)]
    pub deadline_s: f64,
    /// Deadline for the peers to answer the handshake, their checks of the job included (s).
    #[arg(long, allow_negative_numbers = true, default_value_t = 30.0)]
    pub startup_s: f64,
    /// Busy-poll time before blocking on the wake event (µs); the optimiser is off the critical path.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0)]
    pub spin_us: u64,
}

/// Options of `run` beyond the connection.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// Results folder (created).
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Last stage to run.
    #[arg(long, value_enum, default_value_t = Stage::Optimised)]
    pub until: Stage,
    /// Moving-average window(s) of the troubled-area detection (ms of trajectory time). Several values run the
    /// window-size study (paper §3): one feedrate optimisation per window, tabulated in window_study.csv; the
    /// best becomes the optimised stage.
    #[arg(
        long,
        allow_negative_numbers = true,
        value_delimiter = ',',
        default_value = "100"
    )]
    pub windows_ms: Vec<f64>,
    /// Feed bounds of the local levels as fractions of the nominal feed: lo,hi.
    #[arg(
        long,
        allow_negative_numbers = true,
        value_delimiter = ',',
        default_value = "0.5,1.5"
    )]
    pub feed_bounds: Vec<f64>,
    /// Objective evaluations allowed to Nelder–Mead.
    #[arg(long, allow_negative_numbers = true, default_value_t = 16)]
    pub max_evaluations: usize,
    /// Weight of the cycle time in the feedrate objective, f = e_acc·(1 + w·(T/T_comp − 1)); 0 = the paper's.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub cycle_time_weight: f64,
    /// Update law of the compensation stage, overriding the job's `compensation.method` (default ilc):
    /// model-based ILC (identified from the runs, with a line search) or the paper's mirroring.
    #[arg(long, value_enum)]
    pub compensation: Option<CompensationMethod>,
    /// Step lengths of the ILC's line search after a rejected α = 1, overriding the job's
    /// `compensation.line_search` (default halving): α = ½, ¼, or the secant of the rejected trial.
    #[arg(long, value_enum)]
    pub line_search: Option<LineSearch>,
    /// Run CSVs of long runs: keep every step where the tool cuts and every N-th step elsewhere (N ≥ 1).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub record_every: u64,
    /// Run every co-simulation from the initial state to its end. By default a run starts at a checkpoint of a
    /// reference run before its first changed setpoint (where the peers keep checkpoints), a re-compensation
    /// trial of the feedrate stage stops once it can no longer beat the run it is tried against, and a run
    /// stops where it has rejoined its reference, the reference's rest spliced in (within 5 µm where nothing is
    /// measured any more, 0.1 µm before a later cut): the same stage results, fewer steps.
    #[arg(long)]
    pub full_runs: bool,
    /// Keep the actual TCP states of each stage's run as `tcp_<stage>.csv` (the launcher then cuts each stage's
    /// part, `part_<stage>.stl`, beside the final `part.stl`).
    #[arg(long)]
    pub stage_parts: bool,
    /// Process sets to drive at once: the one of `--prefix P` and N − 1 helper sets of prefixes P-2 … P-N, each
    /// a robot and a cutter started with the same job (`scripts/cosim.sh --jobs N` starts them). The
    /// compensation stage tries its line-search steps on several sets at once; the results are the same for
    /// every N.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=16))]
    pub jobs: u64,
    /// With several sets, when a line search runs its next steps beside its first: `auto` on every search where
    /// the machine has more cores than twice the sets, else only after a search rejected its α = 1; `always`.
    #[arg(long, value_enum, default_value_t = Speculate::Auto)]
    pub speculate: Speculate,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Drive the correction workflow over a process set.
    Run {
        #[command(flatten)]
        connect: ConnectArgs,
        #[command(flatten)]
        run: RunArgs,
    },
    /// Check a job with the whole process set, without running a step: the job file and its trajectory here,
    /// the robot's reach and the cutter's engagement in those processes (each reports in the handshake).
    Check {
        #[command(flatten)]
        connect: ConnectArgs,
    },
    /// Check the job file, its G-code program and its trajectory here, without a process set; silent when it is
    /// valid. `scripts/cosim.sh` runs it before starting the processes, so that a bad job file is reported once.
    Validate {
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

impl ConnectArgs {
    /// Receive timing, after checking the prefix and the deadlines (the message of a bad value on `Err`).
    pub fn wait(&self) -> Result<WaitConfig, String> {
        ipc_types::names::validate_prefix(&self.prefix)?;
        for (name, v) in [
            ("--deadline-s", self.deadline_s),
            ("--startup-s", self.startup_s),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 3600.0) {
                return Err(format!("{name} {v}: allowed (0, 3600] s"));
            }
        }
        Ok(WaitConfig {
            deadline: Duration::from_secs_f64(self.deadline_s),
            startup_deadline: Duration::from_secs_f64(self.startup_s),
            spin: Duration::from_micros(self.spin_us),
            ..Default::default()
        })
    }
}

impl RunArgs {
    /// Check every option (the message of a bad value on `Err`).
    pub fn validate(&self) -> Result<(), String> {
        let w = self.cycle_time_weight;
        if !(w.is_finite() && (0.0..=100.0).contains(&w)) {
            return Err(format!("--cycle-time-weight {w}: allowed 0..=100"));
        }
        let windows = &self.windows_ms;
        if windows.is_empty()
            || windows
                .iter()
                .any(|w| !(w.is_finite() && *w >= 0.0 && *w <= 10_000.0))
        {
            return Err(format!(
                "--windows-ms {windows:?}: each window must be in [0, 10000] ms"
            ));
        }
        let b = &self.feed_bounds;
        if b.len() != 2 || !(b[0] > 0.0 && b[0] <= 1.0 && b[1] >= 1.0 && b[1] <= 5.0 && b[0] < b[1])
        {
            return Err(format!(
                "--feed-bounds {b:?}: need lo,hi with 0 < lo ≤ 1 ≤ hi ≤ 5 and lo < hi"
            ));
        }
        if !(1..=10_000).contains(&self.max_evaluations) {
            return Err(format!(
                "--max-evaluations {}: allowed 1..=10000",
                self.max_evaluations
            ));
        }
        Ok(())
    }

    /// The run's settings for `job` (options checked by [`Self::validate`]).
    pub fn settings(&self, job: &Job) -> RunSettings {
        let windows: Vec<f64> = self.windows_ms.iter().map(|w| w * 1e-3).collect();
        let b = &self.feed_bounds;
        let mut settings = RunSettings::new(
            job,
            self.until,
            &windows,
            [b[0], b[1]],
            self.max_evaluations,
            self.cycle_time_weight,
        );
        if let Some(m) = self.compensation {
            settings.workflow.compensation.method = m;
        }
        if let Some(l) = self.line_search {
            settings.workflow.compensation.line_search = l;
        }
        settings.workflow.record_every = usize::try_from(self.record_every).unwrap_or(usize::MAX);
        settings.workflow.checkpoints = !self.full_runs;
        settings.workflow.stage_parts = self.stage_parts;
        settings
    }
}
