//! Process glue shared by the peer binaries: reporting a failure (cause chain on stderr, abort to the peers),
//! serving the co-simulation until Shutdown, refusing a job whose checks failed, and cleaning up after dead
//! processes. What is command-line specific (clap options, the interrupt handler, the log set-up) lives in the
//! job crate's `peer` module.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use crate::endpoint::{exit_code, refuse, serve, CosimError, Endpoint, StepLoop, WaitConfig};
use crate::names::Role;
use crate::transport::iox::{self, IoxTransport};

/// Help text block on exit codes, shared by the binaries' `--help`.
pub const EXIT_CODES_HELP: &str = "Exit codes:\n  0    success\n  1    run failed (model failure, peer failure or stall, protocol error)\n  2    bad input (CLI, job file, model file, CSV, a check of the job by any process), with file and line\n  130  interrupted (SIGINT/SIGTERM here or in a peer)";

/// Blocks of at least this size (bytes) are mapped for themselves and unmapped when freed
/// ([`bound_heap_retention`]).
pub const HEAP_MMAP_THRESHOLD: usize = 1 << 20;

/// Make freed memory go back to the system, so a long workflow's resident memory follows what it holds
/// (glibc only; elsewhere nothing changes). Call first in `main`, before any thread starts.
///
/// By default glibc raises its mmap threshold to the size of each large block freed (up to 32 MiB) and gives each
/// thread an arena of its own: a workflow that holds run after run of per-step samples (Vecs of tens of MB grown
/// by doubling) and builds figures and ILC updates on threads keeps those blocks in the heap and the arenas after
/// they are freed. Here blocks of [`HEAP_MMAP_THRESHOLD`] and more are always mapped (freed, they are unmapped;
/// grown, `mremap` moves no bytes) and every thread shares one arena. Only memory changes, no result: a
/// 2.6 M-step workflow's optimiser peaked at 63 MB instead of 83 MB, the 10-minute program's at 1.25 GB
/// (BENCHMARKS.md, "The allocator's retention").
pub fn bound_heap_retention() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const THRESHOLD: libc::c_int = HEAP_MMAP_THRESHOLD as libc::c_int;
        // SAFETY: mallopt only sets two parameters of the allocator; it is called before any thread exists.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, THRESHOLD);
            libc::mallopt(libc::M_ARENA_MAX, 1);
        }
    }
}

/// Tell the peers of co-simulation `prefix` that `role` gives up, when no endpoint exists yet (bad input found
/// before the transport was set up). Best effort: errors are ignored.
pub fn abort_peers(prefix: &str, role: Role, exit_code: i32, reason: &str) {
    if let Ok(t) = IoxTransport::new(prefix, role) {
        let mut ep = Endpoint::new(t, WaitConfig::default());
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

/// Read a text file, mapping failure to a message naming it.
pub fn read_text(path: &std::path::Path) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))
}

/// Report a failure of `role` (cause chain on stderr) and, when the prefix is known, tell the peers; returns
/// `code` for the caller to exit with.
pub fn fail(role: Role, prefix: Option<&str>, code: i32, err: &dyn std::error::Error) -> i32 {
    print_error(&role.process_name(), err);
    if let Some(p) = prefix {
        abort_peers(p, role, code, &format!("{}: {err}", role.name()));
    }
    code
}

/// Failure of a peer's step loop that may be a co-simulation failure.
pub trait PeerFailure: std::error::Error {
    /// The co-simulation failure, if that is what it is.
    fn cosim(&self) -> Option<&CosimError>;
}

impl PeerFailure for CosimError {
    fn cosim(&self) -> Option<&CosimError> {
        Some(self)
    }
}

/// How a peer joins a co-simulation: its service prefix, receive timing and interrupt flag.
#[derive(Debug, Clone)]
pub struct PeerConfig {
    /// Service prefix of the process set.
    pub prefix: String,
    /// Receive timing.
    pub wait: WaitConfig,
    /// Raised on SIGINT / SIGTERM.
    pub interrupt: Arc<AtomicBool>,
}

impl PeerConfig {
    fn endpoint(&self, role: Role) -> Result<Endpoint<IoxTransport>, i32> {
        match IoxTransport::new(&self.prefix, role) {
            Ok(t) => Ok(Endpoint::new(t, self.wait).with_interrupt(self.interrupt.clone())),
            Err(e) => Err(fail(role, None, e.exit_code(), &e)),
        }
    }
}

/// Join the co-simulation of `cfg` as `role` and serve `lp` until Shutdown. On failure the error is printed,
/// the peers are told (unless they aborted first) and the exit code is returned. `on_success` runs after a
/// clean shutdown (e.g. to write the machined workpiece) and gives the exit code.
pub fn serve_peer<L>(
    role: Role,
    cfg: &PeerConfig,
    lp: &mut L,
    on_success: impl FnOnce(&mut L) -> i32,
) -> i32
where
    L: StepLoop,
    L::Error: PeerFailure,
{
    let mut ep = match cfg.endpoint(role) {
        Ok(ep) => ep,
        Err(code) => return code,
    };
    tracing::info!(prefix = cfg.prefix, "{} ready", role.process_name());
    match serve(&mut ep, lp) {
        Ok(()) => on_success(lp),
        Err(e) => {
            let code = e.cosim().map_or(exit_code::RUN_FAILED, |c| c.exit_code());
            // A peer that aborted on bad input printed its reason itself (or the optimiser relays it): say it
            // once, not once per process.
            match e.cosim() {
                Some(CosimError::PeerAborted { exit_code: 2, .. }) => {
                    tracing::info!("{}: {e}", role.process_name())
                }
                _ => print_error(&role.process_name(), &e),
            }
            // Peers that aborted already know; tell the others.
            if !matches!(e.cosim(), Some(CosimError::PeerAborted { .. })) {
                ep.send_abort(code, &format!("{}: {e}", role.name()));
            }
            code
        }
    }
}

/// Join the co-simulation of `cfg` as `role` to refuse its job: `err` is the located error of a check this
/// process owns. It is printed here, sent to the optimiser as the answer to its handshake, and the process
/// exits 2.
pub fn refuse_peer(role: Role, cfg: &PeerConfig, err: &dyn std::error::Error) -> i32 {
    let delivered = match cfg.endpoint(role) {
        Ok(mut ep) => refuse(&mut ep, &err.to_string()).is_ok(),
        Err(_) => false,
    };
    // The optimiser prints a delivered refusal (`<process> refused the job: …`): print it here only if it
    // reached nobody, so that the user reads it once.
    if delivered {
        tracing::info!("{}: refused the job: {err}", role.process_name());
    } else {
        print_error(&role.process_name(), err);
    }
    exit_code::BAD_INPUT
}

/// `cleanup` subcommand: remove what dead processes of a co-simulation left in shared memory. Exits 2 (after
/// cleaning the dead ones) when a live node of the prefix remains: the prefix is in use by a running set, which
/// is what the launcher probes before it starts one.
pub fn cleanup(role: Role, prefix: &str) -> i32 {
    match iox::cleanup_dead_nodes(prefix) {
        Ok(n) => {
            if let Err(e) = iox::check_prefix_free(prefix) {
                return fail(role, None, e.exit_code(), &e);
            }
            let files = iox::remove_domain_files_if_unused(prefix);
            println!(
                "cleaned {n} dead node(s), removed {} domain file(s)",
                files.len()
            );
            exit_code::OK
        }
        Err(e) => fail(role, None, exit_code::BAD_INPUT, &e),
    }
}
