//! Test double: a cutter process that speaks the protocol and answers every TCP state with a constant
//! wrench. Used to check that the launcher swaps processes and that a known force reaches the robot.

use std::process::ExitCode;

use clap::Parser;
use ipc_types::process::serve_peer;
use ipc_types::{
    exit_code, Control, CosimError, Endpoint, Message, MillingForce, Role, StepLoop, Transport,
};

/// Constant-force cutter (test double).
#[derive(Debug, Parser)]
struct Cli {
    /// Co-simulation options (the job file is accepted for protocol compatibility, not read).
    #[command(flatten)]
    peer: job::peer::PeerArgs,
    /// Force on the tool (N, world): fx,fy,fz.
    #[arg(
        long,
        default_value = "0,-100,0",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    force_n: Vec<f64>,
    /// Raise the force from zero with a half-cosine over this time (s); 0 = a step at t = 0.
    #[arg(long, default_value_t = 0.0)]
    ramp_s: f64,
}

struct Constant([f64; 3], f64);

impl StepLoop for Constant {
    type Error = CosimError;
    fn run<T: Transport>(
        &mut self,
        ep: &mut Endpoint<T>,
        start: &Control,
    ) -> Result<u64, CosimError> {
        for n in 0..start.steps {
            let tcp = ep.recv_tcp(n)?;
            let t = tcp.header.time;
            let k = if self.1 > 0.0 && t < self.1 {
                0.5 - 0.5 * (std::f64::consts::PI * t / self.1).cos()
            } else {
                1.0
            };
            let f = MillingForce {
                header: ep.header(n, tcp.header.time),
                force: self.0.map(|c| c * k),
                in_cut: 1,
                ..Default::default()
            };
            ep.send(&Message::Force(f))?;
        }
        Ok(start.steps)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if cli.force_n.len() != 3 {
        eprintln!(
            "const-force-cutter: error: --force-n needs 3 components, got {}",
            cli.force_n.len()
        );
        return ExitCode::from(exit_code::BAD_INPUT as u8);
    }
    let cfg = match cli.peer.config(Role::Cutter) {
        Ok(c) => c,
        Err(code) => return ExitCode::from(code as u8),
    };
    let mut lp = Constant(
        [cli.force_n[0], cli.force_n[1], cli.force_n[2]],
        cli.ramp_s.max(0.0),
    );
    let code = serve_peer(Role::Cutter, &cfg, &mut lp, |_| exit_code::OK);
    ExitCode::from(code as u8)
}
