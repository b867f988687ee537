//! What every process binary of a co-simulation shares at its command line: the options a peer takes in
//! `run` mode (the launcher passes `--job` and `--prefix`), the interrupt flag (SIGINT / SIGTERM through
//! `ctrlc`) and the log set-up (`tracing`, `RUST_LOG`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

use ipc_types::process::PeerConfig;
use ipc_types::{exit_code, names, Role, WaitConfig};

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// Install (once) a SIGINT/SIGTERM handler that raises the returned flag. Endpoints watching the flag fail
/// their receives with [`ipc_types::CosimError::Interrupted`]; the process then tells its peers and exits 130.
pub fn interrupt_flag() -> Result<Arc<AtomicBool>, String> {
    if let Some(f) = FLAG.get() {
        return Ok(f.clone());
    }
    let flag = Arc::new(AtomicBool::new(false));
    let f2 = flag.clone();
    ctrlc::set_handler(move || f2.store(true, Ordering::SeqCst))
        .map_err(|e| format!("cannot install the SIGINT/SIGTERM handler: {e}"))?;
    let _ = FLAG.set(flag.clone());
    Ok(FLAG.get().cloned().unwrap_or(flag))
}

/// Log to stderr through `tracing`, at `level` unless RUST_LOG says otherwise.
pub fn init_tracing(level: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

/// Options every peer process takes in `run` mode (the launcher passes `--job` and `--prefix`).
#[derive(Debug, Clone, clap::Args)]
pub struct PeerArgs {
    /// Job file (TOML) shared by the process set.
    #[arg(long)]
    pub job: std::path::PathBuf,
    /// Service prefix of the process set.
    #[arg(long)]
    pub prefix: String,
    /// Deadline for a peer's message during a run (s).
    #[arg(long, allow_negative_numbers = true, default_value_t = 5.0)]
    pub deadline_s: f64,
    /// Busy-poll time before blocking on the wake event (µs). It should exceed the peer's step time (the dexel
    /// cutter takes ≈ 30 µs, the flexible robot ≈ 12 µs): a receiver that blocks at every step pays a wake-up
    /// system call and a reschedule per step (BENCHMARKS.md).
    #[arg(long, allow_negative_numbers = true, default_value_t = 100)]
    pub spin_us: u64,
}

impl PeerArgs {
    /// Check the prefix and the deadline and install the interrupt handler: how the peer joins. `Err` carries
    /// the exit code (the error is printed).
    pub fn config(&self, role: Role) -> Result<PeerConfig, i32> {
        let name = role.process_name();
        if let Err(e) = names::validate_prefix(&self.prefix) {
            eprintln!("{name}: error: {e}");
            return Err(exit_code::BAD_INPUT);
        }
        let d = self.deadline_s;
        if !(d.is_finite() && d > 0.0 && d <= 3600.0) {
            eprintln!("{name}: error: --deadline-s {d}: allowed (0, 3600] s");
            return Err(exit_code::BAD_INPUT);
        }
        let interrupt = interrupt_flag().map_err(|e| {
            eprintln!("{name}: error: {e}");
            exit_code::RUN_FAILED
        })?;
        Ok(PeerConfig {
            prefix: self.prefix.clone(),
            wait: WaitConfig {
                deadline: std::time::Duration::from_secs_f64(self.deadline_s),
                spin: std::time::Duration::from_micros(self.spin_us),
                ..Default::default()
            },
            interrupt,
        })
    }
}
