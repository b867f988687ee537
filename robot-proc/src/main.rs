//! robot-proc: CLI and glue around the robot library (see `robot_proc::node`).

mod cli;

use std::path::Path;
use std::process::ExitCode;

use clap::Parser;
use ipc_types::job::Job;
use ipc_types::process::{cleanup, init_tracing, read_text, serve_peer};
use ipc_types::{exit_code, Role};
use robot_proc::node::{model_from_job_with, run_standalone, RobotLoop};
use robot_proc::RobotError;

use cli::{Cli, Command};

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_tracing(&cli.log_level);
    ExitCode::from(real_main(cli) as u8)
}

fn fail(prefix: Option<&str>, code: i32, err: &dyn std::error::Error) -> i32 {
    ipc_types::process::fail(Role::Robot, prefix, code, err)
}

/// The robot model `name` for a job; `--model-file` only applies to the flexible model.
fn build_model(
    job: &Job,
    name: &str,
    model_file: Option<&Path>,
) -> Result<Box<dyn robot_proc::RobotSimulator>, RobotError> {
    if let (Some(p), "rigid") = (model_file, name) {
        return Err(RobotError::InvalidParameter {
            name: "--model-file".into(),
            value: p.display().to_string(),
            reason: "a model file applies to the flexible model only, not to --model rigid".into(),
        });
    }
    model_from_job_with(job, name, model_file)
}

fn real_main(cli: Cli) -> i32 {
    match cli.command {
        Command::Run {
            peer,
            model,
            model_file,
        } => {
            let flag = match peer.check(Role::Robot) {
                Ok(f) => f,
                Err(code) => return code,
            };
            let (job, _src) = match Job::load(&peer.job) {
                Ok(j) => j,
                Err(e) => return fail(Some(&peer.prefix), exit_code::BAD_INPUT, &e),
            };
            let name = model
                .or(job.robot.model.clone())
                .unwrap_or_else(|| robot_proc::node::DEFAULT_MODEL.into());
            let robot = match build_model(&job, &name, model_file.as_deref()) {
                Ok(m) => m,
                Err(e) => return fail(Some(&peer.prefix), exit_code::BAD_INPUT, &e),
            };
            tracing::info!(model = name, "robot model built");
            serve_peer(Role::Robot, &peer, flag, &mut RobotLoop::new(robot), |_| {
                exit_code::OK
            })
        }
        Command::Standalone {
            job,
            setpoints,
            forces,
            out,
            model,
            model_file,
        } => {
            let (job, _) = match Job::load(&job) {
                Ok(j) => j,
                Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
            };
            let read = read_text;
            let sp_text = match read(&setpoints) {
                Ok(t) => t,
                Err(e) => {
                    eprintln!("robot-proc: error: {e}");
                    return exit_code::BAD_INPUT;
                }
            };
            let sps =
                match ipc_types::csv::read_setpoints(&setpoints.display().to_string(), &sp_text) {
                    Ok(s) => s,
                    Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
                };
            let fs = match &forces {
                None => Vec::new(),
                Some(p) => match read(p)
                    .map(|t| ipc_types::csv::read_forces(&p.display().to_string(), &t))
                {
                    Ok(Ok(f)) => f,
                    Ok(Err(e)) => return fail(None, exit_code::BAD_INPUT, &e),
                    Err(e) => {
                        eprintln!("robot-proc: error: {e}");
                        return exit_code::BAD_INPUT;
                    }
                },
            };
            let name = model
                .or(job.robot.model.clone())
                .unwrap_or_else(|| robot_proc::node::DEFAULT_MODEL.into());
            let mut robot = match build_model(&job, &name, model_file.as_deref()) {
                Ok(m) => m,
                Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
            };
            let states = match run_standalone(robot.as_mut(), &sps, &fs, job.dt()) {
                Ok(s) => s,
                Err(e) => return fail(None, exit_code::RUN_FAILED, &e),
            };
            let mut text = String::from(ipc_types::csv::TCP_COLUMNS);
            text.push('\n');
            for s in &states {
                text.push_str(&ipc_types::csv::tcp_row(s));
                text.push('\n');
            }
            if let Err(e) = std::fs::write(&out, text) {
                eprintln!("robot-proc: error: cannot write {}: {e}", out.display());
                return exit_code::RUN_FAILED;
            }
            exit_code::OK
        }
        Command::Analyse {
            job,
            model_file,
            q_deg,
            force_n,
            json,
        } => analyse(&job, model_file.as_deref(), q_deg, force_n, json),
        Command::Cleanup { prefix } => cleanup(Role::Robot, &prefix),
    }
}

