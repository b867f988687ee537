//! Coupling of the three processes over iceoryx2: end-to-end runs, bit-identity with the in-process transport,
//! process swapping through the launcher, peer death, interruption, bad input and concurrent co-simulations.
//! Every test uses its own service prefix and a watchdog, and checks that no shared memory is left behind.

use std::process::Command;
use std::time::Duration;

use cosim_tests::*;

const SHORT: &str = "tests/jobs/short.toml";
const LIMIT: Duration = Duration::from_secs(120);

fn results_csv(dir: &std::path::Path) -> String {
    std::fs::read_to_string(dir.join("run_initial.csv")).expect("run CSV written")
}

fn start_set(
    prefix: &str,
    job: &std::path::Path,
    out: &std::path::Path,
    cutter: Option<&str>,
) -> [std::process::Child; 3] {
    let robot = spawn(
        Command::new(bin("robot-proc").unwrap())
            .args(["run", "--prefix", prefix, "--deadline-s", "3"])
            .arg("--job")
            .arg(job),
    )
    .unwrap();
    let cutter_bin = bin(cutter.unwrap_or("cutter-proc")).unwrap();
    let mut c = Command::new(cutter_bin);
    if cutter.is_none() {
        c.arg("run");
    }
    let cutter = spawn(
        c.args(["--prefix", prefix, "--deadline-s", "3"])
            .arg("--job")
            .arg(job),
    )
    .unwrap();
    let opt = spawn(
        Command::new(bin("optimiser-proc").unwrap())
            .args([
                "run",
                "--quiet",
                "--until",
                "initial",
                "--prefix",
                prefix,
                "--deadline-s",
                "3",
            ])
            .arg("--job")
            .arg(job)
            .arg("--out")
            .arg(out),
    )
    .unwrap();
    [robot, cutter, opt]
}

#[test]
fn a_b_three_processes_end_to_end_and_bit_identical_to_inproc() {
    let p = prefix("ab");
    let out = scratch("ab-iox");
    let job = job(SHORT);
    let [r, c, o] = start_set(&p, &job, &out, None);
    let (oo, _) = wait_limit(o, LIMIT).unwrap();
    let (ro, _) = wait_limit(r, LIMIT).unwrap();
    let (co, _) = wait_limit(c, LIMIT).unwrap();
    for (name, x) in [("optimiser", &oo), ("robot", &ro), ("cutter", &co)] {
        assert_eq!(code(x), Some(0), "{name} failed: {}", stderr(x));
    }
    let stdout = String::from_utf8_lossy(&oo.stdout);
    assert!(
        stdout.contains("cord (µm)") && stdout.contains("initial"),
        "summary printed: {stdout}"
    );
    let iox_csv = results_csv(&out);
    let (j, src) = job::Job::load(&job).unwrap();
    let (_, plan) = optimiser_proc::workflow::prepare_trajectory(&j, &src).unwrap();
    assert_eq!(
        iox_csv.lines().count() - 1,
        plan.setpoints.len(),
        "one row per step"
    );
    // The tool cut: forces and removed volume are non-zero in the middle of the pass.
    let header: Vec<&str> = iox_csv.lines().next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let (fy, cut, vol) = (col("force_y_n"), col("in_cut"), col("removed_volume_m3"));
    let rows: Vec<Vec<f64>> = iox_csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!(rows.iter().map(|r| r[fy].abs()).fold(0.0, f64::max) > 50.0);
    // A tooth engages at ≈ 990 of the steps (the analytic engine on the same job: 989; two flutes at half
    // immersion cut ≈ 57 % of a revolution, and the 10 mm tool overlaps the 6 mm block only partly).
    let engaged = rows.iter().filter(|r| r[cut] == 1.0).count();
    assert!((900..1100).contains(&engaged), "{engaged} steps in cut");
    let removed: f64 = rows.iter().map(|r| r[vol]).sum();
    assert!(
        (removed * 1e9 - 60.0).abs() < 3.0,
        "6 mm × 5 mm × 2 mm block removed: {} mm³",
        removed * 1e9
    );
    assert!(leftovers(&p).is_empty(), "{:?}", leftovers(&p));

    let out2 = scratch("ab-inproc");
    run_inproc(
        &job,
        &out2,
        job::RobotModel::default().name(),
        job::Engine::default().name(),
    )
    .unwrap();
    assert!(
        iox_csv == results_csv(&out2),
        "iceoryx2 and in-process runs must give bit-identical CSV"
    );
}

