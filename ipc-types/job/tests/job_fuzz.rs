//! The job-file reader on damaged job files (property test, fixed seed): a valid job with one line's value
//! replaced by arbitrary text, or a line removed, never panics, and every refusal names a line of the file.

mod common;

use common::{src, SAMPLE};
use job::{Job, JobError};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

#[test]
fn damaged_job_files_never_panic_and_errors_are_located() {
    let config = Config {
        cases: 2000,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    let lines: Vec<&str> = SAMPLE.lines().collect();
    let n = lines.len();
    let value = "[-0-9.eE+a-z\"\\[\\], =]{0,30}";
    runner
        .run(&(0..n, value, any::<bool>()), |(i, v, remove)| {
            let mut edited: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
            if remove {
                edited.remove(i);
            } else if let Some((k, _)) = lines[i].split_once('=') {
                edited[i] = format!("{k}= {v}");
            } else {
                edited[i] = v.clone();
            }
            let text = edited.join("\n");
            let total = text.lines().count().max(1);
            match Job::parse(&src(&text)) {
                Ok(_) => {}
                Err(JobError::Parse { line, .. } | JobError::Invalid { line, .. }) => {
                    prop_assert!((1..=total + 1).contains(&line), "line {line} of {total}")
                }
                Err(e) => prop_assert!(false, "unexpected refusal: {e}"),
            }
            Ok(())
        })
        .unwrap();
}