fn analyse(
    job: &Path,
    model_file: Option<&Path>,
    q_deg: Option<Vec<f64>>,
    force_n: Option<Vec<f64>>,
    json: bool,
) -> i32 {
    let (job, _) = match Job::load(job) {
        Ok(j) => j,
        Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
    };
    let q: [f64; 6] = match q_deg {
        None => robot_proc::node::reference_configuration(&job),
        Some(v) if v.len() == 6 && v.iter().all(|x| x.is_finite()) => {
            [v[0], v[1], v[2], v[3], v[4], v[5]].map(f64::to_radians)
        }
        Some(v) => {
            eprintln!("robot-proc: error: --q-deg needs 6 finite values, got {v:?}");
            return exit_code::BAD_INPUT;
        }
    };
    let wrench = match force_n {
        None => None,
        Some(f) if f.len() == 3 && f.iter().all(|x| x.is_finite()) => Some(robot_proc::Wrench {
            force: nalgebra::Vector3::new(f[0], f[1], f[2]),
            moment: nalgebra::Vector3::zeros(),
        }),
        Some(f) => {
            eprintln!("robot-proc: error: --force-n needs 3 finite values, got {f:?}");
            return exit_code::BAD_INPUT;
        }
    };
    let model = match robot_proc::node::flexible_model_from_job_with(&job, model_file) {
        Ok(m) => m,
        Err(e) => return fail(None, exit_code::BAD_INPUT, &e),
    };
    let a = match robot_proc::flexible::analyse(&model, &q, wrench.as_ref()) {
        Ok(a) => a,
        Err(e) => return fail(None, exit_code::RUN_FAILED, &e),
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&a).unwrap_or_default());
        return exit_code::OK;
    }
    let p = a.tcp_position_m;
    println!(
        "joints (deg)        {:?}",
        a.joint_deg.map(|v| (v * 1e3).round() / 1e3)
    );
    println!(
        "TCP (mm)            ({:.2}, {:.2}, {:.2})",
        p[0] * 1e3,
        p[1] * 1e3,
        p[2] * 1e3
    );
    let g = a.gravity_sag_m;
    println!(
        "gravity sag (mm)    ({:.3}, {:.3}, {:.3})",
        g[0] * 1e3,
        g[1] * 1e3,
        g[2] * 1e3
    );
    let k = a.translational_stiffness_n_per_um;
    println!(
        "TCP stiffness x/y/z {:.3} / {:.3} / {:.3} N/µm (1/C_ii, world)",
        k[0], k[1], k[2]
    );
    println!("compliance (µm/N, µrad/N·m), rows/cols x y z rx ry rz:");
    for row in &a.compliance {
        println!(
            "  {}",
            row.iter()
                .map(|v| format!("{:>10.4}", v * 1e6))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    println!(
        "{:<6} {:>10} {:>9}  dominant DOF",
        "mode", "f (Hz)", "ζ (%)"
    );
    for (i, m) in a.modes.iter().enumerate().take(10) {
        println!(
            "{:<6} {:>10.2} {:>9.2}  {} ({:.0} %)",
            i + 1,
            m.frequency_hz,
            m.damping_ratio * 100.0,
            m.dominant_dof,
            m.dominant_energy_share * 100.0
        );
    }
    if let Some(d) = &a.deflection {
        let t = d.translation_m;
        println!(
            "deflection (µm)     ({:.2}, {:.2}, {:.2}) under F = {:?} N",
            t[0] * 1e6,
            t[1] * 1e6,
            t[2] * 1e6,
            d.force_n
        );
    }
    println!(
        "mass matrix: {}×{} (use --json)",
        a.mass_matrix.len(),
        a.mass_matrix.first().map_or(0, |r| r.len())
    );
    exit_code::OK
}