#[test]
fn c_launcher_swaps_the_cutter() {
    let out = scratch("c");
    let cutter = format!(
        "{} --force-n 0,-120,0",
        bin("const-force-cutter").unwrap().display()
    );
    let o = launch(
        &job(SHORT),
        &out,
        &["--cutter", &cutter, "--", "--until", "initial"],
        LIMIT,
    )
    .unwrap();
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let csv = results_csv(&out);
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let fy = header.iter().position(|h| *h == "force_y_n").unwrap();
    for line in csv.lines().skip(1) {
        assert_eq!(
            line.split(',').nth(fy),
            Some("-120"),
            "every step carries the swapped cutter's force"
        );
    }
}

#[test]
fn d_kill9_cutter_mid_run_is_detected_and_named() {
    let p = prefix("d");
    let out = scratch("d");
    let job = job("optimiser-proc/jobs/paper-case.toml");
    let [r, mut c, o] = start_set(&p, &job, &out, None);
    // Let the run get going (handshake + some steps), then kill the cutter without any chance to clean up.
    std::thread::sleep(Duration::from_millis(700));
    assert!(
        c.try_wait().unwrap().is_none(),
        "cutter still running before the kill"
    );
    signal(c.id(), "KILL").unwrap();
    let _ = c.wait();
    let (ro, rt) = wait_limit(r, Duration::from_secs(30)).unwrap();
    let (oo, ot) = wait_limit(o, Duration::from_secs(30)).unwrap();
    for (name, x, t) in [("robot", &ro, rt), ("optimiser", &oo, ot)] {
        assert_eq!(code(x), Some(1), "{name}: {}", stderr(x));
        assert!(
            stderr(x).contains("cutter"),
            "{name} names the cutter: {}",
            stderr(x)
        );
        assert!(
            t < Duration::from_secs(3 + 5),
            "{name} exits within the deadline (took {t:?})"
        );
    }
    assert!(
        leftovers(&p).is_empty(),
        "shared memory left: {:?}",
        leftovers(&p)
    );
}

#[test]
fn e_sigint_stops_all_with_130() {
    // SIGINT to one process: it tells its peers, all exit 130.
    let p = prefix("e");
    let out = scratch("e");
    let job = job("optimiser-proc/jobs/paper-case.toml");
    let [r, c, o] = start_set(&p, &job, &out, None);
    std::thread::sleep(Duration::from_millis(700));
    signal(r.id(), "INT").unwrap();
    for (name, child) in [("robot", r), ("cutter", c), ("optimiser", o)] {
        let (x, _) = wait_limit(child, Duration::from_secs(30)).unwrap();
        assert_eq!(code(&x), Some(130), "{name}: {}", stderr(&x));
    }
    assert!(leftovers(&p).is_empty(), "{:?}", leftovers(&p));

    // Ctrl-C on the launcher's process group: the launcher returns 130.
    let out = scratch("e2");
    let mut cmd = Command::new("bash");
    cmd.arg(root().join("scripts/cosim.sh"))
        .arg("--job")
        .arg(&job)
        .arg("--out")
        .arg(&out)
        .arg("--no-build");
    cmd.env(
        "COSIM_BIN_DIR",
        bin("robot-proc").unwrap().parent().unwrap(),
    );
    let child = spawn(&mut cmd).unwrap();
    std::thread::sleep(Duration::from_millis(900));
    Command::new("kill")
        .args(["-s", "INT", "--", &format!("-{}", child.id())])
        .status()
        .unwrap();
    let (x, _) = wait_limit(child, Duration::from_secs(30)).unwrap();
    assert_eq!(code(&x), Some(130), "launcher: {}", stderr(&x));
}

