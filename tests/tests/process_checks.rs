//! Each process checks the part of the job it owns before the first step and its refusal reaches the user
//! located in the job file (exit 2): a swapped-in robot with a deliberately small reach refuses a job the bundled
//! TX200 reaches, the cutter refuses a cut deeper than the flutes, and the check-only mode of the whole set
//! (`scripts/cosim.sh --check`) prints every process's report.

use std::path::Path;
use std::time::Duration;

use cosim_tests::{bin, code, job, launch, leftovers, scratch, stderr};

const SHORT: &str = "tests/jobs/short.toml";
const LIMIT: Duration = Duration::from_secs(60);

/// 1-based line of the first line of `text` starting with `prefix`.
fn line_of(text: &str, prefix: &str) -> usize {
    text.lines()
        .position(|l| l.trim_start().starts_with(prefix))
        .expect("key in the job")
        + 1
}

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The launcher with `--check` and a fixed prefix (to look for leftovers), plus `extra` launcher options.
fn check_set(job: &Path, tag: &str, extra: &[&str]) -> (std::process::Output, String) {
    let prefix = format!("chk{tag}{}", std::process::id());
    let out = scratch(tag);
    let mut args = vec!["--check", "--prefix", &prefix];
    args.extend_from_slice(extra);
    let o = launch(job, &out, &args, LIMIT).expect("launcher ran");
    assert!(
        leftovers(&prefix).is_empty(),
        "shared memory left: {:?}",
        leftovers(&prefix)
    );
    assert!(
        !out.join("summary.json").exists(),
        "a check writes no results"
    );
    (o, prefix)
}

#[test]
fn check_mode_reports_every_process() {
    let (o, _) = check_set(&job(SHORT), "ok", &[]);
    let (out, err) = (stdout(&o), stderr(&o));
    assert_eq!(code(&o), Some(0), "{out}\n{err}");
    assert!(out.contains("short.toml: ok"), "{out}");
    assert!(out.contains("robot-proc: reachable ("), "{out}");
    // The short job's block spans x = 1457.44..1463.44 mm; the path starts at x = 1450.44 mm: the D10 tool
    // (radius 5) meets it at s = 2 mm and leaves it at s = 18 mm, 2 mm deep.
    assert!(
        out.contains(
            "cutter-proc: tool meets the stock over s = 2.000 .. 18.000 mm, axial depth 2.000 mm"
        ),
        "{out}"
    );
}

#[test]
fn swapped_robot_runs_its_own_reach_check() {
    let job_path = job(SHORT);
    let text = std::fs::read_to_string(&job_path).unwrap();
    let robot = |reach: &str| {
        format!(
            "{} --reach-mm {reach}",
            bin("small-reach-robot").unwrap().display()
        )
    };
    // The path starts 1481 mm from the base: beyond a 1000 mm reach, within 2000 mm.
    let (o, _) = check_set(&job_path, "reach", &["--robot", &robot("1000")]);
    let err = stderr(&o);
    assert_eq!(code(&o), Some(2), "{err}");
    let located = format!("short.toml:{}: path.start_mm", line_of(&text, "start_mm"));
    assert!(
        err.contains(&format!(
            "optimiser-proc: error: robot-proc refused the job: {}",
            job_path.display()
        )) && err.contains(&located)
            && err.contains("within the reach of this robot, 1000.0 mm"),
        "the optimiser reports the swapped robot's own check, located: {err}"
    );
    // The same robot with a longer reach accepts the job, and reports the two points it checked.
    let (o, _) = check_set(&job_path, "reach2", &["--robot", &robot("2000")]);
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("robot-proc: reachable (2 path samples checked)"),
        "{}",
        stdout(&o)
    );
    // A full run with the refusing robot stops before any step, exit 2.
    let out = scratch("reach-run");
    let o = launch(
        &job_path,
        &out,
        &["--robot", &robot("1000"), "--", "--until", "initial"],
        LIMIT,
    )
    .unwrap();
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    assert!(!out.join("run_initial.csv").exists());
}

#[test]
fn cutter_refuses_a_cut_deeper_than_its_flutes() {
    // Flutes of 1.5 mm (and a band of 1 mm inside them) against the 2 mm deep cut of the short job.
    let text = std::fs::read_to_string(job(SHORT))
        .unwrap()
        .replace("flute_length_mm = 25.0", "flute_length_mm = 1.5")
        .replace("sliced_height_mm = 2.5", "sliced_height_mm = 1.0");
    let d = scratch("flutes");
    let path = d.join("shallow-flutes.toml");
    std::fs::write(&path, &text).unwrap();
    let (o, _) = check_set(&path, "flutes", &[]);
    let err = stderr(&o);
    assert_eq!(code(&o), Some(2), "{err}");
    let located = format!(
        "shallow-flutes.toml:{}: tool.flute_length_mm = 1.5 is invalid",
        line_of(&text, "flute_length_mm")
    );
    assert!(
        err.contains("optimiser-proc: error: cutter-proc refused the job: ")
            && err.contains(&located),
        "the cutter's own check reaches the user, located: {err}"
    );
    // Through the launcher each process's lines carry its name (one filter per process: no interleaving), and
    // the refusal is printed once, by the optimiser that received it.
    assert!(
        err.lines()
            .any(|l| l
                .starts_with("optimiser| optimiser-proc: error: cutter-proc refused the job: ")),
        "prefixed: {err}"
    );
    assert_eq!(
        err.matches(&located).count(),
        1,
        "the refusal is printed once: {err}"
    );
}
