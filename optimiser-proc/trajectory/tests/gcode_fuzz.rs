//! The G-code reader on arbitrary text (property test, fixed seed): it never panics, and every refusal is
//! located at a line of the text.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use trajectory::{parse_str, ParseOptions, TrajectoryError};

#[test]
fn arbitrary_programs_never_panic_and_errors_are_located() {
    let config = Config {
        cases: 2000,
        failure_persistence: None,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    // Words of the dialect, numbers, signs, comments, brackets, parameters and line breaks, mixed at random.
    let text = "[GMXYZIJKFSTNOHPRQABCDEUVW%();#=\\[\\]/0-9 .+eE\\-\n]{0,400}";
    runner
        .run(&text, |t| {
            let lines = t.lines().count().max(1);
            match parse_str(&t, "fuzz.nc", &ParseOptions::default()) {
                Ok(_) => {}
                Err(TrajectoryError::Parse { line, .. }) => {
                    prop_assert!((1..=lines + 1).contains(&line), "line {line} of {lines}")
                }
                Err(TrajectoryError::ParseMany { errors, .. }) => {
                    prop_assert!(errors.len() >= 2);
                    for e in errors {
                        prop_assert!(
                            (1..=lines + 1).contains(&e.line),
                            "line {} of {lines}",
                            e.line
                        );
                    }
                }
                Err(e) => prop_assert!(false, "unlocated refusal: {e}"),
            }
            Ok(())
        })
        .unwrap();
}