#[test]
fn e2_sigterm_stops_all_with_130() {
    // SIGTERM (what a job scheduler sends) to one process: as SIGINT, all exit 130, nothing left behind.
    let p = prefix("e2");
    let out = scratch("e2t");
    let job = job("optimiser-proc/jobs/paper-case.toml");
    let [r, c, o] = start_set(&p, &job, &out, None);
    std::thread::sleep(Duration::from_millis(700));
    signal(c.id(), "TERM").unwrap();
    for (name, child) in [("robot", r), ("cutter", c), ("optimiser", o)] {
        let (x, _) = wait_limit(child, Duration::from_secs(30)).unwrap();
        assert_eq!(code(&x), Some(130), "{name}: {}", stderr(&x));
    }
    assert!(leftovers(&p).is_empty(), "{:?}", leftovers(&p));
}

#[test]
fn e3_stalled_cutter_is_named_and_the_launcher_returns() {
    // SIGSTOP the cutter mid-run (a stall, not a death: its node stays alive): the robot and the optimiser miss
    // the 2 s deadline and exit 1 naming the cutter; the launcher then kills the stopped cutter (it cannot act
    // on SIGTERM) and returns 1; no shared memory of the prefix is left.
    let p = prefix("e3");
    let out = scratch("e3");
    let mut cmd = Command::new("bash");
    cmd.arg(root().join("scripts/cosim.sh"))
        .arg("--job")
        .arg(job("optimiser-proc/jobs/paper-case.toml"))
        .args(["--out"])
        .arg(&out)
        .args(["--no-build", "--prefix", &p, "--deadline-s", "2", "--"])
        .args(["--quiet", "--until", "compensated"]);
    cmd.env(
        "COSIM_BIN_DIR",
        bin("robot-proc").unwrap().parent().unwrap(),
    );
    let child = spawn(&mut cmd).unwrap();
    std::thread::sleep(Duration::from_millis(1200));
    let pid = Command::new("pgrep")
        .args(["-f", &format!("cutter-proc run .*--prefix {p}")])
        .output()
        .unwrap();
    let pid = String::from_utf8_lossy(&pid.stdout).trim().to_string();
    assert!(!pid.is_empty(), "cutter running");
    signal(pid.parse().unwrap(), "STOP").unwrap();
    let (x, t) = wait_limit(child, Duration::from_secs(60)).unwrap();
    let e = stderr(&x);
    assert_eq!(code(&x), Some(1), "launcher: {e}");
    // (The robot, on the critical path, sees it first and aborts; the optimiser passes its reason on.)
    assert!(
        e.contains("robot-proc: error: cutter did not send")
            && e.lines()
                .any(|l| l.contains("| optimiser-proc: error:") && l.contains("cutter")),
        "both peers name the stalled cutter: {e}"
    );
    assert!(t < Duration::from_secs(30), "returned after {t:?}");
    assert!(leftovers(&p).is_empty(), "{:?}", leftovers(&p));
}

fn bad_job(tag: &str, edit: impl Fn(&str) -> String) -> std::path::PathBuf {
    let text = std::fs::read_to_string(job(SHORT)).unwrap();
    let d = scratch(tag);
    let p = d.join("bad.toml");
    std::fs::write(&p, edit(&text)).unwrap();
    p
}

fn line_of(path: &std::path::Path, needle: &str) -> usize {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .position(|l| l.contains(needle))
        .unwrap()
        + 1
}

