//! Both transports deliver every message to exactly the subscriber roles of its channel, wake blocked
//! receivers, report liveness, and the iceoryx2 one leaves no file of its prefix behind.

use std::time::{Duration, Instant};

use ipc_types::names::{file_prefix, fresh_prefix};
use ipc_types::*;

fn sp(step: u64) -> Setpoint {
    Setpoint {
        header: Header::new(Role::Optimiser, 1, step, step as f64 * 1e-4),
        feed: 0.0375,
        ..Default::default()
    }
}

fn leftovers(prefix: &str) -> Vec<String> {
    let fp = file_prefix(prefix);
    let mut out = Vec::new();
    for dir in ["/dev/shm", "/tmp/iceoryx2"] {
        visit(std::path::Path::new(dir), &fp, &mut out);
    }
    out
}

fn visit(dir: &std::path::Path, fp: &str, out: &mut Vec<String>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with(fp))
        {
            out.push(p.display().to_string());
        }
        if p.is_dir() {
            visit(&p, fp, out);
        }
    }
}

fn exchange<T: Transport>(opt: T, robot: T, cutter: T) {
    let mut opt = Endpoint::new(opt, WaitConfig::default());
    let mut robot = Endpoint::new(robot, WaitConfig::default());
    let mut cutter = Endpoint::new(cutter, WaitConfig::default());
    for e in [&mut opt, &mut robot, &mut cutter] {
        e.begin_run(1);
    }
    for n in 0..10 {
        opt.send(&Message::Setpoint(sp(n))).unwrap();
    }
    for n in 0..10 {
        let s = robot.recv_setpoint(n).unwrap();
        assert_eq!(s.header.step, n);
        let tcp = TcpState {
            header: robot.header(n, s.header.time),
            position: [n as f64, 0.0, 0.0],
            ..Default::default()
        };
        robot.send(&Message::Tcp(tcp)).unwrap();
        let t = cutter.recv_tcp(n).unwrap();
        assert_eq!(t.position[0], n as f64);
        let f = MillingForce {
            header: cutter.header(n, t.header.time),
            force: [1.0, 2.0, 3.0],
            ..Default::default()
        };
        cutter.send(&Message::Force(f)).unwrap();
        assert_eq!(robot.recv_force(n).unwrap().force, [1.0, 2.0, 3.0]);
        assert_eq!(opt.recv_tcp(n).unwrap().position[0], n as f64);
        assert_eq!(opt.recv_force(n).unwrap().header.step, n);
    }
    // Step mismatch is a protocol error naming the peer and the step.
    opt.send(&Message::Setpoint(sp(12))).unwrap();
    let e = robot.recv_setpoint(10).unwrap_err().to_string();
    assert!(
        e.contains("optimiser") && e.contains("step 10") && e.contains("12"),
        "{e}"
    );
    // Non-finite values are refused.
    let mut bad = sp(0);
    bad.header.run_id = 2;
    bad.position[1] = f64::NAN;
    robot.begin_run(2);
    opt.send(&Message::Setpoint(bad)).unwrap();
    let e = robot.recv_setpoint(0).unwrap_err().to_string();
    assert!(e.contains("position") && e.contains("not finite"), "{e}");
    // A peer speaking another schema version is refused, naming it and the step.
    let mut other = sp(1);
    other.header.run_id = 3;
    other.header.schema_version = SCHEMA_VERSION + 1;
    robot.begin_run(3); // drops the refused message of run 2
    opt.send(&Message::Setpoint(other)).unwrap();
    let e = robot.recv_setpoint(1).unwrap_err().to_string();
    assert!(
        e.contains("optimiser")
            && e.contains("step 1")
            && e.contains(&format!("schema version {}", SCHEMA_VERSION + 1)),
        "{e}"
    );
    // Abort reaches the others.
    cutter.send_abort(1, "dexel failure");
    let e = opt.recv_tcp(99).unwrap_err();
    assert!(
        matches!(
            e,
            CosimError::PeerAborted {
                peer: Role::Cutter,
                exit_code: 1,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn inproc_exchange() {
    let [o, r, c] = inproc::inproc_set();
    exchange(o, r, c);
}

#[test]
fn iox_exchange_and_cleanup() {
    let prefix = fresh_prefix();
    {
        let o = iox::IoxTransport::new(&prefix, Role::Optimiser).unwrap();
        let r = iox::IoxTransport::new(&prefix, Role::Robot).unwrap();
        let c = iox::IoxTransport::new(&prefix, Role::Cutter).unwrap();
        assert!(
            !leftovers(&prefix).is_empty(),
            "iceoryx2 files must carry the co-simulation prefix"
        );
        exchange(o, r, c);
    }
    assert_eq!(leftovers(&prefix), Vec::<String>::new());
}

#[test]
fn timeout_names_peer_and_does_not_spin_forever() {
    let [o, r, _c] = inproc::inproc_set();
    let wait = WaitConfig {
        deadline: Duration::from_millis(300),
        ..Default::default()
    };
    let mut robot = Endpoint::new(r, wait);
    let _keep = o;
    let t0 = Instant::now();
    let e = robot.recv_setpoint(0).unwrap_err();
    assert!(t0.elapsed() >= Duration::from_millis(300));
    assert!(
        matches!(
            e,
            CosimError::PeerTimeout {
                peer: Role::Optimiser,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn dead_peer_detected_before_deadline() {
    let [o, r, c] = inproc::inproc_set();
    let wait = WaitConfig {
        deadline: Duration::from_secs(30),
        ..Default::default()
    };
    let mut robot = Endpoint::new(r, wait);
    let _o = o;
    drop(c);
    let e = robot.recv_force(0).unwrap_err();
    assert!(
        matches!(
            e,
            CosimError::PeerDied {
                peer: Role::Cutter,
                ..
            }
        ),
        "{e}"
    );
}

/// The cutter side of [`wakes_and_aborts`]: after 200 ms, either a step's force with its wake-up or an abort;
/// the transport stays alive until `done`.
fn cutter_after_pause<U: Transport>(
    cutter: impl FnOnce() -> U + Send + 'static,
    abort: bool,
    done: std::sync::mpsc::Receiver<()>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let mut c = Endpoint::new(cutter(), WaitConfig::default());
        c.begin_run(1);
        std::thread::sleep(Duration::from_millis(200));
        if abort {
            c.send_abort(1, "engine failure");
        } else {
            let f = MillingForce {
                header: c.header(0, 0.0),
                force: [4.0, 5.0, 6.0],
                ..Default::default()
            };
            c.send_step(&Message::Force(f), Role::Robot, 0, false)
                .unwrap();
        }
        let _ = done.recv_timeout(Duration::from_secs(30));
    })
}

/// (1) A receiver blocked on its wake event (no spin, 20 s blocking slices) is woken by the sender's wake-up
/// at once, not by the end of its slice: the sleep-flag protocol loses no wake-up. (2) A receiver spinning on
/// one channel (10 s of spin) still sees an abort notice on another one promptly. `make` gives a robot
/// transport and the maker of its cutter peer (called in the cutter's thread).
fn wakes_and_aborts<T: Transport, U: Transport, F: FnOnce() -> U + Send + 'static>(
    make: impl Fn() -> (T, F),
) {
    for (abort, spin) in [(false, Duration::ZERO), (true, Duration::from_secs(10))] {
        let wait = WaitConfig {
            spin,
            slice: Duration::from_secs(20),
            deadline: Duration::from_secs(30),
            ..Default::default()
        };
        let (robot, make_cutter) = make();
        let mut robot = Endpoint::new(robot, wait);
        robot.begin_run(1);
        let (tx, rx) = std::sync::mpsc::channel();
        let h = cutter_after_pause(make_cutter, abort, rx);
        let t0 = Instant::now();
        let r = robot.recv_force(0);
        let waited = t0.elapsed();
        tx.send(()).unwrap();
        h.join().unwrap();
        if abort {
            assert!(
                matches!(
                    r,
                    Err(CosimError::PeerAborted {
                        peer: Role::Cutter,
                        ..
                    })
                ),
                "{r:?}"
            );
        } else {
            assert_eq!(r.unwrap().force, [4.0, 5.0, 6.0]);
        }
        assert!(
            waited >= Duration::from_millis(150) && waited < Duration::from_secs(5),
            "abort {abort}: waited {waited:?}"
        );
    }
}

#[test]
fn inproc_wakes_and_aborts() {
    wakes_and_aborts(|| {
        let [_o, r, c] = inproc::inproc_set();
        (r, move || c)
    });
}

#[test]
fn iox_wakes_and_aborts() {
    let prefix = fresh_prefix();
    {
        let _o = iox::IoxTransport::new(&prefix, Role::Optimiser).unwrap();
        wakes_and_aborts(|| {
            let p = prefix.clone();
            (
                iox::IoxTransport::new(&prefix, Role::Robot).unwrap(),
                move || iox::IoxTransport::new(&p, Role::Cutter).unwrap(),
            )
        });
    }
    assert_eq!(leftovers(&prefix), Vec::<String>::new());
}
