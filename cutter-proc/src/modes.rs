//! The modes of the cutter-proc binary: `run` (join a co-simulation as its cutter) and `standalone` (pose CSV
//! in, force CSV out). Both check the job first ([`cutter_proc::checks`]); exit codes as in
//! [`ipc_types::process::EXIT_CODES_HELP`].

use std::io::Write;
use std::path::Path;

use cutter_proc::checks::check_job;
use cutter_proc::dexel::stl::StlFrame;
use cutter_proc::node::{run_standalone_each, CutterLoop};
use cutter_proc::setup::engine_from_job;
use ipc_types::process::{refuse_peer, serve_peer};
use ipc_types::{exit_code, Role};
use job::peer::PeerArgs;
use job::{Engine, Job};

fn fail(prefix: Option<&str>, code: i32, err: &dyn std::error::Error) -> i32 {
    ipc_types::process::fail(Role::Cutter, prefix, code, err)
}

/// The engine: the command line's, else the job's `cutting.engine`, else the default (dexel).
fn engine_choice(job: &Job, cli: Option<Engine>) -> Engine {
    cli.or(job.cutting.engine).unwrap_or_default()
}

/// `run`: join the co-simulation of `peer` as its cutter. A job the cutter's check refuses is answered with a
/// refusal to the optimiser's handshake (exit 2); otherwise the engine is built and served, its check reported
/// with Ready. `stl`: write the machined workpiece after a clean shutdown.
pub fn run(peer: &PeerArgs, engine: Option<Engine>, stl: Option<&Path>) -> i32 {
    let cfg = match peer.config(Role::Cutter) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let (job, src) = match Job::load(&peer.job) {
        Ok(j) => j,
        Err(e) => return fail(Some(&cfg.prefix), exit_code::BAD_INPUT, &e),
    };
    let check = match check_job(&job, &src) {
        Ok(c) => c,
        Err(e) => return refuse_peer(Role::Cutter, &cfg, &e),
    };
    let name = engine_choice(&job, engine);
    // An engine the job's values cannot build is a refusal of the job, answered in the handshake.
    let engine = match engine_from_job(&job, name) {
        Ok(m) => m,
        Err(e) => return refuse_peer(Role::Cutter, &cfg, &e),
    };
    tracing::info!(engine = %name, "cutting engine built");
    serve_peer(
        Role::Cutter,
        &cfg,
        &mut CutterLoop::new(engine, check),
        |lp| match stl.map(|p| {
            lp.engine
                .export_stl(p, &StlFrame::mm_in(&job.world_from_program()))
        }) {
            Some(Err(e)) => fail(None, exit_code::RUN_FAILED, &e),
            _ => exit_code::OK,
        },
    )
}

/// `standalone`: the milling forces (CSV `out`) for the TCP states of `poses` (CSV), after the job check.
pub fn standalone(
    job: &Path,
    poses: &Path,
    out: &Path,
    engine: Option<Engine>,
    stl: Option<&Path>,
) -> i32 {
    let (job, src) = match Job::load(job) {
        Ok(j) => j,
        Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
    };
    if let Err(e) = check_job(&job, &src) {
        return fail(None, exit_code::BAD_INPUT, &e);
    }
    // The poses read and the forces written row by row: a long run's TCP file is gigabytes.
    let name = poses.display().to_string();
    let reader = match std::fs::File::open(poses) {
        Ok(f) => std::io::BufReader::with_capacity(1 << 16, f),
        Err(e) => {
            eprintln!("cutter-proc: error: cannot read {name}: {e}");
            return exit_code::BAD_INPUT;
        }
    };
    let rows = match ipc_types::csv::tcp_rows(&name, reader) {
        Ok(r) => r,
        Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
    };
    let mut eng = match engine_from_job(&job, engine_choice(&job, engine)) {
        Ok(m) => m,
        Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
    };
    let file = match std::fs::File::create(out) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("cutter-proc: error: cannot write {}: {e}", out.display());
            return exit_code::RUN_FAILED;
        }
    };
    let mut w = std::io::BufWriter::with_capacity(1 << 16, file);
    let mut write_err = writeln!(w, "{}", ipc_types::csv::FORCE_COLUMNS).err();
    let mut read_err = None;
    let states = rows.map_while(|r| r.map_err(|e| read_err = Some(e)).ok());
    let mut line = String::with_capacity(256);
    let run = run_standalone_each(eng.as_mut(), states, job.dt(), |f| {
        write_err =
            ipc_types::csv::write_line(&mut w, &mut line, |l| ipc_types::csv::push_force_row(l, f))
                .err();
        write_err.is_none()
    });
    if let Some(e) = read_err {
        return fail(None, exit_code::BAD_INPUT, &e);
    }
    if let Err(e) = run {
        return fail(None, exit_code::RUN_FAILED, &e);
    }
    if let Some(e) = write_err.or_else(|| w.flush().err()) {
        eprintln!("cutter-proc: error: cannot write {}: {e}", out.display());
        return exit_code::RUN_FAILED;
    }
    if let Some(p) = stl {
        if let Err(e) = eng.export_stl(p, &StlFrame::mm_in(&job.world_from_program())) {
            return fail(None, exit_code::RUN_FAILED, &e);
        }
    }
    exit_code::OK
}