#[test]
fn f_bad_job_files_exit_2_naming_field_and_line() {
    let cases: Vec<(&str, std::path::PathBuf, &str, Option<&str>)> = vec![
        (
            "missing",
            bad_job("f1", |t| {
                t.lines()
                    .filter(|l| !l.starts_with("axial_slices"))
                    .collect::<Vec<_>>()
                    .join("\n")
            }),
            "axial_slices",
            // A missing key is reported at the header of its table.
            Some("[cutting]"),
        ),
        (
            "negative",
            bad_job("f2", |t| {
                t.replace("feed_per_tooth_mm = 0.1", "feed_per_tooth_mm = -0.1")
            }),
            "cutting.feed_per_tooth_mm",
            Some("feed_per_tooth_mm = -0.1"),
        ),
        (
            "unreachable",
            bad_job("f3", |t| {
                t.replace(
                    "end_mm = [1470.44, 0.0, 304.07]",
                    "end_mm = [3470.44, 0.0, 304.07]",
                )
            }),
            "path.end_mm",
            Some("end_mm = [3470.44"),
        ),
        (
            "unknown",
            bad_job("f4", |t| {
                t.replace("helix_deg = 30.0", "helix_deg = 30.0\nhelix = 3.0")
            }),
            "helix",
            Some("helix = 3.0"),
        ),
    ];
    for (name, path, field, line_needle) in cases {
        // The check mode of the whole set: the job file is the optimiser's (and every process's) check, reach
        // the robot's; either way the launcher exits 2 with the located error.
        let p = prefix(&format!("f{name}"));
        let o = launch(&path, &scratch(name), &["--check", "--prefix", &p], LIMIT).unwrap();
        let e = stderr(&o);
        assert_eq!(code(&o), Some(2), "{name}: {e}");
        assert!(e.contains(field), "{name}: names {field}: {e}");
        if let Some(n) = line_needle {
            let line = line_of(&path, n);
            assert!(
                e.contains(&format!("bad.toml:{line}:")),
                "{name}: names line {line}: {e}"
            );
        }
        assert!(leftovers(&p).is_empty(), "{name}: {:?}", leftovers(&p));
    }
    // Through the launcher the whole set stops with code 2 and nothing left behind.
    let path = bad_job("f5", |t| {
        t.replace("feed_per_tooth_mm = 0.1", "feed_per_tooth_mm = -0.1")
    });
    let p = prefix("f");
    let out = scratch("f5");
    let o = launch(&path, &out, &["--prefix", &p], LIMIT).unwrap();
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    assert!(leftovers(&p).is_empty(), "{:?}", leftovers(&p));
}

#[test]
fn g_two_cosimulations_at_once_do_not_interfere() {
    let job_a = job(SHORT);
    let job_b = bad_job("g", |t| {
        t.replace("feed_per_tooth_mm = 0.1", "feed_per_tooth_mm = 0.12")
    });
    let (pa, pb) = (prefix("ga"), prefix("gb"));
    let (oa, ob) = (scratch("ga"), scratch("gb"));
    let set_a = start_set(&pa, &job_a, &oa, None);
    let set_b = start_set(&pb, &job_b, &ob, None);
    for child in set_a.into_iter().chain(set_b) {
        let (x, _) = wait_limit(child, LIMIT).unwrap();
        assert_eq!(code(&x), Some(0), "{}", stderr(&x));
    }
    // Each equals the same job run alone in-process.
    for (job, out, tag) in [(&job_a, &oa, "ga-ref"), (&job_b, &ob, "gb-ref")] {
        let r = scratch(tag);
        run_inproc(
            job,
            &r,
            job::RobotModel::default().name(),
            job::Engine::default().name(),
        )
        .unwrap();
        assert!(
            results_csv(out) == results_csv(&r),
            "{tag}: concurrent run differs from a solo run"
        );
    }
    assert!(leftovers(&pa).is_empty() && leftovers(&pb).is_empty());
}
