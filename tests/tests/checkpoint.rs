//! Checkpoints of the contract (`ControlKind::Save` / `Restore`, runs continued with `reset` = 0 from a given
//! step): a run cut in two at step k, with the peers' state saved there, reproduces the unbroken run bit for
//! bit; restoring the checkpoint (twice) and re-running the second part with the same inputs reproduces its tail
//! bit for bit again. Flexible robot and dexel cutter (the stock carries over), over the in-process transport
//! and over iceoryx2 between real processes.

use std::process::Command;
use std::time::Duration;

use cosim_tests::*;
use ipc_types::{
    iox::IoxTransport, Endpoint, MillingForce, Role, Setpoint, TcpState, Transport, WaitConfig,
};
use optimiser_proc::Cosim;

/// What a step produced, without the headers (run ids differ between runs).
fn values(tcp: &TcpState, f: &MillingForce) -> Vec<u64> {
    let mut v: Vec<f64> = Vec::new();
    v.extend(tcp.position);
    v.extend(tcp.orientation);
    v.extend(tcp.linear_velocity);
    v.extend(tcp.angular_velocity);
    v.extend(f.force);
    v.extend(f.moment);
    v.push(f.max_chip_thickness);
    v.push(f.removed_volume);
    v.push(f64::from(f.in_cut));
    v.into_iter().map(f64::to_bits).collect()
}

/// Run `setpoints[a..b]` numbered from a, from the initial state or continuing; the values of every step.
fn run_part<T: Transport>(
    cosim: &mut Cosim<T>,
    setpoints: &[Setpoint],
    (a, b): (usize, usize),
    reset: bool,
    dt: f64,
) -> Vec<Vec<u64>> {
    let mut out = Vec::new();
    let mut steps = Vec::new();
    cosim
        .run_from(
            a as u64,
            reset,
            (b - a) as u64,
            dt,
            setpoints[a..b].iter().copied(),
            |n, tcp, f| {
                steps.push(n);
                out.push(values(tcp, f));
            },
        )
        .unwrap();
    assert_eq!(steps, (a as u64..b as u64).collect::<Vec<_>>());
    out
}

fn check<T: Transport>(cosim: &mut Cosim<T>, setpoints: &[Setpoint], dt: f64) {
    assert!(cosim.checkpoints(), "both peers declare checkpoints");
    let n = setpoints.len();
    // Inside the cut (the short job's block spans about steps 1900–3500).
    let k = 2600;
    assert!(k < n);
    let whole = run_part(cosim, setpoints, (0, n), true, dt);
    let mut split = run_part(cosim, setpoints, (0, k), true, dt);
    assert!(split.iter().zip(&whole).all(|(a, b)| a == b), "first part");
    cosim.save(1).unwrap();
    split.extend(run_part(cosim, setpoints, (k, n), false, dt));
    assert_eq!(split.len(), n);
    let first_diff = split.iter().zip(&whole).position(|(a, b)| a != b);
    assert_eq!(
        first_diff, None,
        "a run continued at step {k} is the unbroken run"
    );
    for _ in 0..2 {
        cosim.restore(1).unwrap();
        let again = run_part(cosim, setpoints, (k, n), false, dt);
        let first_diff = again.iter().zip(&whole[k..]).position(|(a, b)| a != b);
        assert_eq!(
            first_diff, None,
            "restored at step {k}: the tail of the run"
        );
    }
    // The tail cuts (the stock of the checkpoint has material left to remove)…
    let removed: f64 = whole[k..].iter().map(|v| f64::from_bits(v[20])).sum();
    assert!(removed > 1e-9, "{removed} m³ removed after the checkpoint");
    // …and the state matters: the same tail from the initial state (robot at rest, fresh stock) differs.
    let fresh = run_part(cosim, setpoints, (k, n), true, dt);
    assert_ne!(
        fresh[0], whole[k],
        "a reset run at step {k} is not the continued one"
    );
}

fn short_plan() -> (Vec<Setpoint>, f64) {
    let (j, src) = job::Job::load(&job("tests/jobs/short.toml")).unwrap();
    let (_, plan) = optimiser_proc::workflow::prepare_trajectory(&j, &src).unwrap();
    (plan.setpoints, plan.dt)
}

#[test]
fn checkpoints_reproduce_the_run_in_process() {
    let mut set = InprocSet::start(&job("tests/jobs/short.toml"), "flexible", "dexel").unwrap();
    let (setpoints, dt) = short_plan();
    check(&mut set.cosim, &setpoints, dt);
    set.finish().unwrap();
}

#[test]
fn checkpoints_reproduce_the_run_over_iceoryx2() {
    let p = prefix("ckpt");
    let jp = job("tests/jobs/short.toml");
    let peer = |name: &str| {
        spawn(
            Command::new(bin(name).unwrap())
                .args(["run", "--prefix", &p, "--deadline-s", "20"])
                .arg("--job")
                .arg(&jp),
        )
        .unwrap()
    };
    let (robot, cutter) = (peer("robot-proc"), peer("cutter-proc"));
    let transport = IoxTransport::new(&p, Role::Optimiser).unwrap();
    let ep = Endpoint::new(
        transport,
        WaitConfig {
            startup_deadline: Duration::from_secs(60),
            ..WaitConfig::default()
        },
    );
    let mut cosim = Cosim::connect(ep).unwrap();
    let (setpoints, dt) = short_plan();
    check(&mut cosim, &setpoints, dt);
    cosim.shutdown().unwrap();
    for child in [robot, cutter] {
        let (o, _) = wait_limit(child, Duration::from_secs(30)).unwrap();
        assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    }
    assert!(leftovers(&p).is_empty(), "{:?}", leftovers(&p));
}
