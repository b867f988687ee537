//! Several process sets under one optimiser (issue 16, `scripts/cosim.sh --jobs N`,
//! `optimiser_proc::workflow::sets`), every line search speculating (`--speculate always`): the paper case's
//! compensation stage — a line search whose three steps are all rejected, two of them run at once — gives
//! byte-identical results with one and with two sets; a helper set's peer killed with -9 is named, the launcher
//! exits 1 and no shared memory of either set remains; a bad `--jobs` exits 2; over the in-process transport,
//! helper sets whose every speculative run is cancelled (each α = 1 accepted) change nothing either.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use cosim_tests::*;

const PAPER: &str = "optimiser-proc/jobs/paper-case.toml";
const LIMIT: Duration = Duration::from_secs(400);

/// The launcher on the paper case with `--jobs N`, prefix `p`, into `out`.
fn launcher(p: &str, out: &Path, jobs: &str, extra: &[&str]) -> std::process::Child {
    let mut cmd = Command::new("bash");
    cmd.arg(root().join("scripts/cosim.sh"))
        .arg("--job")
        .arg(job(PAPER))
        .arg("--out")
        .arg(out)
        .args(["--no-build", "--prefix", p, "--jobs", jobs, "--"])
        .args(extra);
    cmd.env(
        "COSIM_BIN_DIR",
        bin("robot-proc").unwrap().parent().unwrap(),
    );
    spawn(&mut cmd).unwrap()
}

/// Every file of a results folder but the wall times (timings.json), by name.
fn results(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.path().is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != "timings.json")
        .map(|n| {
            let b = std::fs::read(dir.join(&n)).unwrap();
            (n, b)
        })
        .collect()
}

#[test]
fn one_and_two_process_sets_give_identical_results() {
    let mut got = Vec::new();
    for jobs in ["1", "2"] {
        let p = prefix(&format!("sets{jobs}x"));
        let out = scratch(&format!("sets{jobs}"));
        let child = launcher(
            &p,
            &out,
            jobs,
            &["--quiet", "--until", "compensated", "--speculate", "always"],
        );
        let (o, _) = wait_limit(child, LIMIT).unwrap();
        assert_eq!(code(&o), Some(0), "--jobs {jobs}: {}", stderr(&o));
        for q in [p.clone(), format!("{p}-2")] {
            assert!(leftovers(&q).is_empty(), "{:?}", leftovers(&q));
        }
        got.push(results(&out));
    }
    let (one, two) = (&got[0], &got[1]);
    assert_eq!(
        one.keys().collect::<Vec<_>>(),
        two.keys().collect::<Vec<_>>(),
        "the same files"
    );
    for (name, bytes) in one {
        assert!(bytes == &two[name], "{name} differs between --jobs 1 and 2");
    }
    // The case exercises both paths: an accepted first step, and rejected steps taken from the helper.
    let s: serde_json::Value = serde_json::from_slice(&one["summary.json"]).unwrap();
    let runs = s["runs"].as_array().unwrap();
    let acc: Vec<f64> = runs
        .iter()
        .map(|r| r["accumulated_error_mm2"].as_f64().unwrap())
        .collect();
    assert!(acc.len() >= 4, "{acc:?}");
    assert!(acc[1] < acc[0], "iteration 1 accepted: {acc:?}");
    assert!(
        acc[2..].iter().all(|a| *a >= acc[1]),
        "the later steps rejected: {acc:?}"
    );
}

#[test]
fn a_killed_helper_peer_is_named_and_everything_stops() {
    let p = prefix("setsk");
    let out = scratch("setsk");
    let child = launcher(&p, &out, "2", &["--quiet", "--until", "compensated"]);
    // Wait until the helper set's cutter runs, then kill it.
    let helper = format!("{p}-2");
    let t0 = Instant::now();
    let pid = loop {
        let o = Command::new("pgrep")
            .args(["-f", &format!("cutter-proc run .*--prefix {helper}$")])
            .output()
            .unwrap();
        let pid = String::from_utf8_lossy(&o.stdout).trim().to_string();
        if !pid.is_empty() && leftovers(&helper).len() > 4 {
            std::thread::sleep(Duration::from_millis(500));
            break pid.lines().next().unwrap().parse::<u32>().unwrap();
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "no helper cutter");
        std::thread::sleep(Duration::from_millis(50));
    };
    signal(pid, "KILL").unwrap();
    let (o, _) = wait_limit(child, Duration::from_secs(120)).unwrap();
    let e = stderr(&o);
    assert_eq!(code(&o), Some(1), "launcher: {e}");
    assert!(e.contains("cutter-2 was killed by signal 9"), "{e}");
    for q in [p.clone(), helper] {
        assert!(leftovers(&q).is_empty(), "{:?}", leftovers(&q));
    }
}

#[test]
fn a_bad_jobs_value_exits_2() {
    for bad in ["0", "17", "two"] {
        let out = scratch("setsbad");
        let o = launch(&job(PAPER), &out, &["--jobs", bad], LIMIT).unwrap();
        assert_eq!(code(&o), Some(2), "--jobs {bad}: {}", stderr(&o));
        assert!(stderr(&o).contains("--jobs"), "{}", stderr(&o));
    }
}

/// The short job's initial and compensated stages in-process, with `helpers` helper sets (each an in-process set
/// started in its helper thread); a keep-alive on the first set before the stages.
fn inproc_stages(helpers: usize, out: &Path) -> serde_json::Value {
    use optimiser_proc::workflow::sets::{Connect, HelperSets, Speculate};
    let short = job("tests/jobs/short.toml");
    let mut set = InprocSet::start(&short, "flexible", "dexel").unwrap();
    set.cosim.keep_alive().unwrap();
    let params = optimiser_proc::workflow::WorkflowParams::from_job(&set.job);
    let summary = {
        let traj = set.trajectory.clone();
        let mut wf = set.workflow(out, params);
        if helpers > 0 {
            let sets: Vec<(String, Connect<ipc_types::inproc::InprocTransport>)> = (0..helpers)
                .map(|k| {
                    let short = short.clone();
                    let connect: Connect<ipc_types::inproc::InprocTransport> =
                        Box::new(move || {
                            let mut s =
                                InprocSet::start(&short, "flexible", "dexel").map_err(|e| {
                                    ipc_types::CosimError::Protocol {
                                        peer: ipc_types::Role::Robot,
                                        step: 0,
                                        reason: e.to_string(),
                                    }
                                })?;
                            s.cosim.keep_alive()?;
                            Ok(s.into_cosim())
                        });
                    (format!("{}", k + 2), connect)
                })
                .collect();
            wf.helpers = Some(HelperSets::spawn(sets, Speculate::Always).unwrap());
        }
        let initial = wf.initial(&traj).unwrap();
        wf.compensated(initial).unwrap();
        wf.helpers = None;
        serde_json::to_value(&wf.summary).unwrap()
    };
    set.finish().unwrap();
    summary
}

/// Over the in-process transport: the short job accepts every ILC step at α = 1, so each speculative run of the
/// two helpers is cancelled; the stages, runs and CSVs are those of one set.
#[test]
fn in_process_helper_sets_give_the_same_stages() {
    let (a, b) = (scratch("sets-in0"), scratch("sets-in2"));
    let one = inproc_stages(0, &a);
    let three = inproc_stages(2, &b);
    assert_eq!(one["stages"], three["stages"]);
    assert_eq!(one["runs"], three["runs"]);
    assert!(
        one["runs"].as_array().unwrap().len() >= 2,
        "{}",
        one["runs"]
    );
    for f in ["run_initial.csv", "run_compensated.csv"] {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} differs"
        );
    }
}
