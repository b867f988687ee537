//! Several process sets under one optimiser (issue 16, `scripts/cosim.sh --jobs N`,
//! `optimiser_proc::workflow::sets`): the paper case's compensation stage — an accepted α = 1 step (the
//! speculative α = ½ beside it cancelled) and a line search whose three steps are all rejected (two of them run
//! at once) — gives byte-identical results with one and with two sets; a helper set's peer killed with -9 is
//! named, the launcher exits 1 and no shared memory of either set remains; a bad `--jobs` exits 2.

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
        let child = launcher(&p, &out, jobs, &["--quiet", "--until", "compensated"]);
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
