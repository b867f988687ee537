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
