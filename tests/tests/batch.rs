//! Batches of runs (issue 16, `scripts/batch.sh`): a batch's runs give byte-identical results (every file but the
//! wall times) whether they run one or two process sets at once, and the SLURM job-array script's per-task
//! command, run here for every task, reproduces them; a bad batch file exits 2 naming its file, line and key; a
//! failed run is named with its exit code and does not stop the others; the long-program generator's program
//! and job are read by `optimiser-proc validate`, the committed 10-minute job is its output and the robot's reach
//! check passes every one of its passes; an interrupted batch stops its sets and leaves no shared memory.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

use cosim_tests::*;

const LIMIT: Duration = Duration::from_secs(300);

/// Two tiny runs (the short job's initial stage): the short pass with the flexible robot, and a sweep of one
/// value over the short G-code job with a job key set in its copy, on the softer robot's model file.
const TWO_RUNS: &str = r#"
[batch]
until = "initial"

[[run]]
name = "pass"
job = "tests/jobs/short.toml"

[[sweep]]
name = "gcode"
job = "tests/jobs/short-gcode.toml"
model_file = "robot-proc/models/tx200-soft.toml"
[sweep.vary]
"path.corner_tolerance_mm" = [0.02]
"#;

fn batch(args: &[&str], batch_file: &Path) -> Output {
    let mut cmd = Command::new("bash");
    cmd.arg(root().join("scripts/batch.sh"))
        .args(["--no-build"])
        .args(args)
        .arg(batch_file);
    cmd.env(
        "COSIM_BIN_DIR",
        bin("robot-proc").unwrap().parent().unwrap(),
    );
    wait_limit(spawn(&mut cmd).unwrap(), LIMIT).unwrap().0
}

/// A batch file in a fresh folder; its paths are the repository's.
fn batch_file(tag: &str, text: &str) -> (PathBuf, PathBuf) {
    let dir = scratch(tag);
    let f = dir.join("batch.toml");
    let r = root().display().to_string();
    let text = text
        .replace("tests/jobs/", &format!("{r}/tests/jobs/"))
        .replace("robot-proc/models/", &format!("{r}/robot-proc/models/"));
    std::fs::write(&f, text).unwrap();
    (dir, f)
}

