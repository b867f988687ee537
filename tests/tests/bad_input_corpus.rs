//! The corpus of bad inputs in `tests/bad-inputs/` (job files, some with their G-code programs): every one is
//! refused with exit 2 and a located message (`file:line:`), never a panic, by the optimiser's own check of the
//! job file and by the whole process set through `scripts/cosim.sh --check`, which leaves no shared memory.

use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

use cosim_tests::{bin, code, launch, leftovers, root, scratch, spawn, stderr, wait_limit};

const LIMIT: Duration = Duration::from_secs(60);

/// The corpus's job files, sorted.
fn corpus() -> Vec<PathBuf> {
    let dir = root().join("tests/bad-inputs");
    let mut jobs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/bad-inputs")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    jobs.sort();
    jobs
}

/// Whether a message names a file and a line: `….toml:N:` or `….nc:N:`.
fn located(err: &str) -> bool {
    err.split(|c: char| c.is_whitespace()).any(|w| {
        [".toml:", ".nc:"].iter().any(|ext| {
            w.split_once(ext).is_some_and(|(_, rest)| {
                let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
                !digits.is_empty() && rest[digits.len()..].starts_with(':')
            })
        })
    })
}

#[test]
fn every_bad_input_is_refused_located_with_exit_2() {
    let jobs = corpus();
    assert!(
        jobs.len() >= 30,
        "the corpus holds {} job files",
        jobs.len()
    );
    let mut failures = Vec::new();
    for job in &jobs {
        let o = wait_limit(
            spawn(
                Command::new(bin("optimiser-proc").unwrap())
                    .arg("validate")
                    .arg("--job")
                    .arg(job),
            )
            .unwrap(),
            LIMIT,
        )
        .unwrap()
        .0;
        let err = stderr(&o);
        if code(&o) != Some(2) || !located(&err) || err.contains("panicked") {
            failures.push(format!("{}: exit {:?}: {err}", job.display(), code(&o)));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_whole_set_refuses_them_too_and_leaves_nothing() {
    // A sample of the corpus through the launcher's check mode (the full corpus is checked above, fast).
    for name in [
        "negative-dt",
        "g41",
        "three-bad-lines",
        "tiny-dt",
        "non-utf8",
    ] {
        let job = root().join(format!("tests/bad-inputs/{name}.toml"));
        let prefix = format!("bad{}{}", name.replace('-', ""), std::process::id());
        let o = launch(
            &job,
            &scratch(name),
            &["--check", "--prefix", &prefix],
            LIMIT,
        )
        .unwrap();
        let err = stderr(&o);
        assert_eq!(code(&o), Some(2), "{name}: {err}");
        assert!(located(&err), "{name}: located: {err}");
        assert!(
            leftovers(&prefix).is_empty(),
            "{name}: {:?}",
            leftovers(&prefix)
        );
    }
}

#[test]
fn located_recognises_file_and_line() {
    assert!(located("optimiser-proc: error: a/b.toml:12: x"));
    assert!(located("3 errors in p.nc:\np.nc:4: bad"));
    assert!(!located(
        "optimiser-proc: error: cannot read job file a.toml"
    ));
    assert!(!located("a.toml:x: y"));
}
