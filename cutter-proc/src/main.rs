//! cutter-proc: CLI and glue around the cutting library (see `cutter_proc::node`).

mod cli;

use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use cutter_proc::node::{engine_from_job, run_standalone, CutterLoop, NodeError};
use ipc_types::job::Job;
use ipc_types::process::{abort_peers, init_tracing, interrupt_flag, print_error, read_text};
use ipc_types::{exit_code, iox::IoxTransport, serve, Endpoint, Role, WaitConfig};

use cli::{Cli, Command};

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_tracing(&cli.log_level);
    ExitCode::from(real_main(cli) as u8)
}

fn fail(prefix: Option<&str>, code: i32, err: &dyn std::error::Error) -> i32 {
    print_error("cutter-proc", err);
    if let Some(p) = prefix {
        abort_peers(p, Role::Cutter, code, &format!("cutter: {err}"));
    }
    code
}

fn default_engine(job: &Job, cli: Option<String>) -> String {
    cli.or(job.cutting.engine.clone())
        .unwrap_or_else(|| cutter_proc::node::DEFAULT_ENGINE.into())
}

fn real_main(cli: Cli) -> i32 {
    match cli.command {
        Command::Run {
            job,
            prefix,
            engine,
            deadline_s,
            spin_us,
            stl,
        } => {
            if let Err(e) = ipc_types::names::validate_prefix(&prefix) {
                eprintln!("cutter-proc: error: {e}");
                return exit_code::BAD_INPUT;
            }
            if !(deadline_s.is_finite() && deadline_s > 0.0 && deadline_s <= 3600.0) {
                eprintln!("cutter-proc: error: --deadline-s {deadline_s} outside (0, 3600] s");
                return exit_code::BAD_INPUT;
            }
            let flag = match interrupt_flag() {
                Ok(f) => f,
                Err(e) => {
                    eprintln!("cutter-proc: error: {e}");
                    return exit_code::RUN_FAILED;
                }
            };
            let (job, _src) = match Job::load(&job) {
                Ok(j) => j,
                Err(e) => return fail(Some(&prefix), exit_code::BAD_INPUT, &e),
            };
            let name = default_engine(&job, engine);
            let engine = match engine_from_job(&job, &name) {
                Ok(m) => m,
                Err(e) => return fail(Some(&prefix), exit_code::BAD_INPUT, &e),
            };
            let transport = match IoxTransport::new(&prefix, Role::Cutter) {
                Ok(t) => t,
                Err(e) => return fail(None, exit_code::RUN_FAILED, &e),
            };
            let wait = WaitConfig {
                deadline: Duration::from_secs_f64(deadline_s),
                spin: Duration::from_micros(spin_us),
                ..Default::default()
            };
            let mut ep = Endpoint::new(transport, wait).with_interrupt(flag);
            let mut lp = CutterLoop { engine };
            tracing::info!(engine = name, prefix, "cutter-proc ready");
            match serve(&mut ep, &mut lp) {
                Ok(()) => match stl.map(|p| lp.engine.export_stl(p.as_path())) {
                    Some(Err(e)) => fail(None, exit_code::RUN_FAILED, &e),
                    _ => exit_code::OK,
                },
                Err(e) => {
                    let code = match &e {
                        NodeError::Cosim(c) => c.exit_code(),
                        NodeError::Engine { .. } => exit_code::RUN_FAILED,
                    };
                    print_error("cutter-proc", &e);
                    if !matches!(
                        e,
                        NodeError::Cosim(ipc_types::CosimError::PeerAborted { .. })
                    ) {
                        ep.send_abort(code, &format!("cutter: {e}"));
                    }
                    code
                }
            }
        }
        Command::Standalone {
            job,
            poses,
            out,
            engine,
            stl,
        } => {
            let (job, _) = match Job::load(&job) {
                Ok(j) => j,
                Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
            };
            let text = match read_text(&poses) {
                Ok(t) => t,
                Err(e) => {
                    eprintln!("cutter-proc: error: {e}");
                    return exit_code::BAD_INPUT;
                }
            };
            let states = match ipc_types::csv::read_tcp(&poses.display().to_string(), &text) {
                Ok(s) => s,
                Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
            };
            let name = default_engine(&job, engine);
            let mut eng = match engine_from_job(&job, &name) {
                Ok(m) => m,
                Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
            };
            let forces = match run_standalone(eng.as_mut(), &states, job.dt()) {
                Ok(f) => f,
                Err(e) => return fail(None, exit_code::RUN_FAILED, &e),
            };
            let mut text = String::from(ipc_types::csv::FORCE_COLUMNS);
            text.push('\n');
            for f in &forces {
                text.push_str(&ipc_types::csv::force_row(f));
                text.push('\n');
            }
            if let Err(e) = std::fs::write(&out, text) {
                eprintln!("cutter-proc: error: cannot write {}: {e}", out.display());
                return exit_code::RUN_FAILED;
            }
            if let Some(p) = stl {
                if let Err(e) = eng.export_stl(&p) {
                    return fail(None, exit_code::RUN_FAILED, &e);
                }
            }
            exit_code::OK
        }
        Command::Cleanup { prefix } => match ipc_types::iox::cleanup_dead_nodes(&prefix) {
            Ok(n) => {
                let files = ipc_types::iox::remove_domain_files_if_unused(&prefix);
                println!(
                    "cleaned {n} dead node(s), removed {} domain file(s)",
                    files.len()
                );
                exit_code::OK
            }
            Err(e) => fail(None, exit_code::BAD_INPUT, &e),
        },
    }
}
