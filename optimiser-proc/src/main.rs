//! optimiser-proc: CLI and glue around the optimiser library.

mod cli;

use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use ipc_types::job::Job;
use ipc_types::process::{abort_peers, init_tracing, interrupt_flag, print_error};
use ipc_types::{exit_code, iox::IoxTransport, CosimError, Endpoint, Role, WaitConfig};
use optimiser_proc::record::write_file;
use optimiser_proc::workflow::{prepare, run_single, summary_table, WorkflowError};
use optimiser_proc::Cosim;

use cli::{Cli, Command};

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_tracing(&cli.log_level);
    ExitCode::from(real_main(cli) as u8)
}

fn fail(prefix: Option<&str>, code: i32, err: &dyn std::error::Error) -> i32 {
    print_error("optimiser-proc", err);
    if let Some(p) = prefix {
        abort_peers(p, Role::Optimiser, code, &format!("optimiser: {err}"));
    }
    code
}

fn real_main(cli: Cli) -> i32 {
    match cli.command {
        Command::Check { job } => match Job::load(&job).and_then(|(j, src)| prepare(&j, &src).map(|p| (j, p))) {
            Ok((j, plan)) => {
                println!(
                    "{}: ok ({} steps of {} s, feed {:.2} mm/s, reachable)",
                    job.display(),
                    plan.setpoints.len(),
                    j.dt(),
                    j.feed_rate() * 1e3
                );
                exit_code::OK
            }
            Err(e) => fail(None, exit_code::BAD_INPUT, &e),
        },
        Command::Setpoints { job, out } => {
            let plan = match Job::load(&job).and_then(|(j, src)| prepare(&j, &src)) {
                Ok(p) => p,
                Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
            };
            let mut text = String::from(ipc_types::csv::SETPOINT_COLUMNS);
            text.push('\n');
            for sp in &plan.setpoints {
                text.push_str(&ipc_types::csv::setpoint_row(sp));
                text.push('\n');
            }
            match write_file(&out, &text) {
                Ok(()) => exit_code::OK,
                Err(e) => {
                    eprintln!("optimiser-proc: error: cannot write {}: {e}", out.display());
                    exit_code::RUN_FAILED
                }
            }
        }
        Command::Run { job, prefix, out, deadline_s, startup_s, spin_us, quiet } => {
            if let Err(e) = ipc_types::names::validate_prefix(&prefix) {
                eprintln!("optimiser-proc: error: {e}");
                return exit_code::BAD_INPUT;
            }
            for (name, v) in [("--deadline-s", deadline_s), ("--startup-s", startup_s)] {
                if !(v.is_finite() && v > 0.0 && v <= 3600.0) {
                    eprintln!("optimiser-proc: error: {name} {v} outside (0, 3600] s");
                    return exit_code::BAD_INPUT;
                }
            }
            let flag = match interrupt_flag() {
                Ok(f) => f,
                Err(e) => {
                    eprintln!("optimiser-proc: error: {e}");
                    return exit_code::RUN_FAILED;
                }
            };
            let job_file = job.display().to_string();
            let (job, plan) = match Job::load(&job).and_then(|(j, src)| prepare(&j, &src).map(|p| (j, p))) {
                Ok(x) => x,
                Err(e) => return fail(Some(&prefix), exit_code::BAD_INPUT, &e),
            };
            let transport = match IoxTransport::new(&prefix, Role::Optimiser) {
                Ok(t) => t,
                Err(e) => return fail(None, exit_code::RUN_FAILED, &e),
            };
            let wait = WaitConfig {
                deadline: Duration::from_secs_f64(deadline_s),
                startup_deadline: Duration::from_secs_f64(startup_s),
                spin: Duration::from_micros(spin_us),
                ..Default::default()
            };
            let ep = Endpoint::new(transport, wait).with_interrupt(flag);
            let mut cosim = match Cosim::connect(ep) {
                Ok(c) => c,
                Err(e) => {
                    let code = e.exit_code();
                    print_error("optimiser-proc", &e);
                    abort_peers(&prefix, Role::Optimiser, code, &format!("optimiser: {e}"));
                    return code;
                }
            };
            let bar = if quiet { ProgressBar::hidden() } else { ProgressBar::new(plan.setpoints.len() as u64) };
            bar.set_style(
                ProgressStyle::with_template("{msg:12} [{bar:40}] {pos}/{len} steps ({per_sec}, eta {eta})")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar.set_message("initial");
            let result = run_single(&mut cosim, &job_file, &job, &plan, &out, |n| {
                if n % 256 == 0 {
                    bar.set_position(n);
                }
            });
            bar.finish_and_clear();
            match result {
                Ok(summary) => {
                    print!("{}", summary_table(&summary));
                    println!("results in {}", out.display());
                    match cosim.shutdown() {
                        Ok(()) => exit_code::OK,
                        Err(e) => fail(None, exit_code::RUN_FAILED, &e),
                    }
                }
                Err(e) => {
                    let code = e.exit_code();
                    print_error("optimiser-proc", &e);
                    if !matches!(e, WorkflowError::Cosim(CosimError::PeerAborted { .. })) {
                        cosim.endpoint().send_abort(code, &format!("optimiser: {e}"));
                    }
                    code
                }
            }
        }
    }
}