/// Every file under `dir` but the wall times (timings.json, the batch's logs and its index), by relative path.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(base: &Path, d: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            let rel = p.strip_prefix(base).unwrap().display().to_string();
            if p.is_dir() {
                if rel != "logs" {
                    walk(base, &p, out);
                }
            } else if !rel.ends_with("timings.json")
                && !rel.starts_with("status/")
                && !rel.starts_with("batch.")
            {
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn same_files(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    assert_eq!(
        fa.keys().collect::<Vec<_>>(),
        fb.keys().collect::<Vec<_>>(),
        "{} vs {}",
        a.display(),
        b.display()
    );
    for (k, v) in &fa {
        assert!(
            v == &fb[k],
            "{k} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

/// The index without its wall times.
fn index(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("batch.json")).unwrap()).unwrap();
    for r in v["runs"].as_array_mut().unwrap() {
        r.as_object_mut().unwrap().remove("wall_s");
    }
    v
}

#[test]
fn results_do_not_depend_on_the_number_of_sets_and_the_array_tasks_reproduce_them() {
    let (dir, f) = batch_file("batch-n", TWO_RUNS);
    let (one, two, array) = (dir.join("one"), dir.join("two"), dir.join("array"));
    for (out, n) in [(&one, "1"), (&two, "2")] {
        let o = batch(
            &["--debug", "--jobs", n, "--out", out.to_str().unwrap()],
            &f,
        );
        assert_eq!(code(&o), Some(0), "--jobs {n}: {}", stderr(&o));
    }
    for run in ["pass", "gcode-0"] {
        assert!(one.join(run).join("summary.json").is_file(), "{run}");
        assert!(one.join("jobs").join(run).is_dir(), "{run}'s job kept");
    }
    assert!(
        std::fs::read_to_string(one.join("jobs/gcode-0/short-gcode.toml"))
            .unwrap()
            .contains("corner_tolerance_mm = 0.02"),
        "the swept key is in the run's job"
    );
    let log = std::fs::read_to_string(one.join("logs/gcode-0.log")).unwrap();
    assert!(
        log.contains("--model-file ") && log.contains("tx200-soft.toml"),
        "{log}"
    );
    same_files(&one, &two);
    let idx = index(&one);
    assert_eq!(idx, index(&two), "the index but its wall times");
    let runs = idx["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    for r in runs {
        assert_eq!(r["status"], "ok", "{r}");
        assert!(
            r["headline"]["stages"]["initial"]["cord_error_um"]
                .as_f64()
                .unwrap()
                > 1.0
        );
    }
    assert_eq!(runs[1]["parameters"]["path.corner_tolerance_mm"], 0.02);

    // The job-array script, each task run here as SLURM would run it, then the index gathered.
    let script = dir.join("array.sh");
    let o = batch(
        &[
            "--debug",
            "--slurm",
            script.to_str().unwrap(),
            "--sbatch",
            "--time=00:10:00",
            "--out",
            array.to_str().unwrap(),
        ],
        &f,
    );
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(&script).unwrap();
    for line in [
        "#SBATCH --array=0-1",
        "#SBATCH --time=00:10:00",
        "--task \"$SLURM_ARRAY_TASK_ID\"",
    ] {
        assert!(text.contains(line), "{line} in\n{text}");
    }
    for task in ["0", "1"] {
        let mut cmd = Command::new("bash");
        cmd.arg(&script)
            .env("SLURM_ARRAY_JOB_ID", "4242")
            .env("SLURM_ARRAY_TASK_ID", task)
            .env(
                "COSIM_BIN_DIR",
                bin("robot-proc").unwrap().parent().unwrap(),
            );
        let o = wait_limit(spawn(&mut cmd).unwrap(), LIMIT).unwrap().0;
        assert_eq!(code(&o), Some(0), "task {task}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!("prefix s4242-{task}")),
            "{}",
            stderr(&o)
        );
    }
    let o = batch(&["--index", "--out", array.to_str().unwrap()], &f);
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    same_files(&one, &array);
    assert_eq!(idx, index(&array));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_failed_run_is_named_and_the_others_still_run() {
    // The first run's optimiser refuses an option (exit 2) after its peers started; the second one completes.
    let (dir, f) = batch_file(
        "batch-fail",
        r#"
[batch]
until = "initial"
set = { "robot.model" = "rigid", "cutting.engine" = "analytic" }

[[run]]
name = "broken"
job = "tests/jobs/short.toml"
args = ["--max-evaluations", "0"]

[[run]]
name = "fine"
job = "tests/jobs/short.toml"
"#,
    );
    let out = dir.join("out");
    let o = batch(
        &["--debug", "--jobs", "1", "--out", out.to_str().unwrap()],
        &f,
    );
    let e = stderr(&o);
    assert_eq!(code(&o), Some(1), "{e}");
    assert!(e.contains("run broken: failed (exit code 2)"), "{e}");
    let idx = index(&out);
    assert_eq!(idx["runs"][0]["status"], "failed");
    assert_eq!(idx["runs"][0]["exit_code"], 2);
    assert_eq!(idx["runs"][1]["status"], "ok");
    assert_eq!(idx["failed"], serde_json::json!(["broken"]));
    assert!(out.join("fine/summary.json").is_file());
    let csv = std::fs::read_to_string(out.join("batch.csv")).unwrap();
    assert!(
        csv.lines().nth(2).unwrap().starts_with("1,fine,ok,0,"),
        "{csv}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_interrupted_batch_stops_every_set_and_leaves_no_shared_memory() {
    let (dir, f) = batch_file(
        "batch-int",
        r#"
[batch]
until = "initial"
job = "optimiser-proc/jobs/paper-case.toml"

[[sweep]]
name = "p"
[sweep.vary]
"simulation.dt_s" = [1e-4, 1e-4, 1e-4]
"#
        .replace(
            "optimiser-proc/jobs/",
            &format!("{}/optimiser-proc/jobs/", root().display()),
        )
        .as_str(),
    );
    let out = dir.join("out");
    let mut cmd = Command::new("bash");
    cmd.arg(root().join("scripts/batch.sh"))
        .args(["--no-build", "--debug", "--jobs", "2", "--out"])
        .arg(&out)
        .arg(&f);
    cmd.env(
        "COSIM_BIN_DIR",
        bin("robot-proc").unwrap().parent().unwrap(),
    );
    let child = spawn(&mut cmd).unwrap();
    // batch.sh execs python: the batch's pid names its sets' prefixes.
    let prefixes = [0, 1, 2].map(|k| format!("b{}-{k}", child.id()));
    let t0 = std::time::Instant::now();
    while leftovers(&prefixes[0]).len() < 5 || leftovers(&prefixes[1]).len() < 5 {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the two sets never ran"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(300));
    signal(child.id(), "INT").unwrap();
    let (o, _) = wait_limit(child, Duration::from_secs(60)).unwrap();
    assert_eq!(code(&o), Some(130), "{}", stderr(&o));
    for p in &prefixes {
        assert!(leftovers(p).is_empty(), "{p}: {:?}", leftovers(p));
    }
    let idx = index(&out);
    let status: Vec<&str> = idx["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["status"].as_str().unwrap())
        .collect();
    assert_eq!(status, ["interrupted", "interrupted", "pending"], "{idx}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_batch_file_exits_2_naming_its_line_and_key() {
    let cases = [
        (
            "[[run]]\njob = \"tests/jobs/short.toml\"\nuntil = \"final\"\n",
            ":3: run[0].until = \"final\" is invalid: allowed initial, compensated, optimised",
        ),
        (
            "[[run]]\njob = \"tests/jobs/short.toml\"\n\n[[sweep]]\nname = \"s\"\njob = \"tests/jobs/short.toml\"\n[sweep.vary]\nmax_evaluation = [1, 2]\n",
            ":8: sweep[0].vary.max_evaluation: not a run key or a job key",
        ),
        ("[[run]]\njob = \"tests/jobs/nothing.toml\"\n", ":2: run[0].job = "),
        ("[[run]]\njob = tests/jobs/short.toml\n", ":2: "),
        (
            "[[run]]\njob = \"tests/jobs/short.toml\"\nset = { \"tools.diameter_mm\" = 6 }\n",
            ":3: run[0].set.\"tools.diameter_mm\": [[tools]] entries cannot be set",
        ),
    ];
    for (text, want) in cases {
        let (dir, f) = batch_file("batch-bad", text);
        let o = batch(&["--list"], &f);
        let e = stderr(&o);
        assert_eq!(code(&o), Some(2), "{text}: {e}");
        assert!(e.contains(&format!("batch.toml{want}")), "{text}: {e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
    // A job key whose value the job refuses: refused before any run starts, the job's own line named.
    let (dir, f) = batch_file(
        "batch-bad-key",
        "[[run]]\nname = \"r\"\njob = \"tests/jobs/short.toml\"\nset = { \"cutting.feed_per_tooth_mm\" = -1 }\n",
    );
    let out = dir.join("out");
    let o = batch(&["--debug", "--out", out.to_str().unwrap()], &f);
    let e = stderr(&o);
    assert_eq!(code(&o), Some(2), "{e}");
    assert!(
        e.contains("jobs/r/short.toml:16: cutting.feed_per_tooth_mm = -1 is invalid"),
        "{e}"
    );
    assert!(e.contains("batch.toml:1: run r"), "{e}");
    assert!(!out.join("logs").exists(), "nothing ran");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_example_batch_lists_its_four_runs() {
    let o = Command::new("bash")
        .arg(root().join("scripts/batch.sh"))
        .args(["--list"])
        .arg(root().join("optimiser-proc/jobs/batches/paper-sweep.toml"))
        .output()
        .unwrap();
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let names: Vec<&str> = out.lines().filter_map(|l| l.split('\t').nth(1)).collect();
    assert_eq!(names, ["laws-0", "laws-1", "laws-2", "laws-3"], "{out}");
    assert!(
        out.lines().nth(3).unwrap().contains("tx200-soft.toml"),
        "{out}"
    );
}

#[test]
fn the_long_program_generator_writes_a_program_the_job_reader_takes() {
    let dir = scratch("long-program");
    let gen = |minutes: &str, out: &Path| {
        let o = Command::new("python3")
            .arg(root().join("scripts/gen-long-program.py"))
            .args(["--minutes", minutes, "--out"])
            .arg(out)
            .output()
            .unwrap();
        assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    };
    let ten = dir.join("long-10min");
    gen("10", &ten);
    // The committed job is the generator's output.
    for ext in ["nc", "toml"] {
        let committed = root().join(format!("optimiser-proc/jobs/long-10min.{ext}"));
        assert_eq!(
            std::fs::read_to_string(ten.with_extension(ext)).unwrap(),
            std::fs::read_to_string(&committed).unwrap(),
            "{} is what scripts/gen-long-program.py --minutes 10 writes",
            committed.display()
        );
    }
    let program = std::fs::read_to_string(ten.with_extension("nc")).unwrap();
    assert_eq!(program.matches(" F2250.").count(), 57, "57 passes");
    // Ten minutes in material: each pass feeds from X-15 to 15 mm past the block's end, at F2250 (37.5 mm/s).
    let cut_s: f64 = program
        .lines()
        .filter(|l| l.contains(" F2250."))
        .map(|l| {
            let x: f64 = l
                .split(" X")
                .nth(1)
                .unwrap()
                .split(' ')
                .next()
                .unwrap()
                .parse()
                .unwrap();
            (x - 15.0) / 37.5
        })
        .sum();
    assert!((cut_s - 600.0).abs() < 0.01, "{cut_s} s of cutting");
    assert!(program.contains("T1 M6") && program.contains("S11250 M3") && program.contains("M30"));
    let validate = |job: &Path| {
        Command::new(bin("optimiser-proc").unwrap())
            .args(["validate", "--job"])
            .arg(job)
            .output()
            .unwrap()
    };
    for (minutes, tag) in [("10", "long-10min"), ("0.2", "long-02")] {
        let p = dir.join(tag);
        gen(minutes, &p);
        let o = validate(&p.with_extension("toml"));
        assert_eq!(code(&o), Some(0), "{minutes} min: {}", stderr(&o));
    }
    // The robot reaches every pass of the committed 10-minute job (the robot's own check before a run).
    let (j, src) = job::Job::load(&root().join("optimiser-proc/jobs/long-10min.toml")).unwrap();
    let samples = robot_proc::checks::check_reach(&j, &src).unwrap();
    assert!(samples > 100_000, "{samples} path samples checked");
    // A bad option: exit 2, named.
    let o = Command::new("python3")
        .arg(root().join("scripts/gen-long-program.py"))
        .args(["--minutes", "-1", "--out"])
        .arg(dir.join("bad"))
        .output()
        .unwrap();
    assert_eq!(code(&o), Some(2));
    assert!(
        stderr(&o).contains("--minutes -1: allowed (0, 600]"),
        "{}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
