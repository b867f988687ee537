//! Test double: a robot process with a deliberately small reach — a sphere of `--reach-mm` around its base —
//! that runs its own reach check of the job before the first step (as every robot process must) and otherwise
//! follows the setpoints exactly (TCP = setpoint). Used to show that a swapped-in robot's own check, not the
//! bundled TX200's, decides and reaches the user located in the job file (exit 2).

use std::process::ExitCode;

use clap::Parser;
use ipc_types::process::{fail, refuse_peer, serve_peer};
use ipc_types::{
    exit_code, Control, CosimError, Endpoint, Message, ReadyReport, Role, StepLoop, TcpState,
    Transport,
};
use job::peer::PeerArgs;
use job::{Job, JobError, JobSource};

/// Small-reach robot (test double).
#[derive(Debug, Parser)]
struct Cli {
    #[command(flatten)]
    peer: PeerArgs,
    /// Reach of this robot: largest distance of the TCP from the base origin (mm).
    #[arg(long, default_value_t = 1000.0)]
    reach_mm: f64,
}

/// Every path point within `reach` (m) of the robot base, or the located error of the first one beyond.
fn check_reach(job: &Job, src: &JobSource, reach: f64) -> Result<u64, JobError> {
    let base = job.world_from_base().translation.vector;
    let points = job.path_points();
    for (i, p) in points.iter().enumerate() {
        let d = (nalgebra::Vector3::from(*p) - base).norm();
        if d > reach {
            return Err(JobError::invalid(
                src,
                job.path_key(i == 0),
                format!(
                    "(path point {:.1}, {:.1}, {:.1} mm, {:.1} mm from the base)",
                    p[0] * 1e3,
                    p[1] * 1e3,
                    p[2] * 1e3,
                    d * 1e3
                ),
                format!(
                    "points within the reach of this robot, {:.1} mm",
                    reach * 1e3
                ),
            ));
        }
    }
    Ok(points.len() as u64)
}

/// Follows the setpoints exactly.
struct Follower {
    checked: u64,
}

impl StepLoop for Follower {
    type Error = CosimError;
    fn run<T: Transport>(
        &mut self,
        ep: &mut Endpoint<T>,
        start: &Control,
    ) -> Result<u64, CosimError> {
        for n in 0..start.steps {
            if n > 0 {
                ep.recv_force(n - 1)?;
            }
            let sp = ep.recv_setpoint(n)?;
            let tcp = TcpState {
                header: ep.header(n, sp.header.time),
                position: sp.position,
                orientation: sp.orientation,
                linear_velocity: sp.linear_velocity,
                angular_velocity: sp.angular_velocity,
                machine: sp.machine,
            };
            ep.send_step(&Message::Tcp(tcp), Role::Cutter, n, n + 1 == start.steps)?;
        }
        if start.steps > 0 {
            ep.recv_force(start.steps - 1)?;
        }
        Ok(start.steps)
    }

    fn ready_report(&self) -> ReadyReport {
        ReadyReport {
            checked_samples: self.checked,
            ..Default::default()
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let cfg = match cli.peer.config(Role::Robot) {
        Ok(c) => c,
        Err(code) => return ExitCode::from(code as u8),
    };
    if !(cli.reach_mm.is_finite() && cli.reach_mm > 0.0) {
        eprintln!(
            "small-reach-robot: error: --reach-mm {}: allowed > 0",
            cli.reach_mm
        );
        return ExitCode::from(exit_code::BAD_INPUT as u8);
    }
    let (job, src) = match Job::load(&cli.peer.job) {
        Ok(j) => j,
        Err(e) => {
            let code = fail(Role::Robot, Some(&cfg.prefix), exit_code::BAD_INPUT, &e);
            return ExitCode::from(code as u8);
        }
    };
    let code = match check_reach(&job, &src, cli.reach_mm * 1e-3) {
        Ok(checked) => serve_peer(Role::Robot, &cfg, &mut Follower { checked }, |_| {
            exit_code::OK
        }),
        Err(e) => refuse_peer(Role::Robot, &cfg, &e),
    };
    ExitCode::from(code as u8)
}
