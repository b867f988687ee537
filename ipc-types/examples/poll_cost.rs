//! Unit costs of the transports, in one thread (no cross-core latency, no scheduling): an empty poll of every
//! subscriber, an empty poll of the expected channel only, a TcpState publish to its two subscribers (cutter and
//! optimiser), its receive by one of them, and a wake-up call to an awake peer (skipped by the sleep flag).
//! `cargo run --release -p ipc-types --example poll_cost`.

use std::time::Instant;

use ipc_types::{
    inproc, iox::IoxTransport, names::fresh_prefix, Channel, Header, Message, Role, TcpState,
    Transport,
};

fn per_op(n: usize, mut f: impl FnMut()) -> f64 {
    let t0 = Instant::now();
    for _ in 0..n {
        f();
    }
    t0.elapsed().as_secs_f64() * 1e9 / n as f64
}

fn costs<T: Transport>(name: &str, mut robot: T, mut cutter: T, mut opt: T) {
    let n = 200_000;
    let full = per_op(n, || {
        let _ = cutter.try_recv();
    });
    let one = per_op(n, || {
        let _ = cutter.try_recv_on(Channel::Tcp);
    });
    let m = 100;
    let (mut send, mut recv) = (0.0, 0.0);
    for round in 0..n / m {
        let t0 = Instant::now();
        for k in 0..m {
            let h = Header::new(Role::Robot, 1, (round * m + k) as u64, 0.0);
            let msg = Message::Tcp(TcpState {
                header: h,
                ..Default::default()
            });
            robot.send(&msg).expect("send");
        }
        send += t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        for _ in 0..m {
            let _ = cutter.try_recv_on(Channel::Tcp).expect("receive");
        }
        recv += t0.elapsed().as_secs_f64();
        while opt.try_recv_on(Channel::Tcp).expect("receive").is_some() {}
    }
    let (send, recv) = (send * 1e9 / n as f64, recv * 1e9 / n as f64);
    let wake = per_op(n, || {
        let _ = robot.wake(Role::Cutter);
    });
    println!(
        "{name:9} empty poll all {full:5.0} ns, expected channel {one:4.0} ns; TcpState publish (2 subscribers) \
         {send:4.0} ns, receive {recv:4.0} ns; wake-up of an awake peer {wake:3.0} ns"
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let p = fresh_prefix();
    let robot = IoxTransport::new(&p, Role::Robot)?;
    let cutter = IoxTransport::new(&p, Role::Cutter)?;
    let opt = IoxTransport::new(&p, Role::Optimiser)?;
    costs("iceoryx2", robot, cutter, opt);
    let [o, r, c] = inproc::inproc_set();
    costs("inproc", r, c, o);
    Ok(())
}
