//! cutter-proc: CLI and glue around the cutting library (see `cutter_proc::node`).

mod cli;

use std::process::ExitCode;

use clap::Parser;
use cutter_proc::node::{engine_from_job, run_standalone, CutterLoop};
use ipc_types::job::Job;
use ipc_types::process::{cleanup, init_tracing, read_text, serve_peer};
use ipc_types::{exit_code, Role};

use cli::{Cli, Command};

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_tracing(&cli.log_level);
    ExitCode::from(real_main(cli) as u8)
}

fn fail(prefix: Option<&str>, code: i32, err: &dyn std::error::Error) -> i32 {
    ipc_types::process::fail(Role::Cutter, prefix, code, err)
}

fn default_engine(job: &Job, cli: Option<String>) -> String {
    cli.or(job.cutting.engine.clone())
        .unwrap_or_else(|| cutter_proc::node::DEFAULT_ENGINE.into())
}

fn real_main(cli: Cli) -> i32 {
    match cli.command {
        Command::Run { peer, engine, stl } => {
            let flag = match peer.check(Role::Cutter) {
                Ok(f) => f,
                Err(code) => return code,
            };
            let (job, _src) = match Job::load(&peer.job) {
                Ok(j) => j,
                Err(e) => return fail(Some(&peer.prefix), exit_code::BAD_INPUT, &e),
            };
            let name = default_engine(&job, engine);
            let engine = match engine_from_job(&job, &name) {
                Ok(m) => m,
                Err(e) => return fail(Some(&peer.prefix), exit_code::BAD_INPUT, &e),
            };
            tracing::info!(engine = name, "cutting engine built");
            serve_peer(
                Role::Cutter,
                &peer,
                flag,
                &mut CutterLoop { engine },
                |lp| match stl.map(|p| lp.engine.export_stl(p.as_path())) {
                    Some(Err(e)) => fail(None, exit_code::RUN_FAILED, &e),
                    _ => exit_code::OK,
                },
            )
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
        Command::Cleanup { prefix } => cleanup(Role::Cutter, &prefix),
    }
}
