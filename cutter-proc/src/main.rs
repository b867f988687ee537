//! cutter-proc: parse the command line and dispatch to the modes (`modes.rs`) built on the cutting library
//! (`cutter_proc`).

mod cli;
mod modes;

use std::process::ExitCode;

use clap::Parser;
use ipc_types::process::cleanup;
use ipc_types::Role;
use job::peer::init_tracing;

use cli::{Cli, Command};

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_tracing(&cli.log_level);
    let code = match cli.command {
        Command::Run { peer, engine, stl } => modes::run(&peer, engine, stl.as_deref()),
        Command::Standalone {
            job,
            poses,
            out,
            engine,
            stl,
        } => modes::standalone(&job, &poses, &out, engine, stl.as_deref()),
        Command::Cleanup { prefix } => cleanup(Role::Cutter, &prefix),
    };
    ExitCode::from(code as u8)
}
