//! robot-proc: the command line around the robot library; `run` joins a co-simulation through the IPC adapter
//! (`robot_proc::node`) after the robot's own check of the job (`robot_proc::checks`).

mod analyse_cli;
mod cli;
mod export_cli;
mod identify_cli;

use std::path::Path;
use std::process::ExitCode;

use clap::Parser;
use ipc_types::process::{cleanup, read_text, refuse_peer, serve_peer};
use ipc_types::{exit_code, Role};
use job::peer::{init_tracing, PeerArgs};
use job::{Job, RobotModel};
use robot_proc::checks::{check_reach, check_reach_with};
use robot_proc::gravity::job_gravity_sag;
use robot_proc::node::{run_standalone_with, RobotLoop};
use robot_proc::setup::{analytic_kinematics, flexible_model_from_job_with, model_from_job_with};
use robot_proc::tool_length::ToolLengths;

use cli::{Cli, Command, StandaloneArgs};

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_tracing(&cli.log_level);
    let code = match cli.command {
        Command::Run {
            peer,
            model,
            model_file,
            coupling,
        } => run(&peer, model, model_file.as_deref(), coupling),
        Command::Standalone(args) => standalone(&args),
        Command::Analyse(args) => analyse_cli::analyse(&args),
        Command::Identify(args) => identify_cli::run(&args),
        Command::Export(args) => export_cli::run(&args),
        Command::Cleanup { prefix } => cleanup(Role::Robot, &prefix),
    };
    ExitCode::from(code as u8)
}

fn fail(prefix: Option<&str>, code: i32, err: &dyn std::error::Error) -> i32 {
    ipc_types::process::fail(Role::Robot, prefix, code, err)
}

/// The model the command line names, else the job's, else the default (flexible).
fn model_choice(cli: Option<RobotModel>, job: &Job) -> RobotModel {
    cli.or(job.robot.model).unwrap_or_default()
}

/// `robot-proc run`: load the job, build the model, check the job (reach along the path), then serve the
/// co-simulation with the check's report, or refuse the job (exit 2) naming the failed check.
fn run(
    peer: &PeerArgs,
    model: Option<RobotModel>,
    model_file: Option<&Path>,
    coupling: robot_proc::node::Coupling,
) -> i32 {
    let cfg = match peer.config(Role::Robot) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let (job, src) = match Job::load(&peer.job) {
        Ok(j) => j,
        Err(e) => return fail(Some(&peer.prefix), exit_code::BAD_INPUT, &e),
    };
    let model = model_choice(model, &job);
    // Only this process reads its model file: a bad one is a refusal of the job, answered in the handshake.
    let mut robot = match model_from_job_with(&job, model, model_file) {
        Ok(m) => m,
        Err(e) => return refuse_peer(Role::Robot, &cfg, &e),
    };
    tracing::info!(%model, "robot model built");
    // A model file's robot is checked with its own kinematics (when the closed-form IK applies to it).
    let own = match (model, model_file) {
        (RobotModel::Flexible, Some(p)) => flexible_model_from_job_with(&job, Some(p))
            .ok()
            .map(|m| analytic_kinematics(&m)),
        _ => None,
    };
    let reach = match &own {
        None => check_reach(&job, &src),
        Some(Ok(kin)) => check_reach_with(&job, &src, kin),
        Some(Err(e)) => {
            tracing::warn!(
                "{e}: no closed-form IK for this robot, its reach is not checked before the run (the model's Newton IK reports an unreachable pose when met)"
            );
            Ok(0)
        }
    };
    let checked = match reach {
        Ok(n) => n,
        Err(e) => return refuse_peer(Role::Robot, &cfg, &e),
    };
    tracing::info!(checked, "robot reaches the path");
    // The static sag the controller compensates (reported apart from the machining error).
    let sag = match job_gravity_sag(&job, &src, robot.as_mut()) {
        Ok(s) => s,
        Err(e) => return refuse_peer(Role::Robot, &cfg, &e),
    };
    if let Some(s) = sag {
        tracing::info!(
            min_um = s.min * 1e6,
            max_um = s.max * 1e6,
            drift_um = s.drift * 1e6,
            compensation = %job.gravity_compensation(),
            "static gravity sag along the path"
        );
    }
    let mut node = RobotLoop::with_check(robot, checked);
    node.gravity_sag = sag.map(|s| [s.min, s.max, s.drift]);
    node.tool_lengths = ToolLengths::from_job(&job);
    node.coupling = coupling;
    serve_peer(Role::Robot, &cfg, &mut node, |_| exit_code::OK)
}

/// `robot-proc standalone`: setpoints CSV (and forces CSV) in, TCP-state CSV out.
fn standalone(a: &StandaloneArgs) -> i32 {
    let (job, _) = match Job::load(&a.job) {
        Ok(j) => j,
        Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
    };
    let sp_text = match read_text(&a.setpoints) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("robot-proc: error: {e}");
            return exit_code::BAD_INPUT;
        }
    };
    let sps = match ipc_types::csv::read_setpoints(&a.setpoints.display().to_string(), &sp_text) {
        Ok(s) => s,
        Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
    };
    let fs = match &a.forces {
        None => Vec::new(),
        Some(p) => {
            match read_text(p).map(|t| ipc_types::csv::read_forces(&p.display().to_string(), &t)) {
                Ok(Ok(f)) => f,
                Ok(Err(e)) => return fail(None, exit_code::BAD_INPUT, &e),
                Err(e) => {
                    eprintln!("robot-proc: error: {e}");
                    return exit_code::BAD_INPUT;
                }
            }
        }
    };
    let model = model_choice(a.model, &job);
    let mut robot = match model_from_job_with(&job, model, a.model_file.as_deref()) {
        Ok(m) => m,
        Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
    };
    let lengths = ToolLengths::from_job(&job);
    let states = match run_standalone_with(robot.as_mut(), &sps, &fs, job.dt(), &lengths) {
        Ok(s) => s,
        Err(e) => return fail(None, exit_code::RUN_FAILED, &e),
    };
    let mut text = String::from(ipc_types::csv::TCP_COLUMNS);
    text.push('\n');
    for s in &states {
        ipc_types::csv::push_tcp_row(&mut text, s);
        text.push('\n');
    }
    if let Err(e) = std::fs::write(&a.out, text) {
        eprintln!("robot-proc: error: cannot write {}: {e}", a.out.display());
        return exit_code::RUN_FAILED;
    }
    exit_code::OK
}
