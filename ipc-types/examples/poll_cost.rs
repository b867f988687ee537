//! Cost of one empty poll (`Transport::try_recv` over every subscriber) and of one wake-up, on an idle
//! iceoryx2 co-simulation. `cargo run --release -p ipc-types --example poll_cost`.

use std::time::Instant;

use ipc_types::{iox::IoxTransport, names::fresh_prefix, Role, Transport};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let p = fresh_prefix();
    let mut robot = IoxTransport::new(&p, Role::Robot)?;
    let _cutter = IoxTransport::new(&p, Role::Cutter)?;
    let n = 200_000;
    let t0 = Instant::now();
    for _ in 0..n {
        let _ = robot.try_recv()?;
    }
    let poll = t0.elapsed().as_secs_f64() / n as f64;
    let t0 = Instant::now();
    for _ in 0..20_000 {
        robot.wake(Role::Cutter)?;
    }
    let wake = t0.elapsed().as_secs_f64() / 20_000.0;
    println!(
        "empty poll {:.0} ns, wake-up call {:.0} ns",
        poll * 1e9,
        wake * 1e9
    );
    Ok(())
}
