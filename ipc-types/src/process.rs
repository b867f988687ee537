//! Process glue shared by the binaries: the interrupt flag (SIGINT / SIGTERM through `ctrlc`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// Install (once) a SIGINT/SIGTERM handler that raises the returned flag. Endpoints watching the flag fail
/// their receives with [`crate::CosimError::Interrupted`]; the process then tells its peers and exits 130.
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

/// True once an interrupt was requested.
pub fn interrupted() -> bool {
    FLAG.get().is_some_and(|f| f.load(Ordering::SeqCst))
}

/// Help text block on exit codes, shared by the binaries' `--help`.
pub const EXIT_CODES_HELP: &str = "Exit codes:\n  0    success\n  1    run failed (model failure, peer failure or stall, protocol error)\n  2    bad input (CLI, job file, model file, CSV), with file and line\n  130  interrupted (SIGINT/SIGTERM here or in a peer)";

/// Tell the peers of co-simulation `prefix` that `role` gives up, when no endpoint exists yet (bad input found
/// before the transport was set up). Best effort: errors are ignored.
pub fn abort_peers(prefix: &str, role: crate::Role, exit_code: i32, reason: &str) {
    if let Ok(t) = crate::iox::IoxTransport::new(prefix, role) {
        let mut ep = crate::Endpoint::new(t, crate::WaitConfig::default());
        ep.send_abort(exit_code, reason);
    }
}

/// Print an error with its cause chain on stderr, prefixed by the process name.
pub fn print_error(process: &str, err: &dyn std::error::Error) {
    let mut msg = format!("{process}: error: {err}");
    let mut src = err.source();
    while let Some(s) = src {
        let t = s.to_string();
        if !msg.contains(&t) {
            msg.push_str(&format!("\n  caused by: {t}"));
        }
        src = s.source();
    }
    eprintln!("{msg}");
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

/// Read a text file, mapping failure to a message naming it.
pub fn read_text(path: &std::path::Path) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

/// Name of a role's binary (`robot-proc`, …), used in messages.
pub fn process_name(role: crate::Role) -> String {
    format!("{}-proc", role.name())
}

/// Report a failure of `role` (cause chain on stderr) and, when the prefix is known, tell the peers; returns
/// `code` for the caller to exit with.
pub fn fail(
    role: crate::Role,
    prefix: Option<&str>,
    code: i32,
    err: &dyn std::error::Error,
) -> i32 {
    print_error(&process_name(role), err);
    if let Some(p) = prefix {
        abort_peers(p, role, code, &format!("{}: {err}", role.name()));
    }
    code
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
    #[arg(long, default_value_t = 5.0)]
    pub deadline_s: f64,
    /// Busy-poll time before blocking on the wake event (µs). It should exceed the peer's step time (the dexel
    /// cutter takes ≈ 30 µs, the flexible robot ≈ 12 µs): a receiver that blocks at every step pays a wake-up
    /// system call and a reschedule per step (BENCHMARKS.md).
    #[arg(long, default_value_t = 100)]
    pub spin_us: u64,
}

impl PeerArgs {
    /// Check the prefix and the deadline and install the interrupt handler; `Err` carries the exit code.
    pub fn check(&self, role: crate::Role) -> Result<Arc<AtomicBool>, i32> {
        let name = process_name(role);
        if let Err(e) = crate::names::validate_prefix(&self.prefix) {
            eprintln!("{name}: error: {e}");
            return Err(crate::exit_code::BAD_INPUT);
        }
        let d = self.deadline_s;
        if !(d.is_finite() && d > 0.0 && d <= 3600.0) {
            eprintln!("{name}: error: --deadline-s {d} outside (0, 3600] s");
            return Err(crate::exit_code::BAD_INPUT);
        }
        interrupt_flag().map_err(|e| {
            eprintln!("{name}: error: {e}");
            crate::exit_code::RUN_FAILED
        })
    }

    /// Receive timing from the options.
    pub fn wait(&self) -> crate::WaitConfig {
        crate::WaitConfig {
            deadline: std::time::Duration::from_secs_f64(self.deadline_s),
            spin: std::time::Duration::from_micros(self.spin_us),
            ..Default::default()
        }
    }
}

/// Failure of a peer's step loop that may be a co-simulation failure.
pub trait PeerFailure: std::error::Error {
    /// The co-simulation failure, if that is what it is.
    fn cosim(&self) -> Option<&crate::CosimError>;
}

impl PeerFailure for crate::CosimError {
    fn cosim(&self) -> Option<&crate::CosimError> {
        Some(self)
    }
}

/// Join the co-simulation of `args` as `role` and serve `lp` until Shutdown. On failure the error is printed,
/// the peers are told (unless they aborted first) and the exit code is returned. `on_success` runs after a
/// clean shutdown (e.g. to write the machined workpiece) and gives the exit code.
pub fn serve_peer<L>(
    role: crate::Role,
    args: &PeerArgs,
    flag: Arc<AtomicBool>,
    lp: &mut L,
    on_success: impl FnOnce(&mut L) -> i32,
) -> i32
where
    L: crate::StepLoop,
    L::Error: PeerFailure,
{
    let transport = match crate::iox::IoxTransport::new(&args.prefix, role) {
        Ok(t) => t,
        Err(e) => return fail(role, None, crate::exit_code::RUN_FAILED, &e),
    };
    let mut ep = crate::Endpoint::new(transport, args.wait()).with_interrupt(flag);
    tracing::info!(prefix = args.prefix, "{} ready", process_name(role));
    match crate::serve(&mut ep, lp) {
        Ok(()) => on_success(lp),
        Err(e) => {
            let code = e
                .cosim()
                .map_or(crate::exit_code::RUN_FAILED, |c| c.exit_code());
            print_error(&process_name(role), &e);
            // Peers that aborted already know; tell the others.
            if !matches!(e.cosim(), Some(crate::CosimError::PeerAborted { .. })) {
                ep.send_abort(code, &format!("{}: {e}", role.name()));
            }
            code
        }
    }
}

/// `cleanup` subcommand: remove what dead processes of a co-simulation left in shared memory.
pub fn cleanup(role: crate::Role, prefix: &str) -> i32 {
    match crate::iox::cleanup_dead_nodes(prefix) {
        Ok(n) => {
            let files = crate::iox::remove_domain_files_if_unused(prefix);
            println!(
                "cleaned {n} dead node(s), removed {} domain file(s)",
                files.len()
            );
            crate::exit_code::OK
        }
        Err(e) => fail(role, None, crate::exit_code::BAD_INPUT, &e),
    }
}
